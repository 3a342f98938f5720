"""What the health monitor tells the allocator, and what the allocator answers.

``ActuatorHealth`` is per rotor and per tilt joint (the allocators' own indexing, from the airframe's
``rotors``), immutable, with a ``version`` that changes whenever anything in it changes, so an
allocator compares one integer per tick and rebuilds its matrices only when the structure changed.

``Assessment`` is the allocator's verdict on a health: can it still balance the vehicle (produce the
wrench of a level hover, or what the airframe's balance is), and which axes it gives up doing so.
"""

from __future__ import annotations

import math
from typing import NamedTuple

AXIS_NAMES = ("x", "y", "z", "l", "m", "n")
AXIS_WORDS = ("forward force", "lateral force", "vertical thrust", "roll moment", "pitch moment", "yaw moment")


class ActuatorHealth(NamedTuple):
    version: int  # 0 for the nominal health; every published change increments it
    motor_efficiency: tuple[float, ...]  # per rotor, 0..1 (1 healthy, 0 dead); delivered / commanded thrust
    stuck_angle: tuple[tuple[float, ...], ...]  # per rotor, per joint: the angle it is stuck at (rad), NaN if free

    @property
    def nominal(self) -> bool:
        return all(e == 1.0 for e in self.motor_efficiency) and not any(
            math.isfinite(a) for joints in self.stuck_angle for a in joints)

    def dead(self, rotor: int) -> bool:
        return self.motor_efficiency[rotor] <= 0.0

    def structure(self) -> tuple[tuple[bool, ...], tuple[tuple[bool, ...], ...]]:
        """What changes the allocator's matrices: which motors are dead, which joints stuck (not the
        efficiencies of live motors, which only move limits)."""
        return (tuple(e <= 0.0 for e in self.motor_efficiency),
                tuple(tuple(math.isfinite(a) for a in joints) for joints in self.stuck_angle))


def nominal_health(joints_per_rotor: tuple[int, ...]) -> ActuatorHealth:
    return ActuatorHealth(0, (1.0,) * len(joints_per_rotor), tuple((math.nan,) * n for n in joints_per_rotor))


class Assessment(NamedTuple):
    controllable: bool
    reason: str  # "" when controllable and nothing is given up
    axes_given_up: int  # bit a (order x y z l m n) set: axis a not achieved at the balance wrench


CONTROLLABLE = Assessment(True, "", 0)


def axes_mask_text(mask: int) -> str:
    return ", ".join(w for a, w in enumerate(AXIS_WORDS) if mask >> a & 1) or "none"
