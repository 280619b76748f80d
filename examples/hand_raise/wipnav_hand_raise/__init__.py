"""A wipnav gesture plug-in (examples/hand_raise; docs/gestures.md, "Adding a gesture").

Install it (pip install examples/hand_raise) and wipnav finds it by name:

    wipnav gestures                                  # lists hand_raise with its description
    wipnav run examples/hand_raise/wave.toml         # a scenario that names it
    wipnav analyze REC.csv --gesture hand_raise --json
"""

from __future__ import annotations

from game.sensor.frame import JOINTS
from systems.gesture import GestureSystem, GestureView

HEAD, RIGHT_HAND = JOINTS.index("head"), JOINTS.index("right_hand")


class HandRaise(GestureSystem):
    """The right hand above the head: a "raise" event, and "lower" when it comes down.

    It reads the sensor frame the tick received (sensor frame: +Y up) and keeps its one bit of
    memory in the character's GestureState (self.state / self.set_state), not in the system.
    """

    name = "hand_raise"

    def update(self, view: GestureView) -> None:
        frame = view.sensor.frame
        if frame is None or not view.fresh:
            return
        up = bool(frame.positions[RIGHT_HAND, 1] > frame.positions[HEAD, 1])
        if up != self.state(view, False):
            self.emit(view, "raise" if up else "lower", hand="right")
            self.set_state(view, up)
