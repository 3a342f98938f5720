"""What a health-aware allocator reports: the axes an allocation gives up, and its verdict on a health.

Both compare wrenches in acceleration units (forces / m, moments / inertia; prioritized.py), so one
threshold fits every axis:

* an axis is *given up* when the achieved wrench misses the requested one on it by more than
  1e-3 m/s^2 (or rad/s^2): 1.5 mN on the 1.5 kg vehicle, far below anything it would feel;
* a health leaves the vehicle *uncontrollable* when the best allocation of the balance wrench (the
  level hover, Z = -m g, nothing else) misses any axis by more than 0.05 m/s^2 (rad/s^2): no steady
  hover is left to hold. Not only thrust, roll and pitch: a vehicle that keeps its attitude and
  height but cannot cancel a sideways force (paper 001's square allocation with a servo stuck away
  from its hover angle: 1.5 m/s^2 for 0.44 rad) flies away as surely, only more slowly (325 m in
  20 s in the SIL), and a yaw moment it cannot cancel spins it up without bound.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from airframes import Airframe
from autopilot.health.types import AXIS_WORDS, CONTROLLABLE, ActuatorHealth, Assessment, axes_mask_text

BALANCE_AXES = (0, 1, 2, 3, 4, 5)  # every axis: see above
GIVE_UP_TOL = 1e-3
UNBALANCED_TOL = 0.05
UNITS = ("N", "N", "N", "N m", "N m", "N m")


def axes_not_achieved(requested: Sequence[float], achieved: Sequence[float], row_scale: Sequence[float]) -> int:
    """Bit a (x y z l m n) set where the achieved wrench misses the request on axis a."""
    mask = 0
    for a in range(6):
        if abs(requested[a] - achieved[a]) * row_scale[a] > GIVE_UP_TOL:
            mask |= 1 << a
    return mask


def describe(airframe: Airframe, health: ActuatorHealth) -> str:
    parts = []
    for i, e in enumerate(health.motor_efficiency):
        name = f"motor {i + 1} ({airframe.rotors[i].name})"
        if e <= 0.0:
            parts.append(f"{name} dead")
        elif e < 1.0:
            parts.append(f"{name} at {e:.2f}")
    for i, joints in enumerate(health.stuck_angle):
        for j, angle in enumerate(joints):
            if math.isfinite(angle):
                parts.append(f"{airframe.rotors[i].name}.{airframe.rotors[i].tilt_joints[j].name} stuck at "
                             f"{angle:.2f} rad")
    return ", ".join(parts) or "all actuators healthy"


def assess_balance(airframe: Airframe, health: ActuatorHealth, balance: Sequence[float], achieved: Sequence[float],
                   row_scale: Sequence[float]) -> Assessment:
    """The verdict on a health from the best allocation of the balance wrench it leaves."""
    err = [achieved[a] - balance[a] for a in range(6)]
    lost = axes_not_achieved(balance, achieved, row_scale)
    short = [a for a in BALANCE_AXES if abs(err[a]) * row_scale[a] > UNBALANCED_TOL]
    what = describe(airframe, health)
    if short:  # the axes missed are the lowest priorities the others left short
        detail = ", ".join(f"{AXIS_WORDS[a]} off by {abs(err[a]):.2f} {UNITS[a]}" for a in short)
        return Assessment(False, f"{what}: cannot hover ({detail})", lost)
    if lost:
        return Assessment(True, f"{what}: {axes_mask_text(lost)} given up at hover", lost)
    return Assessment(True, "", 0)


class HealthAware:
    """``set_health`` of an allocator whose arms are limited to ``full_limit`` times their efficiency
    (thrust on paper 000, squared speed on paper 001). The allocator provides ``_build_plan(health)``
    (its matrices for a structure: which motors are dead, which servos stuck) and
    ``_balance_achieved(wrench)`` (what its best allocation of a wrench achieves)."""

    airframe: Airframe
    health: ActuatorHealth
    assessment: Assessment
    row_scale: Sequence[float]
    full_limit: float
    _plan: Any
    _duals: list[list[float]] | None
    _radius: list[float]

    def _build_plan(self, health: ActuatorHealth) -> Any:
        raise NotImplementedError

    def _balance_achieved(self, wrench: tuple[float, ...]) -> Sequence[float]:
        raise NotImplementedError

    def set_health(self, health: ActuatorHealth) -> Assessment:
        """Take the monitor's health (a new structure rebuilds the matrices); the verdict on it."""
        if health.version == self.health.version and health == self.health:
            return self.assessment
        if health.structure() != self.health.structure():
            self._plan = self._build_plan(health)
            self._duals = None
        self.health = health
        self._radius = [max(e, 0.0) * self.full_limit for e in health.motor_efficiency]
        self.assessment = self._assess()
        return self.assessment

    def _assess(self) -> Assessment:
        if self.health.nominal:
            return CONTROLLABLE
        g = self.airframe.vehicle.mass_kg * self.airframe.vehicle.gravity_mps2
        hover = (0.0, 0.0, -g, 0.0, 0.0, 0.0)
        return assess_balance(self.airframe, self.health, hover, self._balance_achieved(hover), self.row_scale)
