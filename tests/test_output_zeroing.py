"""Discrete output zeroing (paper 002) against an independent model of the skew tri-rotor.

``Plant`` below is an RK4 integrator of docs/models/skew_tri_3in.md written from the model page
(body rates, rotor speeds, quaternion), sharing no code with autopilot/control/skew_model.py. It is
the oracle for:
* the model terms: xi''' = a + A u against a finite difference of xi'' along the plant's flow, the
  body and rotor accelerations against the plant's derivative, the circle equilibrium against a
  solve of the plant's own equations;
* exactness of the input-output linearization: the plant's jerk under the controller's torques is
  the commanded xi_ref''' - K sigma;
* the closed loop at 1 kHz physics, 250 Hz control, torques held per period through the
  "rotor_torque" allocator: the issue's acceptance (|h| < 1 cm after 5 s, |e| < 0.05 rad within
  60 s and after, roll/pitch bounded, torques within limits, radius 0.5 -> 0.8 m and a 0.5 m
  centre change in flight).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import fsolve

from airframes import load_airframe
from autopilot.allocation.rotor_torque import RotorTorqueAllocator
from autopilot.control.output_zeroing import DiscreteOutputZeroing, RevolutionPlan, SepticSegment
from autopilot.control.skew_model import SkewRotorModel, circle_equilibrium, circle_residual, circle_start
from autopilot.mathutil import quat_to_euler
from autopilot.registry import ALLOCATORS, CONTROLLERS
from autopilot.types import CircleGoal, TrajectorySetpoint, VehicleState, Wrench

AF = load_airframe("skew_tri_3in")
CFG = dict(AF.autopilot.controller)
Z3 = (0.0, 0.0, 0.0)
NO_DIST = (0.0,) * 6
U_MAX = AF.motor.max_torque_nm


# --- the independent plant --------------------------------------------------------------------


def rot_of(q):
    w, x, y, z = q
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def quat_zyx(roll, pitch, yaw):
    """q = qz(yaw) * qy(pitch) * qx(roll), by quaternion products."""
    def mul(a, b):
        aw, ax, ay, az = a
        bw, bx, by, bz = b
        return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)
    qx = (math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0)
    qy = (math.cos(pitch / 2), 0.0, math.sin(pitch / 2), 0.0)
    qz = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    return mul(qz, mul(qy, qx))


class Plant:
    """State s = p(3) v(3) q(4, body FRD -> NED) omega_frd(3) w(3): 16 floats; u: 3 motor torques."""

    def __init__(self, af=AF):
        v, m = af.vehicle, af.motor
        self.m, self.g = v.mass_kg, v.gravity_mps2
        self.j_r, self.d_r = v.inertia_kgm2, v.angular_damping_nms
        self.j_p, self.d_p, self.k_p = m.rotor_inertia_kgm2, m.rotor_viscosity_nms, m.thrust_coefficient
        self.pos = [r.position_frd_m for r in af.rotors]
        self.ax = [r.thrust_axis_frd for r in af.rotors]
        j_b = np.diag(self.j_r) - self.j_p * sum(np.outer(a, a) for a in self.ax)
        self.jb_inv = [tuple(float(x) for x in row) for row in np.linalg.inv(j_b)]

    def deriv(self, s, u):
        _, _, _, vx, vy, vz, qw, qx, qy, qz, ox, oy, oz, w1, w2, w3 = s
        ws = (w1, w2, w3)
        fx = fy = fz = nx = ny = nz = 0.0
        hx, hy, hz = self.j_r[0] * ox, self.j_r[1] * oy, self.j_r[2] * oz
        for i in range(3):
            ti = self.k_p * ws[i] * abs(ws[i])
            ax, ay, az = self.ax[i]
            rx, ry, rz = self.pos[i]
            fx, fy, fz = fx + ti * ax, fy + ti * ay, fz + ti * az
            nx += ti * (ry * az - rz * ay) - u[i] * ax  # r x F - u d
            ny += ti * (rz * ax - rx * az) - u[i] * ay
            nz += ti * (rx * ay - ry * ax) - u[i] * az
            hx, hy, hz = hx + self.j_p * ws[i] * ax, hy + self.j_p * ws[i] * ay, hz + self.j_p * ws[i] * az
        nx -= self.d_r[0] * ox + (oy * hz - oz * hy)
        ny -= self.d_r[1] * oy + (oz * hx - ox * hz)
        nz -= self.d_r[2] * oz + (ox * hy - oy * hx)
        jb = self.jb_inv
        dox = jb[0][0] * nx + jb[0][1] * ny + jb[0][2] * nz
        doy = jb[1][0] * nx + jb[1][1] * ny + jb[1][2] * nz
        doz = jb[2][0] * nx + jb[2][1] * ny + jb[2][2] * nz
        dw = [(u[i] - self.d_p * ws[i]) / self.j_p - (self.ax[i][0] * dox + self.ax[i][1] * doy + self.ax[i][2] * doz)
              for i in range(3)]
        r = rot_of((qw, qx, qy, qz))
        acc = [(r[k][0] * fx + r[k][1] * fy + r[k][2] * fz) / self.m for k in range(3)]
        acc[2] += self.g
        dq = (0.5 * (-qx * ox - qy * oy - qz * oz), 0.5 * (qw * ox + qy * oz - qz * oy),
              0.5 * (qw * oy + qz * ox - qx * oz), 0.5 * (qw * oz + qx * oy - qy * ox))
        return (vx, vy, vz, acc[0], acc[1], acc[2], *dq, dox, doy, doz, dw[0], dw[1], dw[2])

    def step(self, s, u, h):
        k1 = self.deriv(s, u)
        k2 = self.deriv([a + 0.5 * h * b for a, b in zip(s, k1, strict=True)], u)
        k3 = self.deriv([a + 0.5 * h * b for a, b in zip(s, k2, strict=True)], u)
        k4 = self.deriv([a + h * b for a, b in zip(s, k3, strict=True)], u)
        out = [a + h / 6.0 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4, strict=True)]
        n = math.sqrt(sum(x * x for x in out[6:10]))
        out[6:10] = [x / n for x in out[6:10]]
        return out

    def jerk(self, s, u, eps=1e-6):
        """xi''' by a central difference of xi'' along the flow (u held)."""
        sd = self.deriv(s, u)
        ap = self.deriv([a + eps * b for a, b in zip(s, sd, strict=True)], u)[3:6]
        am = self.deriv([a - eps * b for a, b in zip(s, sd, strict=True)], u)[3:6]
        return [(p - m) / (2 * eps) for p, m in zip(ap, am, strict=True)]

    def circle_residual(self, radius, z):
        """This plant's own equations of the circle of ``radius`` at angle 0 with the front at the centre
        (yaw = pi), at z = roll, pitch, w, u, rate: zero at its relative equilibrium."""
        roll, pitch, w, u, rate = z[0], z[1], z[2:5], z[5:8], z[8]
        q = quat_zyx(roll, pitch, math.pi)
        r = rot_of(q)
        omega = [r[0][2] * rate, r[1][2] * rate, r[2][2] * rate]  # R^T (0, 0, rate)
        s = [radius, 0.0, -3.0, 0.0, radius * rate, 0.0, *q, *omega, *w]
        d = self.deriv(s, u)
        return [d[3] + radius * rate * rate, d[4], d[5], *(x * 1e3 for x in d[10:13]),
                *(x * self.j_p for x in d[13:16])]

    def relative_equilibrium(self, radius):
        """The circle's relative equilibrium by fsolve on ``circle_residual``."""
        def res(z):
            return self.circle_residual(radius, z)
        wh = math.sqrt(self.m * self.g / (math.sqrt(3.0) * self.k_p))
        z = fsolve(res, [0, 0, wh, wh, wh, self.d_p * wh, self.d_p * wh, self.d_p * wh, 0.5], xtol=1e-12)
        assert max(abs(x) for x in res(z)) < 1e-7
        return z


PLANT = Plant()
MODEL = SkewRotorModel(AF)
W_HOVER = math.sqrt(AF.vehicle.mass_kg * AF.vehicle.gravity_mps2 / (math.sqrt(3.0) * AF.motor.thrust_coefficient))


def vstate(t, s):
    q = tuple(s[6:10])
    return VehicleState(t, tuple(s[0:3]), tuple(s[3:6]), q, quat_to_euler(q), tuple(s[10:13]), False,
                        tuple(s[13:16]))


def traj(pos, vel=Z3, acc=Z3, jerk=Z3, circle=None):
    return TrajectorySetpoint(pos, vel, acc, Z3, Z3, Z3, jerk, circle)


def random_state(rng, w_range=(400.0, 1600.0)):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w = rng.uniform(*w_range, size=3) * rng.choice([1.0, 1.0, 1.0, -1.0], size=3)
    return [*rng.normal(size=3), *rng.normal(size=3), *q, *rng.normal(scale=1.0, size=3), *w]


# --- model terms ----------------------------------------------------------------------------


def test_jerk_is_affine_in_the_torques_as_the_plant_says():
    rng = np.random.default_rng(2)
    for _ in range(40):
        s = random_state(rng)
        u = rng.uniform(-U_MAX, U_MAX, size=3)
        a, amat = MODEL.jerk_affine(rot_of(s[6:10]), tuple(s[10:13]), tuple(s[13:16]))
        model_jerk = np.array(a) + np.array(amat) @ u
        fd = np.array(PLANT.jerk(s, u))
        assert np.allclose(model_jerk, fd, rtol=1e-6, atol=1e-6 * (1 + np.abs(fd).max()))
        d = PLANT.deriv(s, u)
        omega, w = tuple(s[10:13]), tuple(s[13:16])
        assert np.allclose(MODEL.body_accel(omega, w, tuple(u)), d[10:13], rtol=1e-10, atol=1e-9)
        assert np.allclose(MODEL.rotor_accel(omega, w, tuple(u)), d[13:16], rtol=1e-10, atol=1e-7)


def test_inversion_gives_the_asked_jerk_and_the_seam_round_trips():
    rng = np.random.default_rng(3)
    alloc = RotorTorqueAllocator(AF, {"slew_limit": False})
    for _ in range(20):
        s = random_state(rng, (700.0, 1300.0))
        s[13:16] = [abs(x) for x in s[13:16]]
        rot, omega, w = rot_of(s[6:10]), tuple(s[10:13]), tuple(s[13:16])
        jerk = tuple(rng.normal(size=3))
        thrust = MODEL.thrusts(w)
        wdot = MODEL.rotor_accel_for_jerk(rot, omega, w, MODEL.force_body(thrust), jerk, 1.0)
        u = MODEL.torques_for_rotor_accel(w, MODEL.drift_moment(omega, w, thrust), wdot)
        assert np.allclose(PLANT.jerk(s, u), jerk, atol=1e-6)
        mom = MODEL.moment_from_torques(thrust, u)
        res = alloc.allocate(Wrench(0.0, 0.0, 0.0, *mom), vstate(0.0, s))
        if max(abs(x) for x in u) < U_MAX:
            assert np.allclose(res.setpoint.torque, u, atol=1e-12) and res.feasible
            assert res.saturated_mask == 0


def test_circle_equilibrium_root_matches_scipy_fsolve():
    """The hand-written Newton root (no scipy.optimize in the autopilot: its import stood the loop still
    for ~0.5 s on the first entry into a circle) against MINPACK's hybrd on the same equations, from the
    same start, for radii from the spin in place to a wide circle."""
    for radius in (0.0, 0.3, 0.5, 1.0, 2.0, 3.0):
        eq = circle_equilibrium(MODEL, radius)
        z, _, ier, msg = fsolve(circle_residual(MODEL, radius), circle_start(MODEL), full_output=True, xtol=1e-12)
        assert ier == 1, msg
        ours = [eq.roll_rad, eq.pitch_rad, *eq.rotor_speed_rad_s, *eq.torque_nm, eq.rate_rad_s]
        assert np.allclose(ours, z, rtol=1e-8, atol=1e-10), (radius, ours, z)
    # beyond where fsolve finds it from the level spin (5 m and up: "not making good progress"; guidance
    # accepts up to 5 m, what the vehicle flies): the plant's own equilibrium (fsolve on the plant's equations,
    # from our root) agrees, to the gap between the two models that grows with the tilt (measured: rotor
    # speeds 2e-8 relative at 0.5 m, 1e-6 at 2 m, up to 7e-6 at 10 m; roll 3e-8 to 1e-5 rad)
    for radius in (5.0, 10.0, 20.0):
        eq = circle_equilibrium(MODEL, radius)
        ours = [eq.roll_rad, eq.pitch_rad, *eq.rotor_speed_rad_s, *eq.torque_nm, eq.rate_rad_s]
        z, _, ier, msg = fsolve(lambda x, r=radius: PLANT.circle_residual(r, x), ours, full_output=True, xtol=1e-12)
        assert ier == 1 and max(abs(x) for x in PLANT.circle_residual(radius, z)) < 1e-7, msg
        assert eq.rate_rad_s == pytest.approx(z[8], rel=1e-6)
        assert eq.pitch_rad == pytest.approx(z[1], abs=2e-6)
        assert np.allclose(eq.rotor_speed_rad_s, z[2:5], rtol=2e-5)
        assert 0.0 < eq.rate_rad_s < circle_equilibrium(MODEL, 3.0).rate_rad_s  # wider circles turn slower


def test_circle_equilibrium_matches_the_plant_and_the_model_page():
    for radius in (0.0, 0.5, 0.8):
        eq = circle_equilibrium(MODEL, radius)
        z = PLANT.relative_equilibrium(radius)
        assert eq.rate_rad_s == pytest.approx(z[8], rel=1e-7)
        assert eq.pitch_rad == pytest.approx(z[1], abs=1e-7)
        assert np.allclose(eq.rotor_speed_rad_s, z[2:5], rtol=1e-7)
    # page: Omega_0 = sqrt(3) (r T - D_p w) / D_r about the up axis; clockwise (NED yaw rate > 0)
    t_h = AF.vehicle.mass_kg * AF.vehicle.gravity_mps2 / math.sqrt(3.0)
    d_r = AF.vehicle.angular_damping_nms[0]
    omega0_up = math.sqrt(3.0) * (0.15 * t_h - AF.motor.rotor_viscosity_nms * W_HOVER) / d_r
    assert circle_equilibrium(MODEL, 0.0).rate_rad_s == pytest.approx(-omega0_up, rel=1e-5)
    assert 0.5 < -omega0_up < 2.0
    assert MODEL.hover_rotor_speed() == pytest.approx(W_HOVER, rel=1e-6)


# --- pieces of the controller ------------------------------------------------------------------


def test_lq_gain_is_the_riccati_solution_in_eq_32_order():
    ctl = DiscreteOutputZeroing(AF, CFG)
    a = np.kron(np.eye(3), np.diag([1.0, 1.0], 1))
    b = np.kron(np.eye(3), np.array([[0.0], [0.0], [1.0]]))
    q = np.diag(CFG["lq_q"])
    p = scipy.linalg.solve_continuous_are(a, b, q, np.eye(3))
    assert np.allclose(ctl.k_lq, b.T @ p, atol=1e-9)
    assert ctl.k_lq[2][6] == pytest.approx(10.0)  # sqrt(Q_77): Table IV's 100 weights h3, the altitude
    assert ctl.k_lq[0][0] == pytest.approx(1.0)
    assert np.linalg.eigvals(a - b @ np.array(ctl.k_lq)).real.max() < -0.5


def test_revolution_plan_is_eq_36_with_conditions_i_to_vii():
    plan = RevolutionPlan(2.0, 0.3, 0.8)
    plan.replan(2.0, 1.1, 1.0)
    ts = np.linspace(2.0, 3.0, 41)
    vals = np.array([plan.eval(t) for t in ts])
    coef = np.polyfit(ts - 2.0, vals[:, 0], 6)
    assert np.abs(np.polyval(coef, ts - 2.0) - vals[:, 0]).max() < 1e-12  # a sixth-order polynomial
    assert vals[0].tolist() == pytest.approx([0.3, 0.8, 0.0, 0.0], abs=1e-12)  # I-IV
    assert vals[-1][1:].tolist() == pytest.approx([1.1, 0.0, 0.0], abs=1e-9)  # VII, V, VI
    assert np.all(np.diff(vals[:, 1]) >= 0.0)  # monotonic rate
    # derivatives are derivatives
    h = 1e-6
    for t in (2.2, 2.5, 2.9):
        v0, vp, vm = plan.eval(t), plan.eval(t + h), plan.eval(t - h)
        for k in range(3):
            assert (vp[k] - vm[k]) / (2 * h) == pytest.approx(v0[k + 1], rel=1e-6, abs=1e-6)
    assert plan.eval(3.5)[:2] == pytest.approx((0.3 + 0.5 * (0.8 + 1.1) + 0.55, 1.1))


def test_septic_segment_joins_c3_at_both_ends():
    seg = SepticSegment(0.0)
    now = (0.2, -0.4, 0.7, 1.3)
    seg.start(1.0, now, 1.5, 2.0)
    assert seg.eval(1.0) == pytest.approx(now, abs=1e-12)
    assert seg.eval(3.0) == pytest.approx((1.5, 0.0, 0.0, 0.0), abs=1e-9)
    assert seg.eval(2.999999) == pytest.approx((1.5, 0.0, 0.0, 0.0), abs=1e-3)
    h = 1e-6
    for t in (1.3, 2.0, 2.7):
        v0, vp, vm = seg.eval(t), seg.eval(t + h), seg.eval(t - h)
        for k in range(3):
            assert (vp[k] - vm[k]) / (2 * h) == pytest.approx(v0[k + 1], rel=1e-6, abs=1e-6)


def test_registered_and_config_checked():
    import autopilot.allocation.rotor_torque  # noqa: F401
    import autopilot.control.output_zeroing  # noqa: F401

    ctl = CONTROLLERS.create("discrete_output_zeroing", AF, CFG)
    assert ctl.type_id == 4
    assert isinstance(ALLOCATORS.create("rotor_torque", AF, {}), RotorTorqueAllocator)
    with pytest.raises(ValueError, match="lq_q"):
        DiscreteOutputZeroing(AF, {**CFG, "lq_q": [1.0] * 8})
    with pytest.raises(ValueError, match="update_interval_s"):
        DiscreteOutputZeroing(AF, {**CFG, "update_interval_s": 0.0})


def test_reference_stays_c3_through_circle_start_changes_and_end():
    """Reference (value and three derivatives) sampled every tick across a climb, a circle start, a
    radius, a centre and an altitude change and the circle's end: each derivative integrates to the
    next value, and the jerk moves by no more than a small snap * dt."""
    ctl = DiscreteOutputZeroing(AF, CFG)
    dt = 0.004
    s = [0, 0, -1, 0, 0, 0, *quat_zyx(0, 0, 0.4), 0, 0, 0.87, W_HOVER, W_HOVER, W_HOVER]
    refs = []
    for k in range(int(46.0 / dt)):
        t = k * dt
        x = min(t / 4.0, 1.0)  # a C3 climb by 2 m over 4 s (septic)
        sm = x ** 4 * (35 - 84 * x + 70 * x * x - 20 * x ** 3)
        d1 = 140 * x ** 3 * (1 - x) ** 3 / 4.0
        d2 = 420 * x ** 2 * (1 - x) ** 2 * (1 - 2 * x) / 16.0
        d3 = 840 * x * (1 - x) * (5 * x * x - 5 * x + 1) / 64.0
        climb = traj((0.0, 0.0, -1.0 - 2.0 * sm), (0, 0, -2 * d1), (0, 0, -2 * d2), (0, 0, -2 * d3))
        if t < 6.0 or t >= 32.0:
            sp = climb if t < 6.0 else traj((0.0, 0.0, -3.0))
        else:
            radius = 0.8 if t >= 14.0 else 0.5
            centre = (0.5 if t >= 19.0 else 0.0, 0.0, -3.5 if t >= 25.0 else -3.0)
            sp = traj((0.0, 0.0, -3.0), circle=CircleGoal(centre, radius, 0.87, True))
        ctl.update(t, vstate(t, s), sp, NO_DIST)
        refs.append(ctl.reference)
    r = np.array(refs)  # (ticks, axis, derivative)
    for k in range(3):
        predicted = r[:-1, :, k] + dt * 0.5 * (r[:-1, :, k + 1] + r[1:, :, k + 1])
        assert np.abs(predicted - r[1:, :, k]).max() < 2e-5
    assert np.abs(np.diff(r[:, :, 3], axis=0)).max() < 0.05  # m/s^3 per tick: the climb's snap is 6.6 m/s^4
    assert np.abs(r[-1, :, 1:]).max() < 1e-9 and r[-1, :, 0] == pytest.approx([0.0, 0.0, -3.0])


def test_never_nan_and_refuses_bad_input():
    ctl = DiscreteOutputZeroing(AF, CFG)
    alloc = RotorTorqueAllocator(AF, {})
    good = [0, 0, -3, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0.8, W_HOVER, W_HOVER, W_HOVER]
    nan = float("nan")
    cases = [
        (vstate(0.0, good), traj((0, 0, -3))),
        (vstate(0.004, good)._replace(rotor_speed_rad_s=()), traj((0, 0, -3))),
        (vstate(0.008, good)._replace(rotor_speed_rad_s=(0.0, 0.0, 0.0)), traj((0, 0, -3))),
        (vstate(0.012, good)._replace(rotor_speed_rad_s=(-5.0, 1e-9, 3e4)), traj((0, 0, -3))),
        (vstate(0.016, good)._replace(pos_ned=(nan, 0, 0)), traj((0, 0, -3))),
        (vstate(0.020, good)._replace(quat=(0.0, 0.0, 0.0, 0.0)), traj((0, 0, -3))),
        (vstate(0.024, good), traj((nan, 0, -3))),
        (vstate(0.028, good), traj((0, 0, -3), circle=CircleGoal((0, 0, -3), -1.0, 0.8, True))),
        (vstate(0.032, good), traj((0, 0, -3), circle=CircleGoal((nan, 0, -3), 0.5, 0.8, True))),
        (vstate(0.036, good), traj((0, 0, -3), circle=CircleGoal((0, 0, -3), 0.5, 0.8, True))),
        (vstate(0.040, good)._replace(rotor_speed_rad_s=(0.0, 0.0, 0.0)),
         traj((0, 0, -3), circle=CircleGoal((0, 0, -3), 0.5, 0.8, True))),
    ]
    for st, sp in cases:
        wr = ctl.update(st.t, st, sp, NO_DIST)
        assert all(math.isfinite(x) for x in wr), (st, sp)
        res = alloc.allocate(wr, st)
        assert all(math.isfinite(x) for x in (*res.setpoint.torque, *res.achieved, *res.setpoint.thrust))
        assert max(abs(x) for x in res.setpoint.torque) <= U_MAX
    assert ctl.rejected_setpoints == 3
    res = alloc.allocate(Wrench(nan, 0, 0, 0, 0, 0), vstate(1.0, good))
    assert not res.feasible and all(math.isfinite(x) for x in (*res.setpoint.torque, *res.requested))


def test_allocator_limits_and_reports():
    alloc = RotorTorqueAllocator(AF, {})
    s = [0, 0, -3, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, W_HOVER, W_HOVER, W_HOVER]
    thrust = MODEL.thrusts((W_HOVER,) * 3)
    ask = (0.3, -0.9, 0.1)  # rotor 2 beyond the limit
    res = alloc.allocate(Wrench(0, 0, 0, *MODEL.moment_from_torques(thrust, ask)), vstate(0.0, s))
    assert res.setpoint.torque == pytest.approx((0.3, -U_MAX, 0.1))
    assert res.saturated_mask == 0b010 and not res.feasible
    assert res.setpoint.tilts == ((), (), ()) and res.setpoint.thrust == pytest.approx(thrust)
    assert tuple(res.achieved)[3:] == pytest.approx(MODEL.moment_from_torques(thrust, (0.3, -U_MAX, 0.1)))
    assert tuple(res.achieved)[:3] == pytest.approx(MODEL.force_body(thrust))
    # slew: 4 ms later at most torque_slew * 4 ms from the last output
    res = alloc.allocate(Wrench(0, 0, 0, *MODEL.moment_from_torques(thrust, (0.3, 0.3, 0.1))), vstate(0.004, s))
    step = AF.motor.torque_slew_nm_s * 0.004
    assert res.setpoint.torque == pytest.approx((0.3, -U_MAX + step, 0.1))
    assert res.saturated_mask == 0b010


# --- the closed loop ----------------------------------------------------------------------------


def fly(s, setpoint_at, t_end, cfg=None, physics_dt=1e-3, n_sub=4):
    ctl = DiscreteOutputZeroing(AF, {**CFG, **(cfg or {})})
    alloc = RotorTorqueAllocator(AF, {})
    log = []
    t = 0.0
    for k in range(round(t_end / (physics_dt * n_sub))):
        t = k * physics_dt * n_sub
        st = vstate(t, s)
        res = alloc.allocate(ctl.update(t, st, setpoint_at(t), NO_DIST), st)
        u = res.setpoint.torque
        roll, pitch, _ = quat_to_euler(tuple(s[6:10]))
        log.append((t, *ctl.h, ctl.e, ctl.step, roll, pitch, *u, res.saturated_mask, *s[13:16], *s[0:6]))
        for _ in range(n_sub):
            s = PLANT.step(s, u, physics_dt)
        assert all(math.isfinite(x) for x in s)
    a = np.array(log)
    names = ["t", "h1", "h2", "h3", "e", "step", "roll", "pitch", "u1", "u2", "u3", "sat",
             "w1", "w2", "w3", "x", "y", "z", "vx", "vy", "vz"]
    return {n: a[:, i] for i, n in enumerate(names)}


def check_acceptance(log, t_h=5.0, t_e=60.0):
    t = log["t"]
    h = np.sqrt(log["h1"] ** 2 + log["h2"] ** 2 + log["h3"] ** 2)
    assert h[t >= t_h].max() < 0.01
    assert np.abs(log["e"][t >= t_e]).max() < 0.05
    assert np.degrees(np.abs(log["roll"])).max() < 10.0 and np.degrees(np.abs(log["pitch"])).max() < 10.0
    u = np.stack([log["u1"], log["u2"], log["u3"]])
    assert np.abs(u).max() < 0.7 * U_MAX and not log["sat"].any()
    assert np.stack([log["w1"], log["w2"], log["w3"]]).min() > 0.5 * W_HOVER
    assert np.all(log["step"][t >= t_h + 1e-6] == 2)


def test_paper_start_on_the_circle_level_facing_the_centre():
    """Section IV-D's start in the air: on the 0.5 m circle at 3 m, moving tangentially at the
    circle's natural rate, level, front to the centre, rotors at the hover speed, Psi' = rate."""
    rate = circle_equilibrium(MODEL, 0.5).rate_rad_s
    s = [0.5, 0.0, -3.0, 0.0, 0.5 * rate, 0.0, *quat_zyx(0, 0, math.pi), 0.0, 0.0, rate, W_HOVER, W_HOVER, W_HOVER]
    centre = (0.0, 0.0, -3.0)
    log = fly(s, lambda t: traj(centre, circle=CircleGoal(centre, 0.5, rate, True)), 90.0)
    check_acceptance(log)
    r = np.hypot(log["x"], log["y"])
    assert np.abs(r[log["t"] >= 5.0] - 0.5).max() < 0.01


def test_start_from_rest_then_radius_and_centre_changes_then_end():
    """At rest in the air at the centre (rotors at the hover speed, no spin yet): the circle starts
    by a C3 transition, at 30 s the radius goes 0.5 -> 0.8 m, at 45 s the centre moves 0.5 m, at
    80 s the circle ends in a hold at the new centre."""
    rate = circle_equilibrium(MODEL, 0.5).rate_rad_s
    s = [0.0, 0.0, -3.0, 0.0, 0.0, 0.0, *quat_zyx(0, 0, 0.3), 0.0, 0.0, 0.0, W_HOVER, W_HOVER, W_HOVER]

    def setpoint(t):
        centre = (0.5, 0.0, -3.0) if t >= 45.0 else (0.0, 0.0, -3.0)
        if t >= 80.0:
            return traj(centre)
        return traj((0.0, 0.0, -3.0), circle=CircleGoal(centre, 0.8 if t >= 30.0 else 0.5, rate, True))

    log = fly(s, setpoint, 90.0)
    t = log["t"]
    circling = t < 80.0
    check_acceptance({k: v[circling] for k, v in log.items()})
    assert np.abs(log["e"][(t >= 10.0) & circling]).max() < 0.05  # also through both changes
    r = np.hypot(log["x"] - np.where(t >= 50.0, 0.5, 0.0), log["y"])
    assert np.abs(r[(t >= 36.0) & (t < 45.0)] - 0.8).max() < 0.01
    assert np.abs(r[(t >= 52.0) & circling] - 0.8).max() < 0.01
    h = np.sqrt(log["h1"] ** 2 + log["h2"] ** 2 + log["h3"] ** 2)
    assert h.max() < 0.01 and np.all(log["step"][t >= 80.0] == 1)
    assert np.hypot(log["x"][-1] - 0.5, log["y"][-1]) < 0.02 and np.abs(log["vx"][-1]) + np.abs(log["vy"][-1]) < 0.02


def test_spin_up_from_stopped_rotors_in_the_air():
    """Rotors stopped (the decoupling matrix singular): the floored inversion and the rotor-speed
    guard spin them up without NaN or a torque beyond the limit, and the hold is recovered."""
    s = [0.0, 0.0, -3.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    log = fly(s, lambda t: traj((0.0, 0.0, -3.0)), 10.0)
    assert np.abs(np.stack([log["u1"], log["u2"], log["u3"]])).max() <= U_MAX
    assert np.stack([log["w1"], log["w2"], log["w3"]])[:, log["t"] > 0.5].min() > 100.0
    assert abs(log["h3"][-1]) < 0.05 and np.abs(log["z"] + 3.0).max() < 1.5
