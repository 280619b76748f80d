"""`RenderSnapshot`: everything the renderer draws for one frame, as plain data.

The renderer reads only this (and the `Level`), never the simulation's world, so a driver can be
anything that fills one in: the demo driver, the simulation (`from_components`), a replayed trace.
Arrays are float64 world coordinates (metres, +Y up; see SPEC.md §2); the renderer converts to
float32 when it fills its vertex buffers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from game.sensor.frame import BONE_INDEX, NUM_JOINTS

if TYPE_CHECKING:
    from components import Character, Contact, GlobalPose, Locomotion
    from components.splice import Gait
    from game.motion.skeleton import Skeleton
    from game.sensor.frame import SensorFrame


@dataclass(eq=False)
class HudInfo:
    """The HUD's fields (NaN / "" where a driver has nothing to show).

    state:         what the lower body does ("puppetry", "walking", "running", ...)
    target_speed:  speed the gesture asks for (m/s);  speed: speed achieved (m/s)
    cadence:       steps per second;  p_max, v_max: contact thresholds (m, m/s), (2,) per foot
                   (the two equal where the feet share them, as in the paper's eq. 5)
    fps:           frames drawn per second;  time: simulation time (s);  paused
    collided:      an obstacle stopped or deflected the character this tick
    text:          free text (one or more lines) shown under the fields
    """

    state: str = ""
    target_speed: float = math.nan
    speed: float = math.nan
    cadence: float = math.nan
    p_max: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    v_max: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    fps: float = math.nan
    time: float = 0.0
    paused: bool = False
    collided: bool = False
    text: str = ""


@dataclass(eq=False)
class SensorView:
    """The raw sensor skeleton for the inset (paper Fig. 1): sensor-frame joints as they arrived.

    positions:  (15, 3) metres in the sensor frame (game.sensor.frame); NaN where missing
    confidence: (15,) in [0, 1]
    bones:      (B, 2) joint index pairs to draw (default: game.sensor.frame.BONES)
    """

    positions: np.ndarray
    confidence: np.ndarray
    bones: np.ndarray = field(default_factory=lambda: BONE_INDEX.copy())

    def __post_init__(self) -> None:
        self.positions = np.asarray(self.positions, dtype=float).reshape(NUM_JOINTS, 3)
        self.confidence = np.asarray(self.confidence, dtype=float).reshape(NUM_JOINTS)
        self.bones = np.asarray(self.bones, dtype=int).reshape(-1, 2)


@dataclass(eq=False)
class RenderSnapshot:
    """One frame to draw.

    positions:   (J, 3) world positions of the character's joints
    parents:     (J,) parent of each joint (-1 for the root); bones are (parent, joint)
    feet:        (2,) joint indices of the left and right foot
    in_contact:  (2,) bool, each foot on the ground (drawn in the contact colour, paper Fig. 9)
    position:    (3,) the character's ground point;  heading: radians (0 faces +Z)
    end_sites:   (E, 3) extra leaf points (head top, toes, hand tips), drawn as bones from
    end_parents: (E,) their joints (E may be 0)
    trail:       (T, 3) the path walked so far (ground points, oldest first)
    hud:         the HUD fields
    sensor:      the raw sensor skeleton for the inset, or None (no inset)
    rotations:   (J, 4) world rotations of the joints (w, x, y, z), or (0, 4): the skinned body
                 needs them (without them it draws as capsules)
    planted:     (2,) bool, the feet the pose has planted (the skinned body puts their soles on
                 the floor); None: `in_contact`
    rig:         what the skinned body is fitted to: the character (a CharacterSpec, or a
                 game.body.fit.BodyRig), static; None: capsules only
    """

    positions: np.ndarray
    parents: np.ndarray
    feet: np.ndarray
    in_contact: np.ndarray
    position: np.ndarray
    heading: float = 0.0
    end_sites: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    end_parents: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    trail: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    hud: HudInfo = field(default_factory=HudInfo)
    sensor: SensorView | None = None
    rotations: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    planted: np.ndarray | None = None
    rig: Any = None

    def __post_init__(self) -> None:
        self.positions = np.asarray(self.positions, dtype=float).reshape(-1, 3)
        j = len(self.positions)
        self.parents = np.asarray(self.parents, dtype=int).reshape(-1)
        if self.parents.shape != (j,):
            raise ValueError(f"parents must be ({j},) for {j} joints, got {self.parents.shape}")
        if j and (self.parents[0] != -1 or np.any(self.parents[1:] < 0) or np.any(self.parents >= j)):
            raise ValueError("parents[0] must be -1 and every other parent a joint index")
        self.feet = np.asarray(self.feet, dtype=int).reshape(2)
        if np.any((self.feet < 0) | (self.feet >= j)):
            raise ValueError(f"foot indices {self.feet.tolist()} out of range for {j} joints")
        self.in_contact = np.asarray(self.in_contact, dtype=bool).reshape(2)
        self.position = np.asarray(self.position, dtype=float).reshape(3)
        self.heading = float(self.heading)
        self.end_sites = np.asarray(self.end_sites, dtype=float).reshape(-1, 3)
        self.end_parents = np.asarray(self.end_parents, dtype=int).reshape(-1)
        if len(self.end_parents) != len(self.end_sites):
            raise ValueError("end_sites and end_parents must have the same length")
        if np.any((self.end_parents < 0) | (self.end_parents >= max(j, 1))):
            raise ValueError("end_parents must be joint indices")
        self.trail = np.asarray(self.trail, dtype=float).reshape(-1, 3)
        self.rotations = np.asarray(self.rotations, dtype=float).reshape(-1, 4)
        if len(self.rotations) not in (0, j):
            raise ValueError(f"rotations must be ({j}, 4) or empty, got {self.rotations.shape}")
        self.planted = (self.in_contact.copy() if self.planted is None
                        else np.asarray(self.planted, dtype=bool).reshape(2))

    @property
    def bones(self) -> np.ndarray:
        """(B, 2) index pairs into `points`: joint bones (parent, child), then end-site bones."""
        j = len(self.positions)
        child = np.arange(1, j)
        joint_bones = np.stack([self.parents[1:], child], axis=1) if j > 1 else np.zeros((0, 2), int)
        ends = np.stack([self.end_parents, j + np.arange(len(self.end_sites))], axis=1)
        return np.concatenate([joint_bones, ends]).astype(int)

    @property
    def points(self) -> np.ndarray:
        """(J + E, 3) joints then end sites."""
        return np.concatenate([self.positions, self.end_sites])


def foot_mask(parents: np.ndarray, end_parents: np.ndarray, feet: np.ndarray) -> np.ndarray:
    """(2, J + E) bool: the points that belong to each foot (the foot joint and everything below it).

    Once per skeleton (a loop over joints, parents before children).
    """
    parents = np.asarray(parents, dtype=int)
    j = len(parents)
    owner = np.full(j, -1)
    for side, f in enumerate(np.asarray(feet, dtype=int)):
        owner[f] = side
    for i in range(1, j):
        if owner[i] < 0 and owner[parents[i]] >= 0:
            owner[i] = owner[parents[i]]
    ends = owner[np.asarray(end_parents, dtype=int)] if len(end_parents) else np.zeros(0, int)
    all_owner = np.concatenate([owner, ends])
    return np.stack([all_owner == 0, all_owner == 1])


def from_components(skeleton: Skeleton, pose: GlobalPose, character: Character, contact: Contact,
                    locomotion: Locomotion, *, trail: np.ndarray | None = None,
                    sensor: SensorFrame | None = None, hud: HudInfo | None = None, gait: Gait | None = None,
                    rig: Any = None) -> RenderSnapshot:
    """A snapshot of one simulated character from its components (the simulation's `snapshot()`).

    End sites come from the skeleton's end offsets rotated by their joints' global rotations.
    The HUD's state, speeds and thresholds are filled from Locomotion and Contact; the remaining
    HUD fields (cadence, time, text, ...) come from `hud` if given. The planted feet are the
    mocap's while it drives the legs (Gait: weight > 0.5, as foot locking holds them), else the
    contacts; `rig` (the CharacterSpec) lets the renderer fit the skinned body.
    """
    from game.motion import quat

    positions = np.asarray(pose.positions, dtype=float)
    ends = np.zeros((0, 3))
    if len(skeleton.end_parents):
        rot = np.asarray(pose.rotations)[skeleton.end_parents]
        ends = positions[skeleton.end_parents] + quat.rotate(rot, skeleton.end_offsets)
    info = hud if hud is not None else HudInfo()
    info.state = locomotion.state
    info.speed = float(locomotion.speed)
    info.target_speed = float(locomotion.target_speed)
    info.collided = bool(locomotion.collided)
    info.p_max = np.broadcast_to(np.asarray(contact.p_max, dtype=float), (2,)).copy()   # shared or per foot
    info.v_max = np.broadcast_to(np.asarray(contact.v_max, dtype=float), (2,)).copy()
    view = None if sensor is None else SensorView(sensor.positions, sensor.confidence)
    planted = (np.asarray(gait.contacts, dtype=bool) if gait is not None and gait.weight > 0.5
               else np.asarray(contact.in_contact, dtype=bool))
    return RenderSnapshot(positions, skeleton.parents, character.feet, contact.in_contact, locomotion.position,
                          locomotion.heading, ends, skeleton.end_parents,
                          np.zeros((0, 3)) if trail is None else trail, info, view, np.asarray(pose.rotations),
                          planted, rig)
