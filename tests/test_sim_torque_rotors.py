"""The simulator's torque-driven rotors (paper 002's airframe) against independent computations.

The simulator integrates angular momenta (simulator/rotor_body.py); these tests hold it against
the rate form of docs/models/skew_tri_3in.md written out here, and against invariants:
conservation of angular momentum and energy with no torques or drag, the steady spin rate the model
page predicts, and the ground holding the vehicle while its rotors spin up.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from airframes import load_airframe
from simulator.rigid_body import quat_from_euler, rotate_body_to_ned
from simulator.rotor_body import RotorBody
from simulator.torque_vehicle import TorqueVehicle, build_vehicle

AF = load_airframe("skew_tri_3in")
V, M = AF.vehicle, AF.motor
R = [np.array(r.position_frd_m) for r in AF.rotors]
D = [np.array(r.thrust_axis_frd) for r in AF.rotors]


def body(k_f: float = M.thrust_coefficient, d_p: float = M.rotor_viscosity_nms,
         damping: tuple[float, float, float] = V.angular_damping_nms) -> RotorBody:
    return RotorBody(V.mass_kg, V.inertia_kgm2, [tuple(r) for r in R], [tuple(d) for d in D], k_f,
                     M.rotor_inertia_kgm2, d_p, damping)


def rates_model_page(omega: np.ndarray, w: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """omega' and w' of the model page: J_b omega' = sum r x F - sum u d - D_r omega - omega x H."""
    j_r = np.diag(V.inertia_kgm2)
    j_p, d_p = M.rotor_inertia_kgm2, M.rotor_viscosity_nms
    thrust = M.thrust_coefficient * w * np.abs(w)
    h = j_r @ omega + j_p * sum(wi * di for wi, di in zip(w, D, strict=True))
    moment = sum(np.cross(ri, ti * di) for ri, ti, di in zip(R, thrust, D, strict=True))
    moment = moment - sum(ui * di for ui, di in zip(u, D, strict=True)) - np.array(V.angular_damping_nms) * omega
    j_b = j_r - j_p * sum(np.outer(di, di) for di in D)
    omega_dot = np.linalg.solve(j_b, moment - np.cross(omega, h))
    w_dot = (u - d_p * w) / j_p - np.array([di @ omega_dot for di in D])
    return omega_dot, w_dot


def body_at(q: tuple[float, float, float, float], omega: np.ndarray, w: np.ndarray) -> RotorBody:
    b = body()
    b.qw, b.qx, b.qy, b.qz = q
    b.wx, b.wy, b.wz = (float(x) for x in omega)
    b.rotor_speed[:] = [float(x) for x in w]
    return b


def test_momentum_form_equals_the_model_pages_rate_form():
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = quat_from_euler(*rng.uniform(-0.5, 0.5, 3))
        omega = rng.uniform(-2.0, 2.0, 3)
        w = rng.uniform(-1200.0, 1200.0, 3)
        u = rng.uniform(-0.4, 0.4, 3)
        dt = 1e-5
        ahead, behind = body_at(q, omega, w), body_at(q, omega, w)  # two of one state (no copy of a compiled class)
        ahead.step(dt, list(u), (0.0, 0.0, 0.0))
        behind.step(-dt, list(u), (0.0, 0.0, 0.0))  # RK4 runs backwards as well: a central difference
        fd_omega = (np.array([ahead.wx, ahead.wy, ahead.wz]) - np.array([behind.wx, behind.wy, behind.wz])) / (2 * dt)
        fd_w = (np.array(ahead.rotor_speed) - np.array(behind.rotor_speed)) / (2 * dt)
        omega_dot, w_dot = rates_model_page(omega, w, u)
        assert np.allclose(fd_omega, omega_dot, rtol=0.0, atol=1e-6 * np.max(np.abs(omega_dot))), (fd_omega, omega_dot)
        assert np.allclose(fd_w, w_dot, rtol=0.0, atol=1e-6 * np.max(np.abs(w_dot))), (fd_w, w_dot)


def test_free_rotation_conserves_angular_momentum_and_energy():
    b = body(k_f=0.0, d_p=0.0, damping=(0.0, 0.0, 0.0))
    b.wx, b.wy, b.wz = 0.7, -1.1, 0.4
    b.rotor_speed[:] = [900.0, -400.0, 1300.0]
    h0 = np.array(rotate_body_to_ned(b.q, b.angular_momentum_check()))
    e0 = b.kinetic_energy()
    for _ in range(2000):
        b.step(1e-3, [0.0, 0.0, 0.0], (0.0, 0.0, 0.0))
    h1 = np.array(rotate_body_to_ned(b.q, b.angular_momentum_check()))
    assert np.allclose(h0, h1, rtol=1e-7, atol=1e-10)  # conserved in the world frame
    assert b.kinetic_energy() == pytest.approx(e0, rel=1e-7)


def test_equal_rotors_spin_the_body_at_the_predicted_rate():
    """Level, equal rotor speeds carrying the weight, u = D_p w: the body turns about the vertical at
    Omega_0 = sqrt(3) (D_p w - r T) / D_r (clockwise seen from above when the reaction dominates)."""
    v = build_vehicle(AF, initial_position_ned=(0.0, 0.0, -50.0))
    assert isinstance(v, TorqueVehicle)
    w = v.weight_carrying_speeds()
    assert max(w) - min(w) < 1e-3 * max(w)
    v.set_rotor_speeds(w)
    torque = M.rotor_viscosity_nms * w[0]
    channels = [torque / M.max_torque_nm] * 3 + [0.0] * 13
    for _ in range(3000):
        v.apply_controls(channels, True)
        v.step(1e-3)
    r = v.snapshot()
    thrust = M.thrust_coefficient * w[0] ** 2
    radius = float(np.linalg.norm(R[0]))
    omega0 = math.sqrt(3.0) * (M.rotor_viscosity_nms * w[0] - radius * thrust) / V.angular_damping_nms[2]
    assert r.omega_frd[2] == pytest.approx(omega0, rel=2e-3)
    assert abs(r.omega_frd[0]) < 1e-3 and abs(r.omega_frd[1]) < 1e-3
    assert abs(r.v_ned[2]) < 0.05  # the weight stays carried (rotor speeds do not drift)


def test_ground_holds_while_the_rotors_spin_up_and_releases_above_the_weight():
    v = build_vehicle(AF)
    assert v.ground.on_ground
    hover = v.weight_carrying_speeds()[0]
    hold_torque = 0.9 * M.rotor_viscosity_nms * hover * 0.95  # settles below the weight-carrying speed
    for _ in range(3000):
        v.apply_controls([hold_torque / M.max_torque_nm] * 3 + [0.0] * 13, True)
        v.step(1e-3)
    r = v.snapshot()
    assert r.on_ground and r.p_ned[2] == -V.gear_height_m
    assert min(r.rotor_speed) > 0.5 * hover  # spun up while held
    for _ in range(2000):
        v.apply_controls([1.0] * 3 + [0.0] * 13, True)  # full torque: thrust beyond the weight
        v.step(1e-3)
    assert not v.ground.on_ground and v.snapshot().p_ned[2] < -V.gear_height_m - 0.05


def test_disarmed_rotors_coast_down_and_nan_commands_count():
    v = build_vehicle(AF, initial_position_ned=(0.0, 0.0, -100.0))
    v.set_rotor_speeds([800.0, 800.0, 800.0])
    v.apply_controls([float("nan")] + [0.5] * 15, True)
    assert v.nonfinite_commands == 1 and v.snapshot().motor_torque_cmd[0] == 0.0  # NaN: no torque
    v.apply_controls([0.5] * 16, False)
    for _ in range(500):
        v.step(1e-3)
    assert all(abs(w) < 800.0 for w in v.snapshot().rotor_speed)
    assert all(t == 0.0 for t in v.snapshot().motor_torque_cmd)
