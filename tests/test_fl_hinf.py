"""Paper 001's vehicle: its effectiveness, feedback linearization and allocation, each against an
independent computation.

* E (from the airframe geometry) equals the paper's [k_f H_f; k_f H_t - k_t H_f] (eqs. 5, 16, 22)
  converted from its body frame (z up) to FRD, and the simulator's first-principles wrench.
* Our wrench-level linearization followed by rho = E^-1 U equals the paper's own law,
  rho = beta(x)^-1 (theta - b(x)) of eqs. (32)-(35) (Psi-dot of eq. 33 by its partial derivatives),
  evaluated in the paper's frames.
* The allocator reproduces every feasible wrench exactly, keeps every limit for any request, and
  never moves a servo faster than its rate limit.
* Closed loop on the simulator's physics (no SIL): the synthesized controller brings the vehicle
  from an offset pose to the hover point and holds it.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from airframes import load_airframe
from autopilot.allocation.single_tilt import (
    effectiveness_matrix,
    paper001_wrench_paper_frame,
    paper_frame_to_frd,
    rho_of,
)
from autopilot.allocation.tilt_inverse_map import TiltInverseMapAllocator
from autopilot.control.feedback_linearization import linearizing_wrench
from autopilot.control.fl_hinf import FeedbackLinearizationHinf
from autopilot.mathutil import euler_rates, euler_to_quat, quat_to_euler
from autopilot.output_map import OutputMap
from autopilot.types import TrajectorySetpoint, VehicleState, Wrench
from simulator.rotor_kinematics import RotorKinematics
from simulator.torque_vehicle import build_vehicle

AF = load_airframe("tilt_tri_1dof")
M = AF.vehicle.mass_kg
INERTIA = AF.vehicle.inertia_kgm2
G = AF.vehicle.gravity_mps2
K_F, K_T = AF.motor.thrust_coefficient, AF.motor.drag_coefficient
L_ARM = math.hypot(*AF.rotors[0].position_frd_m[:2])
W_MAX = AF.motor.max_speed_rad_s
T = np.diag([1.0, -1.0, -1.0])  # paper frame <-> FRD / NED: a turn by pi about x


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3),
       st.lists(st.floats(-math.pi / 2, math.pi / 2), min_size=3, max_size=3))
def test_effectiveness_matches_paper_and_first_principles(throttle, alphas):
    speeds = tuple(u * W_MAX for u in throttle)
    rho = rho_of(speeds, tuple(alphas))
    e = effectiveness_matrix(AF)
    ours = e @ np.array(rho)
    paper = paper_frame_to_frd(paper001_wrench_paper_frame(rho, K_F, K_T, L_ARM))
    sim, _ = RotorKinematics(AF).wrench(speeds, [(a,) for a in alphas])
    scale = 1.0 + np.max(np.abs(ours))
    assert np.allclose(ours, paper, atol=1e-9 * scale)
    assert np.allclose(ours, sim, atol=1e-9 * scale)


def test_hover_needs_the_tilt_that_cancels_the_drag_torque():
    alloc = TiltInverseMapAllocator(AF, AF.autopilot.allocator)
    for _ in range(20):  # let the rate limit reach the angle
        r = alloc.allocate(Wrench(0.0, 0.0, -M * G, 0.0, 0.0, 0.0))
    expected = math.atan(K_T / (L_ARM * K_F))
    assert all(abs(t[0] - expected) < 1e-9 for t in r.setpoint.tilts)
    assert r.feasible


# --- the paper's feedback-linearization law (eqs. 25, 32-35), in its own frames -------------------


def _paper_rotation(phi: float, theta: float, psi: float) -> np.ndarray:
    c, s = math.cos, math.sin
    rz = np.array([[c(psi), -s(psi), 0], [s(psi), c(psi), 0], [0, 0, 1]])
    ry = np.array([[c(theta), 0, s(theta)], [0, 1, 0], [-s(theta), 0, c(theta)]])
    rx = np.array([[1, 0, 0], [0, c(phi), -s(phi)], [0, s(phi), c(phi)]])
    return rz @ ry @ rx


def _psi_matrix(phi: float, theta: float) -> np.ndarray:
    s, c, t = math.sin, math.cos, math.tan
    return np.array([[1, s(phi) * t(theta), c(phi) * t(theta)],
                     [0, c(phi), -s(phi)],
                     [0, s(phi) / c(theta), c(phi) / c(theta)]])


def _psi_dot(phi: float, theta: float, phi_dot: float, theta_dot: float) -> np.ndarray:
    """Eq. (33): dPsi/dphi phi_dot + dPsi/dtheta theta_dot, the partial derivatives written out."""
    s, c, t = math.sin, math.cos, math.tan
    sec2 = 1.0 / c(theta) ** 2
    d_phi = np.array([[0, c(phi) * t(theta), -s(phi) * t(theta)],
                      [0, -s(phi), -c(phi)],
                      [0, c(phi) / c(theta), -s(phi) / c(theta)]])
    d_theta = np.array([[0, s(phi) * sec2, c(phi) * sec2],
                        [0, 0, 0],
                        [0, s(phi) * s(theta) * sec2, c(phi) * s(theta) * sec2]])
    return d_phi * phi_dot + d_theta * theta_dot


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def paper_rho(eta: np.ndarray, omega: np.ndarray, theta_att: np.ndarray, theta_pos: np.ndarray) -> np.ndarray:
    """rho = beta^-1 (theta - b) of eqs. (32)-(35), everything in the paper's frames."""
    r3 = math.sqrt(3.0) / 2.0
    h_f = np.array([[0, -r3, r3, 0, 0, 0], [1, -0.5, -0.5, 0, 0, 0], [0, 0, 0, 1, 1, 1]])
    ln = L_ARM
    h_t = ln * np.array([[0, 0, 0, 0, r3, -r3], [0, 0, 0, -1, 0.5, 0.5], [1, 1, 1, 0, 0, 0]])
    inertia = np.diag(INERTIA)
    phi, theta, psi = eta
    psi_m = _psi_matrix(phi, theta)
    eta_dot = psi_m @ omega
    rot = _paper_rotation(phi, theta, psi)
    h_g = np.array([math.sin(theta), -math.sin(phi) * math.cos(theta), -math.cos(phi) * math.cos(theta)])  # eq. 10
    beta = np.vstack([psi_m @ np.linalg.inv(inertia) @ (K_F * h_t - K_T * h_f), K_F / M * rot @ h_f])
    b = np.concatenate([(_psi_dot(phi, theta, eta_dot[0], eta_dot[1])
                         - psi_m @ np.linalg.inv(inertia) @ _skew(omega) @ inertia) @ omega,
                        G * rot @ h_g])
    return np.linalg.solve(beta, np.concatenate([theta_att, theta_pos]) - b)


def test_linearizing_wrench_equals_the_papers_law():
    rng = np.random.default_rng(1)
    e_inv = np.linalg.inv(effectiveness_matrix(AF))
    for _ in range(200):
        euler_ned = rng.uniform([-0.6, -0.6, -math.pi], [0.6, 0.6, math.pi])
        omega_frd = rng.uniform(-1.5, 1.5, 3)
        acc_ned = rng.uniform(-4.0, 4.0, 3)
        eta_ddot_ned = rng.uniform(-5.0, 5.0, 3)
        q = euler_to_quat(*euler_ned)
        state = VehicleState(0.0, (0.0, 0.0, -5.0), (0.3, -0.2, 0.1), q, quat_to_euler(q), tuple(omega_frd), False)
        eta_dot = euler_rates(state.euler, state.omega_frd)
        u = linearizing_wrench(M, INERTIA, G, state, tuple(acc_ned), tuple(eta_ddot_ned), eta_dot, (0.0,) * 6)
        ours = e_inv @ np.array(u)
        # the same request in the paper's frames: roll kept, pitch and yaw (and their derivatives)
        # negated, body rates (p, -q, -r), world accelerations (x, -y, -z)
        eta_p = np.array(state.euler) * np.array([1.0, -1.0, -1.0])
        paper = paper_rho(eta_p, T @ omega_frd, T @ eta_ddot_ned, T @ acc_ned)
        assert np.allclose(ours, paper, rtol=0.0, atol=1e-9 * np.max(np.abs(paper))), (ours, paper)


# --- the allocator -----------------------------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0.2, 0.95), min_size=3, max_size=3),
       st.lists(st.floats(-1.4, 1.4), min_size=3, max_size=3))
def test_allocation_round_trip_for_feasible_wrenches(throttle, alphas):
    speeds = tuple(u * W_MAX for u in throttle)
    u = Wrench(*(effectiveness_matrix(AF) @ np.array(rho_of(speeds, tuple(alphas)))))
    alloc = TiltInverseMapAllocator(AF, AF.autopilot.allocator)
    alloc._last_tilts = list(alphas)  # the servos are already there (no rate limit in the way)
    r = alloc.allocate(u)
    assert r.feasible
    assert np.allclose(r.achieved, u, atol=1e-6 * (1 + max(abs(x) for x in u)))
    assert all(abs(t[0] - a) < 1e-9 for t, a in zip(r.setpoint.tilts, alphas, strict=True))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-200.0, 200.0), min_size=6, max_size=6))
def test_allocation_respects_limits_and_the_servo_rate(wrench):
    alloc = TiltInverseMapAllocator(AF, AF.autopilot.allocator)
    step = AF.servo.rate_limit_rad_s / AF.autopilot.loop_rate_hz
    prev = [0.0, 0.0, 0.0]
    om = OutputMap(AF)
    for k in range(3):
        r = alloc.allocate(Wrench(*[w * (k + 1) / 3 for w in wrench]))
        for i, (f, (a,)) in enumerate(zip(r.setpoint.thrust, r.setpoint.tilts, strict=True)):
            assert 0.0 <= f <= K_F * W_MAX ** 2 * (1 + 1e-9)
            assert AF.servo.min_rad - 1e-12 <= a <= AF.servo.max_rad + 1e-12
            assert abs(a - prev[i]) <= step + 1e-12
            prev[i] = a
        assert all(math.isfinite(x) for x in r.achieved)
        assert all(-1.0 <= c <= 1.0 for c in om.channels(r.setpoint))
        if not r.feasible:
            assert max(abs(a - b) for a, b in zip(r.achieved, r.requested, strict=True)) > 0 or r.saturated_mask


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(0.0, 1.3), min_size=3, max_size=3), st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3),
       st.floats(0.3, 1.0))
def test_free_arms_path_equals_the_general_one(throttle, alphas, efficiency):
    """With every arm live and free, the inside test and rho are written out (_Plan.free_arms); the general
    per-set loop, forced on a twin, gives the same result bit for bit: inside the sectors and outside them
    (speeds to 1.3x the limit, tilts to 2 rad against the servo's range), a weak motor included."""
    from autopilot.health.types import nominal_health

    speeds = tuple(u * W_MAX for u in throttle)
    u = Wrench(*(effectiveness_matrix(AF) @ np.array(rho_of(speeds, tuple(alphas)))))
    health = nominal_health((1, 1, 1))._replace(motor_efficiency=(efficiency, 1.0, 1.0))
    fast = TiltInverseMapAllocator(AF, AF.autopilot.allocator)
    general = TiltInverseMapAllocator(AF, AF.autopilot.allocator)
    for a in (fast, general):
        a.set_health(health)
    assert fast._plan.free_arms
    general._plan.free_arms = False
    for _ in range(2):  # the second call starts from the first one's tilts and duals
        rf, rg = fast.allocate(u), general.allocate(u)
        assert rf == rg
        assert fast.axes_given_up == general.axes_given_up and fast._last_tilts == general._last_tilts


def test_a_dead_arm_leaves_the_written_out_path():
    alloc = TiltInverseMapAllocator(AF, AF.autopilot.allocator)
    assert alloc._plan.free_arms
    alloc.set_health(alloc.health._replace(version=1, motor_efficiency=(1.0, 0.0, 1.0)))
    assert not alloc._plan.free_arms and alloc._plan.live == [0, 2]


def test_nonfinite_request_gives_zero_wrench():
    alloc = TiltInverseMapAllocator(AF, AF.autopilot.allocator)
    r = alloc.allocate(Wrench(math.nan, 0.0, -10.0, 0.0, 0.0, 0.0))
    assert all(x == 0.0 for x in r.requested) and all(math.isfinite(x) for x in r.achieved)


# --- closed loop on the simulator's physics ----------------------------------------------------


def test_closed_loop_from_an_offset_pose_to_hover():
    """Controller + allocator + output map at 250 Hz against the simulator's vehicle (motor lag, servo
    rate limit): from 0.5 m and 0.15 rad away, a step to hover at (0, 0, -5) settles and holds."""
    from simulator.rigid_body import quat_from_euler

    ctl = FeedbackLinearizationHinf(AF, AF.autopilot.controller)
    alloc = TiltInverseMapAllocator(AF, AF.autopilot.allocator)
    om = OutputMap(AF)
    v = build_vehicle(AF, initial_position_ned=(0.3, -0.3, -4.7))
    v.reset((0.3, -0.3, -4.7), quat_from_euler(0.15, -0.1, 0.2))
    v.set_rotor_speeds(v.weight_carrying_speeds())
    target = TrajectorySetpoint((0.0, 0.0, -5.0), (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3)
    substeps = round(AF.simulation.physics_rate_hz / AF.autopilot.loop_rate_hz)
    dt = 1.0 / AF.simulation.physics_rate_hz
    worst_late = (0.0, 0.0)
    for k in range(int(12.0 * AF.autopilot.loop_rate_hz)):
        r = v.snapshot()
        euler = quat_to_euler(r.q)
        s = VehicleState(k * 0.004, r.p_ned, r.v_ned, r.q, euler, r.omega_frd, False)
        alloc_r = alloc.allocate(ctl.update(s.t, s, target, (0.0,) * 6))
        v.apply_controls(om.channels(alloc_r.setpoint), True)
        for _ in range(substeps):
            v.step(dt)
        if s.t > 8.0:
            e_pos = math.dist(r.p_ned, target.pos_ned)
            e_att = max(abs(a) for a in euler)
            worst_late = (max(worst_late[0], e_pos), max(worst_late[1], e_att))
    assert worst_late[0] < 0.02 and worst_late[1] < 0.01, worst_late
