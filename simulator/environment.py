"""Gravity, ground contact, the lumped disturbance profiles and wind.

Ground: the plane z = 0 NED (home altitude 0 m AMSL). Resting, the centre of mass sits at
z = -gear_height. A vehicle at or below that height and not moving up is on the ground:
position clamped, velocity and rates zeroed, roll and pitch levelled (yaw kept). It stays
there until the upward world-frame force (everything but gravity) exceeds its weight.

Disturbance profiles are accelerations on the body states (u, v, w, p, q, r), as in paper
000's NDOB (see ERRATA): the body force is m d[0:3] and the body moment I d[3:6]. A profile
is active inside any configured window [start, end) of sim time, or while switched on by a
fault command.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable

from simulator.rigid_body import RigidBody

Accel6 = tuple[float, float, float, float, float, float]
ZERO6: Accel6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def paper000_eq40(t: float) -> Accel6:
    """Eq. (40) of paper 000: m/s^2 on u, v, w and rad/s^2 on p, q, r at sim time t (s)."""
    phase = math.pi * t / 20.0 - math.pi / 6.0
    return (0.0, 0.0, 2.0 * math.sin(phase), 1.7, 2.5, 2.0 * math.cos(phase) - 0.5)


def no_disturbance(t: float) -> Accel6:
    return ZERO6


DISTURBANCE_PROFILES: dict[str, Callable[[float], Accel6]] = {
    "paper000_eq40": paper000_eq40,
    "none": no_disturbance,
}


class Disturbance:
    """A named profile, its time windows and the fault switch."""

    def __init__(self, profile: str, windows_s: Iterable[tuple[float, float]]) -> None:
        if profile not in DISTURBANCE_PROFILES:
            known = ", ".join(sorted(DISTURBANCE_PROFILES))
            raise ValueError(f"unknown disturbance profile {profile!r}; known: {known}")
        wins = tuple((float(a), float(b)) for a, b in windows_s)
        for a, b in wins:
            if not a < b:
                raise ValueError(f"disturbance window [{a}, {b}]: start must precede end")
        self.profile = profile
        self._fn = DISTURBANCE_PROFILES[profile]
        self.windows_s = tuple(sorted(wins))
        self.switched_on = False  # by TRI_FAULT_DISTURBANCE_PROFILE
        self.time_origin_s = 0.0  # sim time that is t = 0 of the profile (paper 000 eq. 40 is periodic in t)

    def active(self, t: float) -> bool:
        if self.switched_on:
            return True
        return any(a <= t < b for a, b in self.windows_s)

    def accel(self, t: float) -> Accel6:
        """The profile's accelerations at t if active, else zeros."""
        return self._fn(t - self.time_origin_s) if self.active(t) else ZERO6


class Wind:
    """Constant wind with linear drag: f_ned = -c (v_ned - wind_ned). c = 0 turns it off."""

    def __init__(self, drag_coefficient_n_per_m_s: float = 0.0) -> None:
        if not (math.isfinite(drag_coefficient_n_per_m_s) and drag_coefficient_n_per_m_s >= 0.0):
            raise ValueError("linear drag coefficient must be finite and >= 0")
        self.drag = float(drag_coefficient_n_per_m_s)
        self.wind_ned = (0.0, 0.0, 0.0)

    def set_wind(self, wind_ned: tuple[float, float, float]) -> None:
        self.wind_ned = (float(wind_ned[0]), float(wind_ned[1]), float(wind_ned[2]))

    def force_ned(self, vx: float, vy: float, vz: float) -> tuple[float, float, float]:
        c = self.drag
        if c == 0.0:
            return (0.0, 0.0, 0.0)
        wx, wy, wz = self.wind_ned
        return (-c * (vx - wx), -c * (vy - wy), -c * (vz - wz))


class GroundContact:
    """The ground plane and the vehicle's contact state."""

    def __init__(self, gear_height_m: float, gravity_mps2: float, mass_kg: float) -> None:
        self.z_rest = -float(gear_height_m)
        self.weight = float(mass_kg) * float(gravity_mps2)
        self.on_ground = False
        self.touchdowns = 0

    def holds(self, upward_force_n: float) -> bool:
        """True while on the ground and the upward non-gravity force does not exceed the weight."""
        if not self.on_ground:
            return False
        if upward_force_n > self.weight:
            self.on_ground = False
            return False
        return True

    def settle(self, body: RigidBody) -> None:
        """After a step of free flight: put the body on the ground if it reached it going down."""
        if body.pz >= self.z_rest and body.vz >= 0.0:
            self.place(body)
            self.touchdowns += 1

    def place(self, body: RigidBody) -> None:
        """Rest the body on the ground below it, levelled, heading kept."""
        body.pz = self.z_rest
        body.vx = body.vy = body.vz = 0.0
        body.wx = body.wy = body.wz = 0.0
        qw, qx, qy, qz = body.qw, body.qx, body.qy, body.qz
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        body.qw, body.qx, body.qy, body.qz = math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)
        self.on_ground = True
