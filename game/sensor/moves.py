"""The virtual performer's jumps and kicks (pure): where the feet and the pelvis go over one.

Shaped after the Kinder-Gator dev recordings (docs/actions.md):
- a jump: a counter-movement crouch (the hips sink 4-6 cm over about 0.3 s, the knees forward),
  the take-off (both feet leave together), a ballistic flight of the whole body (p565: the raw
  feet 7-10 cm up, about 0.3 s in the air), a landing that sinks again and recovers (0.3 s);
- a kick: the kicking foot swings from beside the other, forward and up (p565: 0.72 m ahead of the
  standing foot and 0.48 m up within about 0.3 s), back and down, the other foot planted, the trunk
  leaning back a little; about 0.75 s from lift-off to landing.

Every function takes the time since the move began (s) and the move's parameters, and returns
offsets the performer adds to its standing pose. Heights in metres, for a performer of height
`height`: the crouch and the kick scale with the body (REFERENCE_HEIGHT), the flight with the
jump's own `jump` parameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

G = 9.81                    # m/s^2
REFERENCE_HEIGHT = 1.75     # m: the proportions below are an adult's of this height
CROUCH = 0.05               # m the hips sink before a jump (p565 0.048; children's 0.03-0.1)
CROUCH_S = 0.32             # s of the counter-movement, down and back up to take-off
LAND_S = 0.3                # s of the landing's sink and recovery
LAND_SINK = 0.04            # m the hips sink on landing
KICK_S = 0.75               # s from the kicking foot's lift-off to its landing
KICK_APEX = 0.42            # of KICK_S, when the foot is farthest ahead


@dataclass(frozen=True)
class Move:
    """A jump or a kick under way: kind, start time (s), the foot (0 left, 1 right; a kick's),
    and its sizes: jump (m the feet leave the ground by), reach (m a kick's foot goes ahead of the
    standing foot), lift (m its foot rises)."""

    kind: str
    t0: float
    foot: int = 1
    jump: float = 0.12
    reach: float = 0.65
    lift: float = 0.4

    @property
    def flight_s(self) -> float:
        """A jump's time in the air: 2 sqrt(2 h / g)."""
        return 2.0 * math.sqrt(2.0 * self.jump / G)

    @property
    def duration(self) -> float:
        return CROUCH_S + self.flight_s + LAND_S if self.kind == "jump" else KICK_S


def _bump(x: float) -> float:
    """sin^2(pi x) on [0, 1], 0 outside: a smooth dip and return."""
    return math.sin(math.pi * x) ** 2 if 0.0 <= x <= 1.0 else 0.0


def jump_offsets(move: Move, s: float, height: float) -> tuple[float, float, bool]:
    """(pelvis dy, feet dy, in the air) s seconds into a jump: the crouch, the flight's parabola
    (both feet and the body together), the landing's sink."""
    scale = height / REFERENCE_HEIGHT
    flight = move.flight_s
    if s < CROUCH_S:
        return -CROUCH * scale * _bump(s / CROUCH_S), 0.0, False
    s -= CROUCH_S
    if s < flight:
        v0 = G * flight / 2.0
        y = max(v0 * s - 0.5 * G * s * s, 0.0)
        return y, y, True
    s -= flight
    if s < LAND_S:
        return -LAND_SINK * scale * _bump(s / LAND_S), 0.0, False
    return 0.0, 0.0, False


def kick_offsets(move: Move, s: float, height: float) -> tuple[np.ndarray, float, bool]:
    """((ahead, up) of the kicking foot from where it stood, the trunk's lean back (rad), the foot
    in the air) s seconds into a kick: a quick throw forward and up to its apex, a slower return."""
    scale = height / REFERENCE_HEIGHT
    u = s / KICK_S
    if not 0.0 <= u <= 1.0:
        return np.zeros(2), 0.0, False
    apex = KICK_APEX
    if u < apex:                           # thrown: ease in, fast through the middle
        a = u / apex
        ahead = 0.5 - 0.5 * math.cos(math.pi * a)
    else:                                  # back to where it stood
        a = (u - apex) / (1.0 - apex)
        ahead = 0.5 + 0.5 * math.cos(math.pi * a)
    up = math.sin(math.pi * u) ** 1.5 * min(1.0, 1.6 * ahead + 0.2)
    lean = math.radians(12.0) * math.sin(math.pi * u)
    return np.array([move.reach * ahead, move.lift * scale * up]), lean, True
