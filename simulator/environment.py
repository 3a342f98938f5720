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
from simulator.rotor_body import RotorBody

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


def _rotation_vector_between(q0: tuple[float, float, float, float],
                             q1: tuple[float, float, float, float]) -> tuple[float, float, float]:
    """The rotation (body axes of q0, rad) that takes attitude q0 to q1: 2 log(q0^-1 q1)."""
    w0, x0, y0, z0 = q0[0], -q0[1], -q0[2], -q0[3]  # conjugate
    w1, x1, y1, z1 = q1
    w = w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1
    x = w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1
    y = w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1
    z = w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1
    if w < 0.0:  # the short way round
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    if n < 1e-12:
        return (0.0, 0.0, 0.0)
    k = 2.0 * math.atan2(n, w) / n
    return (x * k, y * k, z * k)


class GroundContact:
    """The ground plane and the vehicle's contact state.

    A touchdown stops and levels the body within one physics step (no gear dynamics). What it did is kept
    until the next truth snapshot takes it (``take_impulse``): the velocity it took away (NED), the
    attitude at the contact, and the levelling's rotation (body axes, a rotation vector). The snapshot
    gives the accelerometer the impact as the mean deceleration over its interval, read in the attitude
    of the contact, and the gyro the levelling over the next interval: impact, then settling on the gear,
    as an integrating IMU's delta velocity and delta angle would report them. Without them the EKF kept
    descending at the touchdown speed below the ground and refused the barometer, and after paper 002's
    tilted spin it kept the tilt and refused the compass."""

    def __init__(self, gear_height_m: float, gravity_mps2: float, mass_kg: float) -> None:
        self.z_rest = -float(gear_height_m)
        self.weight = float(mass_kg) * float(gravity_mps2)
        self.on_ground = False
        self.touchdowns = 0
        self._impulse: tuple[tuple[float, float, float], tuple[float, float, float, float],
                             tuple[float, float, float]] | None = None

    def holds(self, upward_force_n: float) -> bool:
        """True while on the ground and the upward non-gravity force does not exceed the weight."""
        if not self.on_ground:
            return False
        if upward_force_n > self.weight:
            self.on_ground = False
            return False
        return True

    def settle(self, body: RigidBody | RotorBody) -> None:
        """After a step of free flight: put the body on the ground if it reached it going down."""
        if body.pz >= self.z_rest and body.vz >= 0.0:
            dv = (-body.vx, -body.vy, -body.vz)
            q_contact = (body.qw, body.qx, body.qy, body.qz)
            self.place(body)
            self.touchdowns += 1
            turn = _rotation_vector_between(q_contact, (body.qw, body.qx, body.qy, body.qz))
            old = self._impulse  # a second touchdown within one snapshot interval (a bounce): add them
            if old is not None:
                dv = (old[0][0] + dv[0], old[0][1] + dv[1], old[0][2] + dv[2])
                q_contact = old[1]
                turn = (old[2][0] + turn[0], old[2][1] + turn[1], old[2][2] + turn[2])
            self._impulse = (dv, q_contact, turn)

    def take_impulse(self) -> tuple[tuple[float, float, float], tuple[float, float, float, float],
                                    tuple[float, float, float]] | None:
        """What touchdowns did since the last call: the velocity change (NED, m/s), the attitude at the
        contact (w, x, y, z) and the levelling's rotation (body FRD, rad); None if none."""
        out, self._impulse = self._impulse, None
        return out

    def place(self, body: RigidBody | RotorBody) -> None:
        """Rest the body on the ground below it, levelled, heading kept."""
        body.pz = self.z_rest
        body.vx = body.vy = body.vz = 0.0
        body.wx = body.wy = body.wz = 0.0
        qw, qx, qy, qz = body.qw, body.qx, body.qy, body.qz
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        body.qw, body.qx, body.qy, body.qz = math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)
        self.on_ground = True
