"""The terms of the three-input skew tri-rotor's model that its controller needs (paper 002).

Implements docs/models/skew_tri_3in.md from the airframe's geometry (rotor positions r_i and unit
thrust/spin axes d_i in body FRD, D = [d_1 d_2 d_3]); nothing about the paper's Sigma_r frame is
hard-coded. Body axes FRD, world NED (gravity (0, 0, +g)), w = the rotors' speeds relative to the
body (signed, rad/s), u = the motor torques (N m, on rotor i about d_i; the body feels -u_i d_i).

    T_i = k_p sgn(w_i) w_i^2,  F = sum T_i d_i,  sum r_i x F_i = sum T_i (r_i x d_i)
    H   = J_r omega + J_p sum w_i d_i
    N0  = sum r_i x F_i - D_r omega - omega x H              (the body moment without the motors)
    J_b omega' = N0 - D u,             J_b = J_r - J_p sum d_i d_i^T
    w'  = M_u u - (D_p / J_p) w - D^T J_b^-1 N0,   M_u = I / J_p + D^T J_b^-1 D
    xi'' = R F / m + g_ned
    xi''' = (1/m) R (omega x F + D diag(c) w') = a + A u,   c_i = 2 k_p |w_i|

A = (1/m) R D diag(c) M_u is invertible iff every w_i != 0 (the rank drop of the paper's q_e2). The
inverse used by the controller floors |w_i| at a positive speed (``w_floor``) so it never divides by
zero: near a stopped rotor the gain is bounded and wrong rather than infinite.

Everything per step is plain floats; numpy is used at construction only (three 3x3 inverses).
``circle_equilibrium`` is design-time (numpy): the relative equilibrium of circle motion, from which
guidance takes the natural revolution rate of a circle of a given radius. It is solved by Newton's
method with a finite-difference Jacobian (``_newton_root``), not scipy.optimize.fsolve: importing
scipy.optimize takes ~0.5 s, and guidance asks for a new radius's rate in flight (a DO_ORBIT): the
loop stood still for 185-470 ms when the vehicle first entered its circle. tests/test_output_zeroing.py
checks the root against the simulator's own equilibrium and against fsolve.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from airframes import Airframe
from autopilot.mathutil import Mat3, cross, euler_to_quat, mat_t_vec, mat_vec, quat_to_rotation
from autopilot.types import Vec3


def _rows(a: np.ndarray) -> Mat3:
    return (
        (float(a[0, 0]), float(a[0, 1]), float(a[0, 2])),
        (float(a[1, 0]), float(a[1, 1]), float(a[1, 2])),
        (float(a[2, 0]), float(a[2, 1]), float(a[2, 2])),
    )


class SkewRotorModel:
    """Model terms of a torque-driven, three-rotor airframe with fixed skew axes (plain floats)."""

    def __init__(self, airframe: Airframe) -> None:
        motor, vehicle = airframe.motor, airframe.vehicle
        if motor.kind != "torque":
            raise ValueError(f"{airframe.name}: the skew tri-rotor model needs torque-driven motors, "
                             f"got motor.kind = {motor.kind!r}")
        if len(airframe.rotors) != 3:
            raise ValueError(f"{airframe.name}: the skew tri-rotor model needs exactly 3 rotors")
        for i, rotor in enumerate(airframe.rotors):
            if rotor.tilt_joints or tuple(rotor.propellers) != (1,):
                raise ValueError(f"rotors[{i}]: expected one propeller, spin +1, on a fixed axis")
        self.mass = float(vehicle.mass_kg)
        self.g = float(vehicle.gravity_mps2)
        self.k_p = float(motor.thrust_coefficient)
        self.j_p = float(motor.rotor_inertia_kgm2)
        self.d_p = float(motor.rotor_viscosity_nms)
        self.j_r: Vec3 = tuple(float(x) for x in vehicle.inertia_kgm2)  # type: ignore[assignment]
        self.d_r: Vec3 = tuple(float(x) for x in vehicle.angular_damping_nms)  # type: ignore[assignment]
        if not (self.mass > 0 and self.k_p > 0 and self.j_p > 0 and min(self.j_r) > 0):
            raise ValueError(f"{airframe.name}: mass, k_p, J_p and J_r must be > 0")
        self.r: tuple[Vec3, Vec3, Vec3] = tuple(  # type: ignore[assignment]
            tuple(float(x) for x in rotor.position_frd_m) for rotor in airframe.rotors)
        self.d: tuple[Vec3, Vec3, Vec3] = tuple(  # type: ignore[assignment]
            tuple(float(x) for x in rotor.thrust_axis_frd) for rotor in airframe.rotors)
        self.r_cross_d: tuple[Vec3, Vec3, Vec3] = tuple(  # type: ignore[assignment]
            cross(ri, di) for ri, di in zip(self.r, self.d, strict=True))

        d_mat = np.array(self.d, dtype=float).T  # columns d_i
        if abs(np.linalg.det(d_mat)) < 1e-6:
            raise ValueError(f"{airframe.name}: the three thrust axes must be linearly independent")
        j_b = np.diag(self.j_r) - self.j_p * sum((np.outer(di, di) for di in self.d), np.zeros((3, 3)))
        if np.linalg.eigvalsh(0.5 * (j_b + j_b.T)).min() <= 0.0:
            raise ValueError(f"{airframe.name}: J_r - J_p sum d d^T must be positive definite")
        j_b_inv = np.linalg.inv(j_b)
        m_u = np.eye(3) / self.j_p + d_mat.T @ j_b_inv @ d_mat
        self.d_cols: Mat3 = _rows(d_mat)  # rows of D: (d_1x, d_2x, d_3x), ...
        self.d_inv: Mat3 = _rows(np.linalg.inv(d_mat))
        self.j_b_inv: Mat3 = _rows(j_b_inv)
        self.dt_jb_inv: Mat3 = _rows(d_mat.T @ j_b_inv)  # D^T J_b^-1
        self.m_u: Mat3 = _rows(m_u)
        self.m_u_inv: Mat3 = _rows(np.linalg.inv(m_u))

    # --- forces and moments ------------------------------------------------------------------

    def thrusts(self, w: Vec3) -> Vec3:
        k = self.k_p
        return (k * w[0] * abs(w[0]), k * w[1] * abs(w[1]), k * w[2] * abs(w[2]))

    def force_body(self, thrust: Vec3) -> Vec3:
        """F = sum T_i d_i (body FRD, N)."""
        return mat_vec(self.d_cols, thrust)

    def thrust_moment(self, thrust: Vec3) -> Vec3:
        """sum r_i x F_i (body FRD, N m)."""
        c1, c2, c3 = self.r_cross_d
        t1, t2, t3 = thrust
        return (t1 * c1[0] + t2 * c2[0] + t3 * c3[0],
                t1 * c1[1] + t2 * c2[1] + t3 * c3[1],
                t1 * c1[2] + t2 * c2[2] + t3 * c3[2])

    def reaction_moment(self, u: Vec3) -> Vec3:
        """sum u_i d_i: the body feels minus this."""
        return mat_vec(self.d_cols, u)

    def drift_moment(self, omega: Vec3, w: Vec3, thrust: Vec3) -> Vec3:
        """N0 = sum r_i x F_i - D_r omega - omega x H: every body moment but the motors' reaction."""
        jp = self.j_p
        dw = mat_vec(self.d_cols, w)
        h = (self.j_r[0] * omega[0] + jp * dw[0], self.j_r[1] * omega[1] + jp * dw[1],
             self.j_r[2] * omega[2] + jp * dw[2])
        gyro = cross(omega, h)
        m = self.thrust_moment(thrust)
        dr = self.d_r
        return (m[0] - dr[0] * omega[0] - gyro[0], m[1] - dr[1] * omega[1] - gyro[1],
                m[2] - dr[2] * omega[2] - gyro[2])

    # --- the affine dynamics -----------------------------------------------------------------

    def rotor_accel_drift(self, w: Vec3, n0: Vec3) -> Vec3:
        """w' at u = 0: -(D_p / J_p) w - D^T J_b^-1 N0."""
        s = self.d_p / self.j_p
        g = mat_vec(self.dt_jb_inv, n0)
        return (-s * w[0] - g[0], -s * w[1] - g[1], -s * w[2] - g[2])

    def rotor_accel(self, omega: Vec3, w: Vec3, u: Vec3) -> Vec3:
        """w' = M_u u + drift."""
        n0 = self.drift_moment(omega, w, self.thrusts(w))
        b = self.rotor_accel_drift(w, n0)
        mu = mat_vec(self.m_u, u)
        return (mu[0] + b[0], mu[1] + b[1], mu[2] + b[2])

    def body_accel(self, omega: Vec3, w: Vec3, u: Vec3) -> Vec3:
        """omega' = J_b^-1 (N0 - D u)."""
        n0 = self.drift_moment(omega, w, self.thrusts(w))
        du = mat_vec(self.d_cols, u)
        return mat_vec(self.j_b_inv, (n0[0] - du[0], n0[1] - du[1], n0[2] - du[2]))

    def jerk_affine(self, rot: Mat3, omega: Vec3, w: Vec3) -> tuple[Vec3, Mat3]:
        """(a, A) of xi''' = a + A u (NED, m/s^3); ``rot`` is body -> NED."""
        thrust = self.thrusts(w)
        f = self.force_body(thrust)
        n0 = self.drift_moment(omega, w, thrust)
        b = self.rotor_accel_drift(w, n0)
        k2 = 2.0 * self.k_p
        c = (k2 * abs(w[0]), k2 * abs(w[1]), k2 * abs(w[2]))
        wf = cross(omega, f)
        fd = mat_vec(self.d_cols, (c[0] * b[0], c[1] * b[1], c[2] * b[2]))
        inv_m = 1.0 / self.mass
        a = mat_vec(rot, ((wf[0] + fd[0]) * inv_m, (wf[1] + fd[1]) * inv_m, (wf[2] + fd[2]) * inv_m))
        # A = (1/m) R D diag(c) M_u, column by column
        cols = []
        for j in range(3):
            mj = (self.m_u[0][j] * c[0], self.m_u[1][j] * c[1], self.m_u[2][j] * c[2])
            bj = mat_vec(self.d_cols, mj)
            cols.append(mat_vec(rot, (bj[0] * inv_m, bj[1] * inv_m, bj[2] * inv_m)))
        amat: Mat3 = ((cols[0][0], cols[1][0], cols[2][0]), (cols[0][1], cols[1][1], cols[2][1]),
                      (cols[0][2], cols[1][2], cols[2][2]))
        return a, amat

    def rotor_accel_for_jerk(self, rot: Mat3, omega: Vec3, w: Vec3, force: Vec3, jerk_ned: Vec3,
                             w_floor: float) -> Vec3:
        """w' that gives xi''' = jerk_ned: diag(1/c) D^-1 (m R^T jerk - omega x F), |w_i| floored."""
        m = self.mass
        jb = mat_t_vec(rot, jerk_ned)
        wf = cross(omega, force)
        fdot = mat_vec(self.d_inv, (m * jb[0] - wf[0], m * jb[1] - wf[1], m * jb[2] - wf[2]))
        k2 = 2.0 * self.k_p
        return (fdot[0] / (k2 * max(abs(w[0]), w_floor)), fdot[1] / (k2 * max(abs(w[1]), w_floor)),
                fdot[2] / (k2 * max(abs(w[2]), w_floor)))

    def torques_for_rotor_accel(self, w: Vec3, n0: Vec3, w_dot: Vec3) -> Vec3:
        """u = M_u^-1 (w' - drift)."""
        b = self.rotor_accel_drift(w, n0)
        return mat_vec(self.m_u_inv, (w_dot[0] - b[0], w_dot[1] - b[1], w_dot[2] - b[2]))

    def torques_from_moment(self, thrust: Vec3, moment: Vec3) -> Vec3:
        """Invert the wrench seam: u = D^-1 (sum r_i x F_i - N)."""
        m = self.thrust_moment(thrust)
        return mat_vec(self.d_inv, (m[0] - moment[0], m[1] - moment[1], m[2] - moment[2]))

    def moment_from_torques(self, thrust: Vec3, u: Vec3) -> Vec3:
        """N = sum r_i x F_i - sum u_i d_i (the moment on the body the torques u give)."""
        m = self.thrust_moment(thrust)
        du = mat_vec(self.d_cols, u)
        return (m[0] - du[0], m[1] - du[1], m[2] - du[2])

    # --- design-time facts ---------------------------------------------------------------------

    def hover_rotor_speed(self) -> float:
        """Equal rotor speed whose thrusts carry the weight at the level attitude."""
        lift = sum(-di[2] for di in self.d)  # sum of d_i . up, up = -z_F
        if lift <= 0.0:
            raise ValueError("the rotors' thrust axes give no lift at the level attitude")
        return math.sqrt(self.mass * self.g / (lift * self.k_p))


class CircleEquilibrium(NamedTuple):
    """Relative equilibrium of circle motion: constant in a frame turning with the orbit."""

    radius_m: float
    rate_rad_s: float  # revolution rate = body yaw rate, NED (> 0 clockwise seen from above)
    roll_rad: float
    pitch_rad: float
    rotor_speed_rad_s: Vec3
    torque_nm: Vec3


ROOT_TOL = 1e-9  # the largest residual of a root (m/s^2, 1e3 rad/s^2, N m; rounding leaves ~4e-12)
ROOT_STEPS = 30  # (4-6 from the level spin to any circle up to 20 m)


def _newton_root(fun: Callable[[np.ndarray], np.ndarray], z0: np.ndarray) -> np.ndarray | None:
    """A root of fun near z0: Newton's full steps with a central-difference Jacobian. Full steps: the
    first ones raise |r| (852 m/s^2 after the first from the level spin towards a 3 m circle, 0.08 after
    the third), so a descent test on |r| cut them to 1/32 and Newton crawled; from there they converge
    quadratically. None where it does not reach ROOT_TOL in ROOT_STEPS, or the Jacobian is singular."""
    z = np.array(z0, dtype=float)
    r = fun(z)
    for _ in range(ROOT_STEPS):
        if not np.all(np.isfinite(r)):
            return None
        if float(np.abs(r).max()) <= ROOT_TOL:
            return z
        jac = np.empty((r.size, z.size))
        for k in range(z.size):
            h = 1e-6 * (1.0 + abs(z[k]))
            up, down = z.copy(), z.copy()
            up[k] += h
            down[k] -= h
            jac[:, k] = (fun(up) - fun(down)) / (2.0 * h)
        try:
            z = z + np.linalg.solve(jac, -r)
        except np.linalg.LinAlgError:
            return None
        r = fun(z)
    return z if np.all(np.isfinite(r)) and float(np.abs(r).max()) <= ROOT_TOL else None


def circle_residual(model: SkewRotorModel, radius_m: float) -> Callable[[np.ndarray], np.ndarray]:
    """The equations of the steady circle of radius ``radius_m`` with the front (x_F) at the centre,
    as a function of z = roll, pitch, w (3), u (3), rate: the centripetal acceleration, omega' = 0 and
    w' = 0, with omega = R^T (0, 0, rate) and the vehicle at angle 0 of the circle (yaw = pi, facing -x
    towards the centre). Zero at the circle's relative equilibrium."""
    def residual(z: np.ndarray) -> np.ndarray:
        roll, pitch = float(z[0]), float(z[1])
        w = (float(z[2]), float(z[3]), float(z[4]))
        u = (float(z[5]), float(z[6]), float(z[7]))
        rate = float(z[8])
        rot = quat_to_rotation(euler_to_quat(roll, pitch, math.pi))
        omega = mat_t_vec(rot, (0.0, 0.0, rate))
        thrust = model.thrusts(w)
        acc = mat_vec(rot, model.force_body(thrust))
        wdot_body = model.body_accel(omega, w, u)
        wdot_rot = model.rotor_accel(omega, w, u)
        m = model.mass
        return np.array([
            acc[0] / m + radius_m * rate * rate, acc[1] / m, acc[2] / m + model.g,
            *(x * 1e3 for x in wdot_body), *(x * model.j_p for x in wdot_rot)])
    return residual


def circle_start(model: SkewRotorModel) -> np.ndarray:
    """Where the root is sought from: the level spin in place (hover speed, the torques that hold it)."""
    w_h = model.hover_rotor_speed()
    dir0 = sum(model.d_p * w_h * di[2] for di in model.d)  # reaction torque's z component at hover
    spin = model.thrust_moment(model.thrusts((w_h, w_h, w_h)))[2] - dir0
    # level spin about z_F: D_r omega_z balances the z moment, gyroscopic terms vanish by symmetry
    rate0 = spin / model.d_r[2] if model.d_r[2] > 0 else 0.0
    u0 = model.d_p * w_h
    return np.array([0.0, 0.0, w_h, w_h, w_h, u0, u0, u0, rate0])


def circle_equilibrium(model: SkewRotorModel, radius_m: float) -> CircleEquilibrium:
    """Design time (numpy, ~2 ms): the steady circle of radius ``radius_m`` (``circle_residual``'s root
    from ``circle_start``); radius 0 is the steady spin in place at the level attitude (the model
    page's Omega_0)."""
    residual = circle_residual(model, radius_m)
    z = _newton_root(residual, circle_start(model))
    if z is None:  # (a root is one within ROOT_TOL)
        raise ValueError(f"no circle equilibrium found for radius {radius_m} m")
    return CircleEquilibrium(float(radius_m), float(z[8]), float(z[0]), float(z[1]),
                             (float(z[2]), float(z[3]), float(z[4])), (float(z[5]), float(z[6]), float(z[7])))
