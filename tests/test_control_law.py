"""Feedback linearization and the NDOB against independent computations.

* FL on the nominal model with ideal actuators (wrench applied directly to the simulator's
  rigid body) follows the designed linear error dynamics e'' + s1 e' + s2 e = 0.
* The Euler-angle acceleration FL produces equals a central finite difference of eq. (7).
* The NDOB estimates injected constant and sinusoidal disturbances.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from airframes import load_airframe
from autopilot.control.feedback_linearization import FeedbackLinearization
from autopilot.control.ndob import NonlinearDisturbanceObserver
from autopilot.mathutil import euler_rates, euler_to_quat, mat_vec, quat_to_euler, quat_to_rotation
from autopilot.types import TrajectorySetpoint, VehicleState, Wrench
from simulator.rigid_body import RigidBody, RigidBodyState

AF = load_airframe("tilt_tri_2dof")
G = AF.vehicle.gravity_mps2
ZERO6 = (0.0,) * 6


def state_of(body: RigidBody, t: float) -> VehicleState:
    s = body.state
    return VehicleState(t, s.p_ned, s.v_ned, s.q, quat_to_euler(s.q), s.omega_frd, False)


def fly_nominal(t_end: float, dt: float, sp: TrajectorySetpoint, start: RigidBodyState,
                disturbance=lambda t: ZERO6, observer=None):
    """Controller at 1/dt Hz, wrench held constant over each step (ideal actuators)."""
    ctl = FeedbackLinearization(AF, AF.autopilot.controller)
    m, (ix, iy, iz) = AF.vehicle.mass_kg, AF.vehicle.inertia_kgm2
    body = RigidBody(m, (ix, iy, iz), start)
    log = []
    applied = Wrench(*ZERO6)
    t = 0.0
    while t < t_end - 1e-12:
        s = state_of(body, t)
        d_hat = observer.update(t, s, applied) if observer else ZERO6
        u = ctl.update(t, s, sp, d_hat)
        d = disturbance(t)
        log.append((t, s, d_hat, d))
        # disturbance: accelerations on body u..r (ERRATA), i.e. body force m d, moment I d
        body.step(dt, u.x + m * d[0], u.y + m * d[1], u.z + m * d[2],
                  u.l + ix * d[3], u.m + iy * d[4], u.n + iz * d[5], 0.0, 0.0, G)
        applied = u
        t += dt
    return log


def linear_error(s1: float, s2: float, e0: float, t: np.ndarray) -> np.ndarray:
    sol = solve_ivp(lambda _t, x: [x[1], -s1 * x[1] - s2 * x[0]], (0, t[-1]), [e0, 0.0], t_eval=t,
                    rtol=1e-10, atol=1e-12)
    return sol.y[0]


def test_feedback_linearization_follows_designed_error_dynamics():
    target = TrajectorySetpoint((1.0, 1.0, -3.0), (0, 0, 0), (0, 0, 0), (0.2, 0.1, 0.3), (0, 0, 0), (0, 0, 0))
    start = RigidBodyState((0.6, 1.3, -2.5), (0, 0, 0), euler_to_quat(0.0, 0.0, 0.0), (0, 0, 0))
    log = fly_nominal(8.0, 0.001, target, start)
    t = np.array([r[0] for r in log])
    s1, s2 = AF.autopilot.controller["sigma1"], AF.autopilot.controller["sigma2"]
    got = np.array([[*r[1].pos_ned, *r[1].euler] for r in log])
    ref_vals = [*target.pos_ned, *target.euler]
    for i in range(6):
        e_sim = got[:, i] - ref_vals[i]
        e_lin = linear_error(s1[i], s2[i], e_sim[0], t)
        # ZOH at 1 kHz: agreement to about 1e-3 of the initial error
        assert np.max(np.abs(e_sim - e_lin)) < 2e-3 * max(abs(e_sim[0]), 0.05), f"output {i}"


def test_angular_acceleration_matches_finite_difference():
    """M from FL applied to Euler's equations gives eta'' = V_att (finite-differenced eq. 7)."""
    rng = np.random.default_rng(4)
    ctl = FeedbackLinearization(AF, AF.autopilot.controller)
    ix, iy, iz = AF.vehicle.inertia_kgm2
    for _ in range(50):
        eta = tuple(rng.uniform(-0.6, 0.6, 3))
        omega = tuple(rng.uniform(-1, 1, 3))
        sp = TrajectorySetpoint((0, 0, 0), (0, 0, 0), (0, 0, 0), tuple(rng.uniform(-0.5, 0.5, 3)),
                                tuple(rng.uniform(-0.5, 0.5, 3)), tuple(rng.uniform(-0.5, 0.5, 3)))
        s = VehicleState(0.0, (0, 0, 0), (0, 0, 0), euler_to_quat(*eta), eta, omega, False)
        u = ctl.update(0.0, s, sp, ZERO6)
        p, q, r = omega
        wdot = ((u.l - (iz - iy) * q * r) / ix, (u.m - (ix - iz) * p * r) / iy, (u.n - (iy - ix) * p * q) / iz)
        h = 1e-6
        eta_dot = np.array(euler_rates(eta, omega))
        plus = euler_rates(tuple(np.array(eta) + h * eta_dot), tuple(np.array(omega) + h * np.array(wdot)))
        minus = euler_rates(tuple(np.array(eta) - h * eta_dot), tuple(np.array(omega) - h * np.array(wdot)))
        eta_ddot = (np.array(plus) - np.array(minus)) / (2 * h)
        v_att = ctl.angular_accel_command(s, sp, tuple(eta_dot))
        assert np.allclose(eta_ddot, v_att, atol=1e-6)


def test_force_law_gives_commanded_world_acceleration():
    rng = np.random.default_rng(5)
    ctl = FeedbackLinearization(AF, AF.autopilot.controller)
    m = AF.vehicle.mass_kg
    for _ in range(50):
        eta = tuple(rng.uniform(-0.6, 0.6, 3))
        q = euler_to_quat(*eta)
        sp = TrajectorySetpoint(tuple(rng.uniform(-1, 1, 3)), tuple(rng.uniform(-1, 1, 3)),
                                tuple(rng.uniform(-1, 1, 3)), (0, 0, 0), (0, 0, 0), (0, 0, 0))
        s = VehicleState(0.0, tuple(rng.uniform(-1, 1, 3)), tuple(rng.uniform(-1, 1, 3)), q, eta, (0, 0, 0), False)
        u = ctl.update(0.0, s, sp, ZERO6)
        acc_world = np.array(mat_vec(quat_to_rotation(q), (u.x, u.y, u.z))) / m + np.array([0, 0, G])
        assert np.allclose(acc_world, ctl.linear_accel_command(s, sp), atol=1e-9)


@pytest.mark.parametrize("kind", ["constant", "sinusoid"])
def test_ndob_estimates_injected_disturbance(kind):
    if kind == "constant":
        def dist(t):
            return (0.3, -0.2, 0.5, 1.7, 2.5, -0.5)
    else:
        def dist(t):  # eq. (40) of paper 000
            return (0.0, 0.0, 2 * math.sin(math.pi * t / 20 - math.pi / 6), 1.7, 2.5,
                    2 * math.cos(math.pi * t / 20 - math.pi / 6) - 0.5)

    obs = NonlinearDisturbanceObserver(AF, AF.autopilot.observer)
    hover = TrajectorySetpoint((0, 0, -3.0), (0, 0, 0), (0, 0, 0), (0.1, 0.0, 0.2), (0, 0, 0), (0, 0, 0))
    start = RigidBodyState((0, 0, -3.0), (0, 0, 0), euler_to_quat(0.1, 0.0, 0.2), (0, 0, 0))
    log = fly_nominal(6.0, 0.004, hover, start, disturbance=dist, observer=obs)
    # after 2 s (20 observer time constants) the estimate tracks the truth
    late = [r for r in log if r[0] > 2.0]
    err = max(max(abs(a - b) for a, b in zip(r[2], r[3], strict=True)) for r in late)
    # a sinusoid at pi/20 rad/s through a first-order lag at 10 rad/s lags by ~2 * 0.157 / 10
    assert err < (0.05 if kind == "sinusoid" else 0.01)
    # and the compensated controller holds the setpoint despite the disturbance
    # (for the sinusoid the estimate's lag, 2 * 0.157 / 10 m/s^2 on w, over the z gain sigma_32 = 1
    # leaves ~0.03 m; without the observer the same disturbance would push z off by 2 m)
    final = late[-1][1]
    pos_bound = 0.04 if kind == "sinusoid" else 0.005
    assert max(abs(a - b) for a, b in zip(final.pos_ned, hover.pos_ned, strict=True)) < pos_bound
    assert max(abs(a - b) for a, b in zip(final.euler, hover.euler, strict=True)) < 0.01
