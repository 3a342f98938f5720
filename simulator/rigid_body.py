"""6-DOF rigid body, fixed-step RK4, plain floats.

State (SI units, frames in the names):

* ``p_ned``      position of the centre of mass, NED, m
* ``v_ned``      velocity of the centre of mass, NED, m/s
* ``q``          attitude quaternion (w, x, y, z), rotates body FRD vectors into NED
* ``omega_frd``  body rates, FRD, rad/s

Equations (Newton-Euler, inertia diagonal in the body frame)::

    p' = v
    v' = R(q) f_body / m + a_world          (a_world: gravity and any world-frame force / m)
    q' = 1/2 q (x) (0, omega)
    I omega' = m_body - omega x (I omega)

The body force and moment are held constant over one step (zero-order hold, as an ESC and a
servo hold their output between control updates); the body rotates under them, so the
world-frame force changes inside the step and RK4 sees that. The quaternion is renormalised
after every step. The per-step code is written out in floats: a numpy call per stage would
cost more than the whole step.
"""

from __future__ import annotations

import math
from typing import NamedTuple

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


class RigidBodyState(NamedTuple):
    p_ned: Vec3
    v_ned: Vec3
    q: Quat
    omega_frd: Vec3


def rotate_body_to_ned(q: Quat, v: Vec3) -> Vec3:
    """R(q) v for a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    vx, vy, vz = v
    return (
        (1.0 - 2.0 * (y * y + z * z)) * vx + 2.0 * (x * y - w * z) * vy + 2.0 * (x * z + w * y) * vz,
        2.0 * (x * y + w * z) * vx + (1.0 - 2.0 * (x * x + z * z)) * vy + 2.0 * (y * z - w * x) * vz,
        2.0 * (x * z - w * y) * vx + 2.0 * (y * z + w * x) * vy + (1.0 - 2.0 * (x * x + y * y)) * vz,
    )


def rotate_ned_to_body(q: Quat, v: Vec3) -> Vec3:
    """R(q)^T v for a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    vx, vy, vz = v
    return (
        (1.0 - 2.0 * (y * y + z * z)) * vx + 2.0 * (x * y + w * z) * vy + 2.0 * (x * z - w * y) * vz,
        2.0 * (x * y - w * z) * vx + (1.0 - 2.0 * (x * x + z * z)) * vy + 2.0 * (y * z + w * x) * vz,
        2.0 * (x * z + w * y) * vx + 2.0 * (y * z - w * x) * vy + (1.0 - 2.0 * (x * x + y * y)) * vz,
    )


def quat_from_euler(roll: float, pitch: float, yaw: float) -> Quat:
    """Quaternion of the aerospace Z-Y-X (yaw, pitch, roll) sequence."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def euler_from_quat(q: Quat) -> Vec3:
    """(roll, pitch, yaw) in rad of the Z-Y-X sequence."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    pitch = math.asin(1.0 if s > 1.0 else -1.0 if s < -1.0 else s)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (roll, pitch, yaw)


class RigidBody:
    """Mass, diagonal inertia and the 13-float state, advanced by :meth:`step`."""

    __slots__ = (
        "mass",
        "inertia",
        "_inv_m",
        "_inv_i",
        "_gyro",
        "px",
        "py",
        "pz",
        "vx",
        "vy",
        "vz",
        "qw",
        "qx",
        "qy",
        "qz",
        "wx",
        "wy",
        "wz",
    )

    def __init__(self, mass_kg: float, inertia_diag_kgm2: Vec3, state: RigidBodyState | None = None) -> None:
        if not (mass_kg > 0.0 and all(i > 0.0 for i in inertia_diag_kgm2) and len(inertia_diag_kgm2) == 3):
            raise ValueError("mass and the three principal moments of inertia must be > 0")
        ix, iy, iz = (float(i) for i in inertia_diag_kgm2)
        self.mass = float(mass_kg)
        self.inertia: Vec3 = (ix, iy, iz)
        self._inv_m = 1.0 / self.mass
        self._inv_i: Vec3 = (1.0 / ix, 1.0 / iy, 1.0 / iz)
        # omega' = I^-1 M + (gyro_x wy wz, gyro_y wz wx, gyro_z wx wy), from -omega x (I omega)
        self._gyro: Vec3 = ((iy - iz) / ix, (iz - ix) / iy, (ix - iy) / iz)
        self.set_state(state or RigidBodyState((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))

    # --- state access (not in the hot path) ------------------------------------------------

    def set_state(self, s: RigidBodyState) -> None:
        self.px, self.py, self.pz = (float(v) for v in s.p_ned)
        self.vx, self.vy, self.vz = (float(v) for v in s.v_ned)
        qw, qx, qy, qz = (float(v) for v in s.q)
        n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if not n > 0.0:
            raise ValueError("attitude quaternion must be non-zero")
        self.qw, self.qx, self.qy, self.qz = qw / n, qx / n, qy / n, qz / n
        self.wx, self.wy, self.wz = (float(v) for v in s.omega_frd)

    @property
    def state(self) -> RigidBodyState:
        return RigidBodyState(
            (self.px, self.py, self.pz),
            (self.vx, self.vy, self.vz),
            (self.qw, self.qx, self.qy, self.qz),
            (self.wx, self.wy, self.wz),
        )

    @property
    def q(self) -> Quat:
        return (self.qw, self.qx, self.qy, self.qz)

    # --- dynamics --------------------------------------------------------------------------

    def derivative(self, s: RigidBodyState, f_body: Vec3, m_body: Vec3, a_world: Vec3) -> tuple[float, ...]:
        """The 13 state derivatives (p', v', q', omega') in the order of ``RigidBodyState``.

        The reference form for tests; :meth:`step` inlines the same expressions (its rotation
        written as f + 2 w (u x f) + 2 u x (u x f), u = (x, y, z), equal to R(q) f for a unit q).
        """
        qw, qx, qy, qz = s.q
        wx, wy, wz = s.omega_frd
        im = self._inv_m
        iix, iiy, iiz = self._inv_i
        gx, gy, gz = self._gyro
        ax, ay, az = rotate_body_to_ned(s.q, f_body)
        return (
            *s.v_ned,
            ax * im + a_world[0],
            ay * im + a_world[1],
            az * im + a_world[2],
            0.5 * (-qx * wx - qy * wy - qz * wz),
            0.5 * (qw * wx + qy * wz - qz * wy),
            0.5 * (qw * wy - qx * wz + qz * wx),
            0.5 * (qw * wz + qx * wy - qy * wx),
            m_body[0] * iix + gx * wy * wz,
            m_body[1] * iiy + gy * wz * wx,
            m_body[2] * iiz + gz * wx * wy,
        )

    def step(
        self,
        dt: float,
        fx: float,
        fy: float,
        fz: float,
        mx: float,
        my: float,
        mz: float,
        ax_w: float,
        ay_w: float,
        az_w: float,
    ) -> None:
        """Advance by ``dt`` s under body force (N), body moment (N m), world acceleration (m/s^2).

        Classic RK4. Position does not enter the derivative, so only v, q, omega are staged.
        """
        # RK4 in "half increments": j = (dt/2) * derivative, so the stage states are s0 + j1,
        # s0 + j2, s0 + 2 j3 and the result s0 + (j1 + 2 j2 + 2 j3 + j4) / 3. Folding dt/2 into the
        # constants saves a multiply per state per stage.
        h2 = 0.5 * dt
        c = h2 * self._inv_m
        fx *= c
        fy *= c
        fz *= c
        iix, iiy, iiz = self._inv_i
        ex = mx * iix * h2
        ey = my * iiy * h2
        ez = mz * iiz * h2
        gx, gy, gz = self._gyro
        gx *= h2
        gy *= h2
        gz *= h2
        hq = 0.5 * h2  # q' = 1/2 q (x) omega

        qw0, qx0, qy0, qz0 = self.qw, self.qx, self.qy, self.qz
        wx0, wy0, wz0 = self.wx, self.wy, self.wz

        # stage 1
        qw, qx, qy, qz, wx, wy, wz = qw0, qx0, qy0, qz0, wx0, wy0, wz0
        # R(q) f = f + 2 qw (u x f) + 2 u x (u x f), u = (qx, qy, qz)
        tx = 2.0 * (qy * fz - qz * fy)
        ty = 2.0 * (qz * fx - qx * fz)
        tz = 2.0 * (qx * fy - qy * fx)
        a1x = fx + qw * tx + qy * tz - qz * ty
        a1y = fy + qw * ty + qz * tx - qx * tz
        a1z = fz + qw * tz + qx * ty - qy * tx
        d1w = hq * (-qx * wx - qy * wy - qz * wz)
        d1x = hq * (qw * wx + qy * wz - qz * wy)
        d1y = hq * (qw * wy - qx * wz + qz * wx)
        d1z = hq * (qw * wz + qx * wy - qy * wx)
        e1x = ex + gx * wy * wz
        e1y = ey + gy * wz * wx
        e1z = ez + gz * wx * wy

        # stage 2
        qw, qx, qy, qz = qw0 + d1w, qx0 + d1x, qy0 + d1y, qz0 + d1z
        wx, wy, wz = wx0 + e1x, wy0 + e1y, wz0 + e1z
        tx = 2.0 * (qy * fz - qz * fy)
        ty = 2.0 * (qz * fx - qx * fz)
        tz = 2.0 * (qx * fy - qy * fx)
        a2x = fx + qw * tx + qy * tz - qz * ty
        a2y = fy + qw * ty + qz * tx - qx * tz
        a2z = fz + qw * tz + qx * ty - qy * tx
        d2w = hq * (-qx * wx - qy * wy - qz * wz)
        d2x = hq * (qw * wx + qy * wz - qz * wy)
        d2y = hq * (qw * wy - qx * wz + qz * wx)
        d2z = hq * (qw * wz + qx * wy - qy * wx)
        e2x = ex + gx * wy * wz
        e2y = ey + gy * wz * wx
        e2z = ez + gz * wx * wy

        # stage 3
        qw, qx, qy, qz = qw0 + d2w, qx0 + d2x, qy0 + d2y, qz0 + d2z
        wx, wy, wz = wx0 + e2x, wy0 + e2y, wz0 + e2z
        tx = 2.0 * (qy * fz - qz * fy)
        ty = 2.0 * (qz * fx - qx * fz)
        tz = 2.0 * (qx * fy - qy * fx)
        a3x = fx + qw * tx + qy * tz - qz * ty
        a3y = fy + qw * ty + qz * tx - qx * tz
        a3z = fz + qw * tz + qx * ty - qy * tx
        d3w = hq * (-qx * wx - qy * wy - qz * wz)
        d3x = hq * (qw * wx + qy * wz - qz * wy)
        d3y = hq * (qw * wy - qx * wz + qz * wx)
        d3z = hq * (qw * wz + qx * wy - qy * wx)
        e3x = ex + gx * wy * wz
        e3y = ey + gy * wz * wx
        e3z = ez + gz * wx * wy

        # stage 4
        qw, qx, qy, qz = qw0 + 2.0 * d3w, qx0 + 2.0 * d3x, qy0 + 2.0 * d3y, qz0 + 2.0 * d3z
        wx, wy, wz = wx0 + 2.0 * e3x, wy0 + 2.0 * e3y, wz0 + 2.0 * e3z
        tx = 2.0 * (qy * fz - qz * fy)
        ty = 2.0 * (qz * fx - qx * fz)
        tz = 2.0 * (qx * fy - qy * fx)
        a4x = fx + qw * tx + qy * tz - qz * ty
        a4y = fy + qw * ty + qz * tx - qx * tz
        a4z = fz + qw * tz + qx * ty - qy * tx
        d4w = hq * (-qx * wx - qy * wy - qz * wz)
        d4x = hq * (qw * wx + qy * wz - qz * wy)
        d4y = hq * (qw * wy - qx * wz + qz * wx)
        d4z = hq * (qw * wz + qx * wy - qy * wx)
        e4x = ex + gx * wy * wz
        e4y = ey + gy * wz * wx
        e4z = ez + gz * wx * wy

        # combine. The world acceleration is constant over the step and position does not enter
        # the derivative, so p gains dt v0 + dt^2/6 (a1 + a2 + a3) + dt^2/2 a_world exactly as RK4
        # would have it.
        third = 1.0 / 3.0
        ph = dt * third  # (dt^2 / 6) / (dt / 2)
        hh = 0.5 * dt * dt
        vx0, vy0, vz0 = self.vx, self.vy, self.vz
        self.px += dt * vx0 + ph * (a1x + a2x + a3x) + hh * ax_w
        self.py += dt * vy0 + ph * (a1y + a2y + a3y) + hh * ay_w
        self.pz += dt * vz0 + ph * (a1z + a2z + a3z) + hh * az_w
        self.vx = vx0 + third * (a1x + 2.0 * (a2x + a3x) + a4x) + dt * ax_w
        self.vy = vy0 + third * (a1y + 2.0 * (a2y + a3y) + a4y) + dt * ay_w
        self.vz = vz0 + third * (a1z + 2.0 * (a2z + a3z) + a4z) + dt * az_w
        qw = qw0 + third * (d1w + 2.0 * (d2w + d3w) + d4w)
        qx = qx0 + third * (d1x + 2.0 * (d2x + d3x) + d4x)
        qy = qy0 + third * (d1y + 2.0 * (d2y + d3y) + d4y)
        qz = qz0 + third * (d1z + 2.0 * (d2z + d3z) + d4z)
        n = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if qw < 0.0:
            n = -n
        self.qw, self.qx, self.qy, self.qz = qw * n, qx * n, qy * n, qz * n
        self.wx = wx0 + third * (e1x + 2.0 * (e2x + e3x) + e4x)
        self.wy = wy0 + third * (e1y + 2.0 * (e2y + e3y) + e4y)
        self.wz = wz0 + third * (e1z + 2.0 * (e2z + e3z) + e4z)
