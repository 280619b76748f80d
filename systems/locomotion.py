"""LocomotionSystem: places the character in the level (paper §3.3.3, SPEC §3.6).

Reads: Pose (local rotations; root in character space), Puppet, Navigation, Gait.
Writes: Locomotion, Pose (root position and rotation in the world).

Walking (Gait.weight > 0): the heading turns at the rate the selected mapping asks for (the user's
body angle, Fig. 7: "absolute" offset or "rate" with a dead zone); the blended clip's root motion of
this tick, expressed in its own heading frame, is rotated onto the character's heading (Fig. 6),
scaled by the transition weight (and the quick stop's brake, Navigation.brake) and moved through
the level (Level.move stops or slides the disc at obstacles: it never passes through one). The
pelvis is placed relative to that heading frame.
Puppetry: the character stays where it is and shows the live pose, the puppet's character space
carried by frame_yaw. In between, the two placements are blended by the transition weight. While
navigating, a probe step along the heading tells whether an obstacle blocks the way
(Locomotion.blocked): SpliceSystem then blends back to puppetry (the character steps in place with
the user, its feet planted) instead of walking on the spot against the wall; with "rate" heading the
body angle still turns it there, on the spot, so the user can turn away and walk on.
"""

from __future__ import annotations

import math

import esper
import numpy as np

from components.locomotion import Locomotion
from components.navigation import Navigation
from components.pose import Pose
from components.puppet import Puppet
from components.splice import Gait
from game.motion import locomotion as lm
from game.motion import quat
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from game.config import LocomotionSettings


class LocomotionSystem(esper.Processor):
    stage = "locomotion"

    def __init__(self, settings: LocomotionSettings, level=None) -> None:
        self.settings = settings
        self.level = level

    def process(self, dt: float) -> None:
        for _ent, (pose, puppet, nav, gait, loc) in esper.get_components(Pose, Puppet, Navigation, Gait,
                                                                         Locomotion):
            self.update(pose, puppet, nav, gait, loc, dt)

    def probe_blocked(self, position: np.ndarray, heading: float, speed: float, dt: float) -> bool:
        """Whether the level stops a step along the heading (the probe makes < 1/3 of its way)."""
        probe = lm.ground_displacement(heading, max(speed, 0.5) * max(dt, 1e-3))
        moved, hit, _ = self.level.move(position, probe, self.settings.radius)
        return bool(hit) and float(np.linalg.norm((moved - position)[[0, 2]])) < np.linalg.norm(probe) / 3.0

    def update(self, pose: Pose, puppet: Puppet, nav: Navigation, gait: Gait, loc: Locomotion,
               dt: float) -> None:
        s = self.settings
        loc.facing_raw, loc.flip_for = lm.reject_facing_flip(
            loc.facing_raw, puppet.facing_yaw, loc.flip_for, dt, math.radians(s.max_facing_step_deg), s.flip_accept_s)
        loc.facing = lm.smooth_angle(loc.facing, loc.facing_raw, dt, s.heading_halflife)
        w = gait.weight
        # per tick on floats (three or four at a time): the values of the NumPy forms, without
        # the per-call overhead that dominates on arrays this small
        start = loc.position.copy()
        sx, sy, sz = start.tolist()
        if w > 0.0:
            heading0 = loc.heading
            loc.turn_rate = lm.desired_turn_rate(loc.heading, loc.frame_yaw, loc.facing, s) if nav.active else 0.0
            loc.heading = lm.wrap_angle(heading0 + loc.turn_rate * dt)
            if s.heading_mode == "rate" and nav.active:
                loc.frame_yaw = lm.wrap_angle(loc.heading - loc.facing)
            elif s.heading_mode == "rate":
                # fading out of walking: the heading turns with the body as in puppetry (where
                # walking would set off), so heading = frame_yaw + facing still holds if walking
                # resumes before the fade ends; frozen, the reset above then turned the puppet's
                # placement at once (27 degrees in a tick, the body having turned meanwhile)
                loc.heading = lm.idle_heading(loc.frame_yaw, loc.facing, s)
            dx, _, dz = gait.root_delta.tolist()
            dx, dz = lm.clip_delta_to_world_floats(dx, dz, heading0)
            # the quick stop's brake slows the root with the user seen to stand still (the legs go on
            # stepping, the stance foot locked), and after the stop halts it within stop_s
            # (NavigationSystem): the character stops as the user does
            loc.brake = nav.brake if loc.state != "puppetry" else 1.0
            b = w * loc.brake
            disp = [b * dx, 0.0, b * dz]
        else:
            loc.turn_rate = 0.0
            if nav.active and loc.blocked and s.heading_mode == "rate":
                # stopped at an obstacle, stepping on: turn on the spot as the body angle asks,
                # as walking would (the user could not otherwise turn away from it: deadlock)
                loc.turn_rate = lm.desired_turn_rate(loc.heading, loc.frame_yaw, loc.facing, s)
                loc.frame_yaw = lm.wrap_angle(loc.frame_yaw + loc.turn_rate * dt)
            loc.heading = lm.idle_heading(loc.frame_yaw, loc.facing, s)
            disp = [0.0, 0.0, 0.0]
        if self.level is not None:
            disp_a = np.array(disp)
            new, loc.collided, _ = self.level.move(start, disp_a, s.radius)
            # a free full step needs no probe; a stopped, deflected or small (transition) one does
            full = np.linalg.norm(disp_a) >= 0.9 * max(nav.target_speed, 0.5) * dt
            loc.blocked = nav.active and (loc.collided or not full) and \
                self.probe_blocked(start, loc.heading, nav.target_speed, dt)
            new_xyz = new.tolist()
        else:
            new_xyz = [sx + disp[0], sy + disp[1], sz + disp[2]]
            new, loc.collided, loc.blocked = np.array(new_xyz), False, False
        loc.position = new
        loc.speed = math.hypot(new_xyz[0] - sx, new_xyz[2] - sz) / max(dt, 1e-9)
        loc.speed_state, loc.accel = lm.speed_damper(loc.speed_state, loc.accel, loc.speed, dt, s.speed_halflife)
        loc.target_speed = nav.target_speed if nav.active else 0.0
        loc.state = ("running" if gait.gait == "run" else "walking") if w > 0 else "puppetry"

        # the puppet's placement (character space carried by frame_yaw) and the walking one
        rot = np.array(pose.rotations, dtype=float)
        root, root_rot = lm.place_root_floats(new_xyz, loc.frame_yaw, np.asarray(pose.root_position).tolist(),
                                              rot[0].tolist())
        if w > 0.0:
            m_pos, m_rot = lm.place_root_floats(new_xyz, loc.heading, np.asarray(gait.pelvis_position).tolist(),
                                                np.asarray(gait.pelvis_rotation).tolist())
            root = [p + (m - p) * w for p, m in zip(root, m_pos, strict=True)]
            root_rot = quat.slerp_floats(root_rot, m_rot, w)
        rot[0] = root_rot
        pose.rotations = rot
        pose.root_position = np.array(root)
