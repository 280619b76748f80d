"""The character posed directly from the sensor ("puppetry"), before splicing."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from components.splice import FootLock


@dataclass(eq=False)
class Retargeting:
    """Static retargeting setup and its evolving state.

    plan, settings: built once per character (game.motion.retarget.RetargetPlan / RetargetSettings)
    state:          game.motion.retarget.RetargetState, replaced by RetargetSystem each frame
    """

    plan: object
    settings: object
    state: object


@dataclass(eq=False)
class Puppet:
    """The retargeted sensor pose in character space (at the origin, facing +Z).

    Written by RetargetSystem on fresh frames; read by ContactSystem and gesture systems (the
    character domain of paper §3.2), SpliceSystem (the live upper body) and rendering.
    rotations:        (J, 4) local rotations
    root_position:    (3,) root in character space
    global_rotations: (J, 4), positions: (J, 3) forward kinematics of the above
    facing_yaw:       body direction relative to facing the sensor (paper Fig. 7), radians
    t:                simulation time of the frame (s)
    updated:          a new frame was retargeted this tick
    ratio:            character/user leg-length ratio r (eq. 2)
    airborne:         how far the lower sole is above the standing level (m): flight or a jump
    segment_ok:       (N,) segments that read trusted joints this frame
    legs_crossed:     the sensor frame's leg labels are swapped (contact.legs_crossed): ContactSystem
                      holds such a frame
    """

    rotations: np.ndarray
    root_position: np.ndarray
    global_rotations: np.ndarray
    positions: np.ndarray
    facing_yaw: float = 0.0
    t: float = 0.0
    updated: bool = False
    ratio: float = 1.0
    airborne: float = 0.0
    segment_ok: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    legs_crossed: bool = False


@dataclass(eq=False)
class Grounding:
    """Grounded puppetry (systems.ground.GroundSystem, its only writer): the lock of the feet the
    user has on the ground, in the puppet's own space, and the puppet with its legs solved onto it.

    lock:       the foot lock's state (components.splice.FootLock)
    rotations:  (J, 4) the puppet's local rotations with the hips, knees and feet grounded (every
                other joint the puppet's exactly); None without grounding (the splice then takes
                Puppet.rotations)
    positions:  (J, 3) the grounded puppet's joints in character space
    """

    lock: FootLock = field(default_factory=FootLock)
    rotations: np.ndarray | None = None
    positions: np.ndarray | None = None
