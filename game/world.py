"""The esper world of one simulation: the system order (declared once, here) and its entities.

    begin -> sensor -> retarget -> contact -> gesture(s) -> action -> navigation -> ground -> splice
    -> locomotion -> perform -> footlock -> output

| stage      | system                       | reads                                  | writes                    |
|------------|------------------------------|----------------------------------------|---------------------------|
| begin      | TickSystem                   | -                                      | Clock, Gestures.events    |
| sensor     | SensorSystem                 | SensorLink                             | SensorInput               |
| retarget   | RetargetSystem               | SensorInput, Retargeting               | Puppet                    |
| contact    | ContactSystem                | Puppet, Character                      | Contact                   |
| gesture    | WalkInPlace, RunInPlace,     | Puppet, Contact, SensorInput, Gestures,| Gestures, Stepping,       |
|            | Jump, Kick, plug-ins         | Retargeting, Motion                    | GestureState              |
| action     | ActionDirector               | Gestures, ActionClips, Locomotion*     | Action                    |
| navigation | NavigationSystem             | Gestures, Action                       | Navigation                |
| ground     | GroundSystem                 | Puppet, Contact, Character, Skeleton   | Grounding                 |
| splice     | SpliceSystem                 | Puppet, Grounding, Navigation,         | Pose (locals), Gait,      |
|            |                              | Stepping, Motion, Locomotion*          | SpliceState               |
| locomotion | LocomotionSystem             | Pose, Puppet, Navigation, Gait         | Locomotion, Pose (root)   |
| perform    | ActionPerformer              | Action, ActionClips, Pose, Locomotion, | Action, Pose, Locomotion, |
|            |                              | Character                              | Gait.plants, contacts (cleared) |
| footlock   | FootLockSystem               | Pose, Skeleton, Character, Gait,       | GlobalPose (only writer), |
|            |                              | Contact, Action                        | FootLock                  |
| output     | VmcOutSystem (with --vmc)    | GlobalPose, Locomotion, SensorInput    | - (a datagram: VMC out)   |

Everything within one tick sees this tick's sensor frame: there is no one-frame lag between
systems, except *: SpliceSystem blends curved clips for the turn rate LocomotionSystem asked for
on the previous tick (and stops walking when it was blocked by an obstacle then; a transition
is timed from last tick's placement frames), and an action starts turned onto last tick's heading
(systems.actions). esper runs
processors by descending priority; priorities are derived from this order.
"""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING

import numpy as np

from components.action import Action, ActionClips
from components.character import Character
from components.contact import Contact
from components.gesture import Gestures, GestureState, Stepping
from components.locomotion import Locomotion
from components.navigation import Navigation
from components.pose import GlobalPose, Pose
from components.puppet import Grounding, Puppet, Retargeting
from components.sensor import SensorInput, SensorLink
from components.splice import FootLock, Gait, Motion, SpliceState
from game.motion import quat
from game.motion import retarget as rt

if TYPE_CHECKING:
    import esper
    from game.clock import Clock
    from game.config import SimConfig
    from game.character import CharacterSpec

SYSTEM_ORDER: tuple[str, ...] = ("begin", "sensor", "retarget", "contact", "gesture", "action", "navigation",
                                 "ground", "splice", "locomotion", "perform", "footlock", "output")

_names = itertools.count()


def stage_priority(stage: str, index: int) -> int:
    """esper priority of the `index`-th system of a stage: earlier stages run first."""
    if stage not in SYSTEM_ORDER:
        raise ValueError(f"unknown stage {stage!r}; stages are {', '.join(SYSTEM_ORDER)}")
    return (len(SYSTEM_ORDER) - SYSTEM_ORDER.index(stage)) * 1000 - index


def new_world_name(prefix: str = "wipnav") -> str:
    return f"{prefix}-{next(_names)}"


def default_systems(clock: Clock, config: SimConfig, level=None, final_pose: bool = True) -> list[esper.Processor]:
    """The standard systems in order: walk and run in place, then the shipped action gestures that
    config.actions.gestures names (game.gestures; plug-ins are added after them), the ActionSystem's
    two stages around navigation, splice and locomotion; with `final_pose`, foot locking last
    (FootLockSystem, the only writer of GlobalPose)."""
    from systems.contact import ContactSystem
    from systems.footlock import FootLockSystem
    from systems.gesture import RunInPlaceSystem, WalkInPlaceSystem
    from systems.ground import GroundSystem
    from systems.locomotion import LocomotionSystem
    from systems.navigation import NavigationSystem
    from systems.retarget import RetargetSystem
    from systems.sensor import SensorSystem
    from systems.splice import SpliceSystem
    from systems.tick import TickSystem

    from game.gestures import load_gesture
    from systems.actions import ActionDirector, ActionPerformer

    lift = "knee" if config.contact.mode == "adaptive" and config.contact.knee else "height"
    return [TickSystem(clock), SensorSystem(clock, config.sensor), RetargetSystem(clock),
            ContactSystem(clock, config.contact), WalkInPlaceSystem(clock, config.walk, lift, config.splice),
            RunInPlaceSystem(clock, config.run, config.splice), *(load_gesture(g) for g in config.actions.gestures),
            ActionDirector(clock), NavigationSystem(config.locomotion.stop_s), GroundSystem(config.footlock),
            SpliceSystem(config.splice, clock), LocomotionSystem(config.locomotion, level),
            ActionPerformer(config.splice, level, config.locomotion.radius),
            *([FootLockSystem(config.footlock)] if final_pose else [])]


def character_components(spec: CharacterSpec, source, config: SimConfig, position: np.ndarray,
                         heading: float) -> list:
    """The components of one character entity, in their starting state."""
    from game.motion.action_clips import actions_for
    from game.motion.splice import library_for

    sk = spec.skeleton
    j = len(sk)
    rest_rot = quat.identity((j,))
    rest_pos = sk.rest_positions() - sk.rest_positions()[0] + spec.plan.p0
    loc = Locomotion(position=np.asarray(position, dtype=float).copy(), heading=heading, frame_yaw=heading)
    return [
        sk,
        Character(spec.name, spec.feet, spec.hips, spec.knees, spec.sole_height, spec.lower_body),
        SensorLink(source),
        SensorInput(),
        Retargeting(spec.plan, config.retarget, rt.RetargetState()),
        Puppet(rest_rot, spec.plan.p0.copy(), rest_rot.copy(), rest_pos),
        Grounding(),
        Contact.initial(config.contact),
        Gestures(),
        GestureState(),
        Stepping(),
        Navigation(),
        Gait(),
        SpliceState(),
        Motion(library_for(spec)),
        ActionClips(actions_for(spec)),
        Action(),
        FootLock(),
        Pose(rest_rot.copy(), spec.plan.p0.copy()),
        loc,
        GlobalPose(rest_rot.copy(), rest_pos + loc.position),
    ]
