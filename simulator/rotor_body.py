"""A rigid body carrying torque-driven rotors on fixed axes (paper 002), integrated by RK4.

First principles, written in angular momenta rather than in the rates the controller uses
(docs/models/skew_tri_3in.md derives the rate form; tests hold the two against each other):

* the total angular momentum about the centre of mass, in body axes,
      H = J_r omega + J_p sum_i w_i d_i          (J_r: the vehicle with its rotors locked)
  obeys Euler's law in the rotating frame  H' = N_ext - omega x H,  with
      N_ext = sum_i r_i x F_i  - D_r omega  - D_p sum_i w_i d_i  + N_disturbance
  (thrust, body drag and the air's torque on each rotor; the motor torques are internal);
* each rotor's axial angular momentum  L_i = J_p (w_i + d_i . omega)  (w_i relative to the body,
  about its fixed axis d_i) obeys  L_i' = u_i - D_p w_i  (motor torque and air; an axisymmetric
  rotor on a body-fixed axis has no gyroscopic term about its own axis);
* rates from momenta: omega = J_b^-1 (H - sum_i L_i d_i),  w_i = L_i / J_p - d_i . omega,
  J_b = J_r - J_p sum_i d_i d_i^T;
* thrust F_i = k_f sgn(w_i) w_i^2 d_i (bidirectional), translation m v' = R(q) F + m a_world,
  q' = 1/2 q (x) (0, omega).

Motor torques, world acceleration (gravity, wind) and the disturbance are held over a step. The
public state is (p, v, q, omega, w) in the same attribute names as ``RigidBody`` (px ... wz), so
the ground contact can clamp it; momenta are formed from it at the start of every step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from simulator.rigid_body import Quat, Vec3, rotate_body_to_ned


class RotorBody:
    def __init__(self, mass_kg: float, inertia_diag_kgm2: Vec3, rotor_positions: Sequence[Vec3],
                 rotor_axes: Sequence[Vec3], thrust_coefficient: float, rotor_inertia_kgm2: float,
                 rotor_viscosity_nms: float, body_damping_nms: Vec3) -> None:
        if not (mass_kg > 0.0 and min(inertia_diag_kgm2) > 0.0 and rotor_inertia_kgm2 > 0.0):
            raise ValueError("mass, inertia and rotor inertia must be > 0")
        self.mass = float(mass_kg)
        self.n = len(rotor_axes)
        self.r = [tuple(float(c) for c in p) for p in rotor_positions]
        self.d = [tuple(float(c) for c in a) for a in rotor_axes]
        self.k_f = float(thrust_coefficient)
        self.j_p = float(rotor_inertia_kgm2)
        self.d_p = float(rotor_viscosity_nms)
        self.damping = tuple(float(c) for c in body_damping_nms)
        self.j_r = tuple(float(c) for c in inertia_diag_kgm2)
        import numpy as np  # construction only; the simulator's start-up does not pay for it otherwise

        j_b = np.diag(self.j_r) - self.j_p * sum((np.outer(a, a) for a in self.d), np.zeros((3, 3)))
        if min(np.linalg.eigvalsh(j_b)) <= 0.0:
            raise ValueError("rotor inertia too large for the body inertia (J_r - J_p sum d d^T not positive)")
        self._jb_inv = tuple(tuple(float(x) for x in row) for row in np.linalg.inv(j_b))
        self._j_b = tuple(tuple(float(x) for x in row) for row in j_b)
        self.px = self.py = self.pz = 0.0
        self.vx = self.vy = self.vz = 0.0
        self.qw, self.qx, self.qy, self.qz = 1.0, 0.0, 0.0, 0.0
        self.wx = self.wy = self.wz = 0.0
        self.rotor_speed = [0.0] * self.n  # w_i, rad/s relative to the body, signed

    @property
    def q(self) -> Quat:
        return (self.qw, self.qx, self.qy, self.qz)

    # --- pieces ----------------------------------------------------------------------------

    def thrusts(self, speeds: Sequence[float]) -> list[float]:
        k = self.k_f
        return [k * w * abs(w) for w in speeds]

    def force_moment(self, speeds: Sequence[float]) -> tuple[Vec3, Vec3]:
        """Rotor thrust force and its moment r x F about the CG, body axes."""
        fx = fy = fz = mx = my = mz = 0.0
        for (rx, ry, rz), (dx, dy, dz), t in zip(self.r, self.d, self.thrusts(speeds), strict=True):
            f1, f2, f3 = t * dx, t * dy, t * dz
            fx += f1
            fy += f2
            fz += f3
            mx += ry * f3 - rz * f2
            my += rz * f1 - rx * f3
            mz += rx * f2 - ry * f1
        return (fx, fy, fz), (mx, my, mz)

    def _rates(self, h: Sequence[float], lam: Sequence[float]) -> tuple[Vec3, list[float]]:
        """(omega, w) from the momenta (H, L)."""
        sx, sy, sz = h
        for li, (dx, dy, dz) in zip(lam, self.d, strict=True):
            sx -= li * dx
            sy -= li * dy
            sz -= li * dz
        a, b, c = self._jb_inv
        om = (a[0] * sx + a[1] * sy + a[2] * sz, b[0] * sx + b[1] * sy + b[2] * sz,
              c[0] * sx + c[1] * sy + c[2] * sz)
        jp = self.j_p
        w = [li / jp - (dx * om[0] + dy * om[1] + dz * om[2]) for li, (dx, dy, dz) in zip(lam, self.d, strict=True)]
        return om, w

    def _momenta(self) -> tuple[Vec3, list[float]]:
        om = (self.wx, self.wy, self.wz)
        jp = self.j_p
        lam = [jp * (w + dx * om[0] + dy * om[1] + dz * om[2]) for w, (dx, dy, dz) in zip(self.rotor_speed, self.d,
                                                                                         strict=True)]
        a, b, c = self._j_b
        hx = a[0] * om[0] + a[1] * om[1] + a[2] * om[2]
        hy = b[0] * om[0] + b[1] * om[1] + b[2] * om[2]
        hz = c[0] * om[0] + c[1] * om[1] + c[2] * om[2]
        for li, (dx, dy, dz) in zip(lam, self.d, strict=True):
            hx += li * dx
            hy += li * dy
            hz += li * dz
        return (hx, hy, hz), lam

    def derivative(self, q: Sequence[float], h: Sequence[float], lam: Sequence[float], torques: Sequence[float],
                   f_extra: Vec3, m_extra: Vec3) -> tuple[Vec3, Quat, Vec3, list[float], Vec3, list[float]]:
        """(v' minus a_world, q', H', L', omega, w) at this state (position-free). The pieces of _rates and
        force_moment written out in one pass over the rotors: four of these make an RK4 step, 4 kHz of them."""
        sx, sy, sz = h
        d = self.d
        for li, (dx, dy, dz) in zip(lam, d, strict=False):
            sx -= li * dx
            sy -= li * dy
            sz -= li * dz
        a, b, c = self._jb_inv
        ox = a[0] * sx + a[1] * sy + a[2] * sz
        oy = b[0] * sx + b[1] * sy + b[2] * sz
        oz = c[0] * sx + c[1] * sy + c[2] * sz
        jp, dpl, k = self.j_p, self.d_p, self.k_f
        dr = self.damping
        fx = fy = fz = mx = my = mz = 0.0
        nx = -dr[0] * ox + m_extra[0]
        ny = -dr[1] * oy + m_extra[1]
        nz = -dr[2] * oz + m_extra[2]
        w = []
        dlam = []
        for li, (dx, dy, dz), (rx, ry, rz), u in zip(lam, d, self.r, torques, strict=False):
            wi = li / jp - (dx * ox + dy * oy + dz * oz)
            w.append(wi)
            dlam.append(u - dpl * wi)
            t = k * wi * abs(wi)
            f1, f2, f3 = t * dx, t * dy, t * dz
            fx += f1
            fy += f2
            fz += f3
            mx += ry * f3 - rz * f2
            my += rz * f1 - rx * f3
            mz += rx * f2 - ry * f1
            nx -= dpl * wi * dx
            ny -= dpl * wi * dy
            nz -= dpl * wi * dz
        nx += mx
        ny += my
        nz += mz
        hx, hy, hz = h
        dh = (nx - (oy * hz - oz * hy), ny - (oz * hx - ox * hz), nz - (ox * hy - oy * hx))
        im = 1.0 / self.mass
        qw, qx, qy, qz = q
        acc = rotate_body_to_ned((qw, qx, qy, qz), ((fx + f_extra[0]) * im, (fy + f_extra[1]) * im,
                                                     (fz + f_extra[2]) * im))
        dq = (0.5 * (-qx * ox - qy * oy - qz * oz), 0.5 * (qw * ox + qy * oz - qz * oy),
              0.5 * (qw * oy - qx * oz + qz * ox), 0.5 * (qw * oz + qx * oy - qy * ox))
        return acc, dq, dh, dlam, (ox, oy, oz), w

    # --- integration -----------------------------------------------------------------------

    def step_rotors_only(self, dt: float, torques: Sequence[float]) -> None:
        """The body is held (on the ground): omega = 0, each rotor J_p w' = u - D_p w (exact for held u)."""
        jp, dpl = self.j_p, self.d_p
        for i, u in enumerate(torques):
            w = self.rotor_speed[i]
            if dpl > 0.0:
                w_inf = u / dpl
                self.rotor_speed[i] = w_inf + (w - w_inf) * math.exp(-dpl * dt / jp)
            else:
                self.rotor_speed[i] = w + dt * u / jp

    def step(self, dt: float, torques: Sequence[float], a_world: Vec3, f_extra: Vec3 = (0.0, 0.0, 0.0),
             m_extra: Vec3 = (0.0, 0.0, 0.0)) -> None:
        """Classic RK4 over (p, v, q, H, L); torques (N m), world acceleration and the body force /
        moment disturbance held over the step."""
        h0, l0 = self._momenta()
        q0 = self.q
        v0 = (self.vx, self.vy, self.vz)
        hdt = 0.5 * dt
        awx, awy, awz = a_world

        def add(base: Sequence[float], k: Sequence[float], s: float) -> list[float]:
            return [b + s * x for b, x in zip(base, k, strict=False)]  # (lengths fixed at construction)

        a1, dq1, dh1, dl1, _, _ = self.derivative(q0, h0, l0, torques, f_extra, m_extra)
        v1 = v0
        a2, dq2, dh2, dl2, _, _ = self.derivative(add(q0, dq1, hdt), add(h0, dh1, hdt), add(l0, dl1, hdt), torques,
                                                  f_extra, m_extra)
        v2 = (v0[0] + hdt * (a1[0] + awx), v0[1] + hdt * (a1[1] + awy), v0[2] + hdt * (a1[2] + awz))
        a3, dq3, dh3, dl3, _, _ = self.derivative(add(q0, dq2, hdt), add(h0, dh2, hdt), add(l0, dl2, hdt), torques,
                                                  f_extra, m_extra)
        v3 = (v0[0] + hdt * (a2[0] + awx), v0[1] + hdt * (a2[1] + awy), v0[2] + hdt * (a2[2] + awz))
        a4, dq4, dh4, dl4, _, _ = self.derivative(add(q0, dq3, dt), add(h0, dh3, dt), add(l0, dl3, dt), torques,
                                                  f_extra, m_extra)
        v4 = (v0[0] + dt * (a3[0] + awx), v0[1] + dt * (a3[1] + awy), v0[2] + dt * (a3[2] + awz))
        s = dt / 6.0
        self.px += s * (v1[0] + 2.0 * (v2[0] + v3[0]) + v4[0])
        self.py += s * (v1[1] + 2.0 * (v2[1] + v3[1]) + v4[1])
        self.pz += s * (v1[2] + 2.0 * (v2[2] + v3[2]) + v4[2])
        self.vx = v0[0] + s * (a1[0] + 2.0 * (a2[0] + a3[0]) + a4[0]) + dt * a_world[0]
        self.vy = v0[1] + s * (a1[1] + 2.0 * (a2[1] + a3[1]) + a4[1]) + dt * a_world[1]
        self.vz = v0[2] + s * (a1[2] + 2.0 * (a2[2] + a3[2]) + a4[2]) + dt * a_world[2]
        qw, qx, qy, qz = (q0[i] + s * (dq1[i] + 2.0 * (dq2[i] + dq3[i]) + dq4[i]) for i in range(4))
        norm = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if qw < 0.0:
            norm = -norm
        self.qw, self.qx, self.qy, self.qz = qw * norm, qx * norm, qy * norm, qz * norm
        h = [h0[i] + s * (dh1[i] + 2.0 * (dh2[i] + dh3[i]) + dh4[i]) for i in range(3)]
        lam = [l0[i] + s * (dl1[i] + 2.0 * (dl2[i] + dl3[i]) + dl4[i]) for i in range(self.n)]
        om, w = self._rates(h, lam)
        self.wx, self.wy, self.wz = om
        self.rotor_speed[:] = w

    def wrench(self) -> tuple[float, float, float, float, float, float]:
        """Body force and moment of the rotors' thrust now (the motor reaction is in the momentum form)."""
        (fx, fy, fz), (mx, my, mz) = self.force_moment(self.rotor_speed)
        return (fx, fy, fz, mx, my, mz)

    def angular_momentum_check(self) -> Vec3:
        """H now (for tests: conserved with no torques, drag or thrust)."""
        return self._momenta()[0]

    def kinetic_energy(self) -> float:
        """Translational + rotational energy of body and rotors (for tests)."""
        h, lam = self._momenta()
        om = (self.wx, self.wy, self.wz)
        rot = 0.5 * sum(self._j_b[i][j] * om[i] * om[j] for i in range(3) for j in range(3))
        rot += sum(0.5 * li * li / self.j_p for li in lam)
        return 0.5 * self.mass * (self.vx ** 2 + self.vy ** 2 + self.vz ** 2) + rot
