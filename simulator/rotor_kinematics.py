"""Body wrench of tilting rotors, from the airframe geometry alone.

Deliberately first principles, independent of the papers' closed-form effectiveness
(paper 000 eq. 5/6/23): the autopilot's model is checked against this.

For arm i with tilt-joint chain (a_1, theta_1), ..., (a_n, theta_n) and zero-tilt thrust axis t::

    d_i = R(a_1, theta_1) R(a_2, theta_2) ... R(a_n, theta_n) t      (Rodrigues rotations)

The first joint's axis is fixed in the body; each later joint rides on the one before, so its
axis is given in the frame of its predecessor and the rotations compose left to right. Every
propeller j of the arm runs at the arm's speed w and gives thrust k_f w^2 along d_i and the
reaction drag torque -s_j k_t w^2 d_i (s_j = +1 spins positively about the thrust axis). About
the centre of mass::

    F_i = n_i k_f w^2 d_i
    M_i = r_i x F_i - (sum_j s_j) k_t w^2 d_i

Rotor gyroscopic moments are not modelled: paper 000 neglects them (assumption 4) and a
coaxial counter-rotating pair at one speed cancels its own angular momentum.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from airframes.schema import Airframe

Vec3 = tuple[float, float, float]
MAX_FAST_JOINTS = 2
Wrench = tuple[float, float, float, float, float, float]


def rodrigues(axis: Vec3, angle: float, v: Vec3) -> Vec3:
    """Rotate ``v`` by ``angle`` rad about the unit ``axis`` (right hand)."""
    ax, ay, az = axis
    vx, vy, vz = v
    c = math.cos(angle)
    s = math.sin(angle)
    k = (ax * vx + ay * vy + az * vz) * (1.0 - c)
    return (
        vx * c + (ay * vz - az * vy) * s + ax * k,
        vy * c + (az * vx - ax * vz) * s + ay * k,
        vz * c + (ax * vy - ay * vx) * s + az * k,
    )


def thrust_direction(thrust_axis: Vec3, joint_axes: Sequence[Vec3], joint_angles: Sequence[float]) -> Vec3:
    """Unit thrust direction in body FRD after the tilt-joint chain (first joint nearest the body)."""
    if len(joint_axes) != len(joint_angles):
        raise ValueError(f"{len(joint_axes)} joints but {len(joint_angles)} angles")
    d = thrust_axis
    for axis, angle in zip(reversed(joint_axes), reversed(joint_angles), strict=True):
        d = rodrigues(axis, angle, d)
    return d


class ArmGeometry(NamedTuple):
    position_frd_m: Vec3
    thrust_axis_frd: Vec3
    joint_axes: tuple[Vec3, ...]
    n_propellers: int
    spin_sum: int  # sum of the propellers' spin directions


class RotorKinematics:
    """Wrench of all arms for given arm speeds (rad/s) and joint angles (rad, per arm, chain order)."""

    def __init__(self, airframe: Airframe) -> None:
        self.k_f = airframe.motor.thrust_coefficient
        self.k_t = airframe.motor.drag_coefficient
        self.arms = tuple(
            ArmGeometry(
                r.position_frd_m,
                r.thrust_axis_frd,
                tuple(j.axis_frd for j in r.tilt_joints),
                len(r.propellers),
                sum(r.propellers),
            )
            for r in airframe.rotors
        )
        self._plan = tuple(self._arm_plan(a) for a in self.arms)
        self._cache_key: tuple[float, ...] | None = None
        self._cache: tuple[tuple[float, ...], ...] = ()

    def _arm_plan(self, a: ArmGeometry) -> tuple[float, ...]:
        """Constants of one arm for :meth:`wrench_flat` (chains of up to two joints).

        The second joint's rotation of the constant t is split as R(a2, b) t = A + B cos b + C sin b
        (A = (a2.t) a2, B = t - A, C = a2 x t); a missing joint is one at angle 0 about any axis.
        """
        if len(a.joint_axes) > MAX_FAST_JOINTS:
            raise ValueError(f"wrench_flat handles at most {MAX_FAST_JOINTS} tilt joints per arm")
        axes = list(a.joint_axes) + [(1.0, 0.0, 0.0)] * (MAX_FAST_JOINTS - len(a.joint_axes))
        (a1x, a1y, a1z), (a2x, a2y, a2z) = axes
        tx, ty, tz = a.thrust_axis_frd
        k = a2x * tx + a2y * ty + a2z * tz
        big_a = (k * a2x, k * a2y, k * a2z)
        big_b = (tx - big_a[0], ty - big_a[1], tz - big_a[2])
        big_c = (a2y * tz - a2z * ty, a2z * tx - a2x * tz, a2x * ty - a2y * tx)
        return (
            *a.position_frd_m,
            a.n_propellers * self.k_f,
            -a.spin_sum * self.k_t,
            a1x,
            a1y,
            a1z,
            *big_a,
            *big_b,
            *big_c,
        )

    @property
    def n_arms(self) -> int:
        return len(self.arms)

    def arm_thrust(self, arm: int, speed_rad_s: float) -> float:
        """Thrust of one arm's propellers together at ``speed_rad_s`` (N)."""
        return self.arms[arm].n_propellers * self.k_f * speed_rad_s * speed_rad_s

    def directions(self, joint_angles: Sequence[Sequence[float]]) -> list[Vec3]:
        return [
            thrust_direction(a.thrust_axis_frd, a.joint_axes, ang)
            for a, ang in zip(self.arms, joint_angles, strict=True)
        ]

    def wrench(
        self, speeds_rad_s: Sequence[float], joint_angles: Sequence[Sequence[float]]
    ) -> tuple[Wrench, tuple[float, ...]]:
        """Body wrench (Fx, Fy, Fz [N], L, M, N [N m]) about the CG, and each arm's thrust (N).

        ``joint_angles[i]`` lists arm i's joint angles, first joint (nearest the body) first.
        """
        fx = fy = fz = lx = my = nz = 0.0
        thrusts = []
        for arm, w, d in zip(self.arms, speeds_rad_s, self.directions(joint_angles), strict=True):
            rx, ry, rz = arm.position_frd_m
            dx, dy, dz = d
            w2 = w * w
            thrust = arm.n_propellers * self.k_f * w2
            tq = -arm.spin_sum * self.k_t * w2
            thrusts.append(thrust)
            f1, f2, f3 = thrust * dx, thrust * dy, thrust * dz
            fx += f1
            fy += f2
            fz += f3
            lx += ry * f3 - rz * f2 + tq * dx
            my += rz * f1 - rx * f3 + tq * dy
            nz += rx * f2 - ry * f1 + tq * dz
        return (fx, fy, fz, lx, my, nz), tuple(thrusts)

    def wrench_flat(
        self, speeds_rad_s: Sequence[float], angles_rad: Sequence[float], thrusts_out: list[float]
    ) -> Wrench:
        """:meth:`wrench` for the hot loop: ``angles_rad`` holds two slots per arm (first joint,
        second joint; 0 where the arm has no such joint); each arm's thrust is written into
        ``thrusts_out``. Same physics, written out in floats.

        Per arm the wrench is w^2 times a vector that depends on the joint angles only; those
        vectors are cached while the angles stay the same (servos at rest between setpoints).
        """
        key = tuple(angles_rad)
        if key != self._cache_key:
            self._cache_key = key
            self._cache = self._per_w2(key)
        fx = fy = fz = lx = my = nz = 0.0
        for i, (kf, ex, ey, ez, mx, my_, mz) in enumerate(self._cache):
            w = speeds_rad_s[i]
            w2 = w * w
            thrusts_out[i] = kf * w2
            fx += ex * w2
            fy += ey * w2
            fz += ez * w2
            lx += mx * w2
            my += my_ * w2
            nz += mz * w2
        return (fx, fy, fz, lx, my, nz)

    def _per_w2(self, angles_rad: Sequence[float]) -> tuple[tuple[float, ...], ...]:
        """Per arm: (thrust, force x y z, moment x y z) per unit w^2 at these joint angles."""
        cos = math.cos
        sin = math.sin
        out = []
        for i, (rx, ry, rz, kf, kt, ax, ay, az, pax, pay, paz, pbx, pby, pbz, pcx, pcy, pcz) in enumerate(self._plan):
            c = cos(angles_rad[2 * i + 1])
            s = sin(angles_rad[2 * i + 1])
            ux = pax + pbx * c + pcx * s
            uy = pay + pby * c + pcy * s
            uz = paz + pbz * c + pcz * s
            c = cos(angles_rad[2 * i])
            s = sin(angles_rad[2 * i])
            k = (ax * ux + ay * uy + az * uz) * (1.0 - c)
            dx = ux * c + (ay * uz - az * uy) * s + ax * k
            dy = uy * c + (az * ux - ax * uz) * s + ay * k
            dz = uz * c + (ax * uy - ay * ux) * s + az * k
            f1, f2, f3 = kf * dx, kf * dy, kf * dz
            out.append(
                (
                    kf,
                    f1,
                    f2,
                    f3,
                    ry * f3 - rz * f2 + kt * dx,
                    rz * f1 - rx * f3 + kt * dy,
                    rx * f2 - ry * f1 + kt * dz,
                )
            )
        return tuple(out)
