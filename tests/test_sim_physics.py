"""Dynamics invariants and component behaviour of the simulator's physics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from airframe_sets import ALL_AIRFRAMES
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from airframes import load_airframe
from airframes.output_convention import motor_speed_from_command
from simulator.actuators import MotorBank, ServoBank
from simulator.environment import paper000_eq40
from simulator.rigid_body import RigidBody, RigidBodyState, quat_from_euler, rotate_body_to_ned
from simulator.sensors import Sensors
from simulator.torque_vehicle import build_vehicle
from simulator.vehicle import Vehicle

AF = load_airframe("tilt_tri_2dof")
DT = 1.0 / AF.simulation.physics_rate_hz
G = AF.vehicle.gravity_mps2
M = AF.vehicle.mass_kg


def hover_speed() -> float:
    """Each arm carries m g / 3: 2 k_f w^2 = m g / 3."""
    return math.sqrt(M * G / 3.0 / (2.0 * AF.motor.thrust_coefficient))


def controls(motor: float = 0.0, alpha: float = 0.0, beta: float = 0.0) -> list[float]:
    """16 channels: the same command to every motor / alpha servo / beta servo."""
    c = [0.0] * 16
    for ch in range(3):
        c[ch] = motor
        c[3 + ch] = alpha / AF.servo.max_rad
        c[6 + ch] = beta / AF.servo.max_rad
    return c


def run(v: Vehicle, seconds: float) -> None:
    for _ in range(round(seconds / DT)):
        v.step(DT)


# --- rigid body ----------------------------------------------------------------------------


def test_free_fall_matches_half_g_t_squared() -> None:
    v = Vehicle(AF, initial_position_ned=(0.0, 0.0, -100.0))
    v.apply_controls(controls(), armed=False)
    run(v, 2.0)
    assert not v.ground.on_ground
    assert v.body.pz == pytest.approx(-100.0 + 0.5 * G * 2.0**2, abs=1e-9)
    assert v.body.vz == pytest.approx(G * 2.0, abs=1e-9)
    assert (v.body.px, v.body.py) == (0.0, 0.0)


def _energy_and_momentum(b: RigidBody) -> tuple[float, np.ndarray]:
    i = np.asarray(b.inertia)
    w = np.array([b.wx, b.wy, b.wz])
    h_body = i * w
    return 0.5 * float(w @ h_body), np.asarray(rotate_body_to_ned(b.q, tuple(h_body)))


@pytest.mark.parametrize("omega", [(1.0, 0.1, 2.0), (0.05, 3.0, 0.2), (2.0, -1.5, 4.0)])
def test_torque_free_rotation_conserves_energy_and_momentum(omega: tuple[float, float, float]) -> None:
    b = RigidBody(1.0, (0.1, 0.2, 0.3))  # strongly asymmetric: the tumbling is non-trivial
    b.set_state(RigidBodyState((0, 0, 0), (0, 0, 0), quat_from_euler(0.3, -0.2, 1.0), omega))
    e0, h0 = _energy_and_momentum(b)
    for _ in range(20000):  # 20 s
        b.step(DT, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    e1, h1 = _energy_and_momentum(b)
    assert e1 == pytest.approx(e0, rel=1e-9)
    np.testing.assert_allclose(h1, h0, rtol=0, atol=1e-9 * np.linalg.norm(h0))


@settings(max_examples=50, deadline=None)
@given(
    st.tuples(*[st.floats(-8, 8)] * 3),
    st.tuples(*[st.floats(-2, 2)] * 3),
    st.tuples(*[st.floats(-20, 20)] * 3),
)
def test_quaternion_norm_stays_one(omega, moment, force) -> None:  # type: ignore[no-untyped-def]
    b = RigidBody(M, AF.vehicle.inertia_kgm2)
    b.set_state(RigidBodyState((0, 0, 0), (0, 0, 0), quat_from_euler(0.5, 0.2, -2.0), omega))
    for _ in range(500):
        b.step(DT, *force, *moment, 0.0, 0.0, G)
        assert abs(b.qw**2 + b.qx**2 + b.qy**2 + b.qz**2 - 1.0) < 1e-14
        assert b.qw >= 0.0


def _ivp_reference(b: RigidBody, s0: RigidBodyState, f, m, a, t_end):  # type: ignore[no-untyped-def]
    def rhs(_t: float, y: np.ndarray) -> list[float]:
        s = RigidBodyState(tuple(y[0:3]), tuple(y[3:6]), tuple(y[6:10]), tuple(y[10:13]))
        return list(b.derivative(s, f, m, a))

    y0 = [*s0.p_ned, *s0.v_ned, *s0.q, *s0.omega_frd]
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-12, atol=1e-12)
    y = sol.y[:, -1]
    y[6:10] /= np.linalg.norm(y[6:10])
    return y


@pytest.mark.parametrize("seed", range(4))
def test_rk4_agrees_with_solve_ivp(seed: int) -> None:
    rng = np.random.default_rng(seed)
    f = tuple(rng.uniform(-10, 10, 3))
    m = tuple(rng.uniform(-0.5, 0.5, 3))
    a = (0.1, -0.2, G)
    s0 = RigidBodyState(
        tuple(rng.uniform(-1, 1, 3)),
        tuple(rng.uniform(-2, 2, 3)),
        quat_from_euler(*rng.uniform(-1, 1, 3)),
        tuple(rng.uniform(-3, 3, 3)),
    )
    b = RigidBody(M, AF.vehicle.inertia_kgm2, s0)
    for _ in range(1000):
        b.step(DT, *f, *m, *a)
    s = b.state
    got = np.array([*s.p_ned, *s.v_ned, *s.q, *s.omega_frd])
    ref = _ivp_reference(b, s0, f, m, a, 1.0)
    if ref[6] < 0:  # the integrator keeps w >= 0
        ref[6:10] *= -1
    np.testing.assert_allclose(got, ref, atol=1e-8)


def test_one_step_matches_derivative_to_first_order() -> None:
    s0 = RigidBodyState((1.0, 2.0, -3.0), (0.5, -0.4, 0.3), quat_from_euler(0.2, -0.3, 0.9), (0.7, -1.1, 0.4))
    f, m, a = (1.0, -2.0, -12.0), (0.05, -0.02, 0.1), (0.0, 0.0, G)
    b = RigidBody(M, AF.vehicle.inertia_kgm2, s0)
    d = np.array(b.derivative(s0, f, m, a))
    y0 = np.array([*s0.p_ned, *s0.v_ned, *s0.q, *s0.omega_frd])
    for h in (1e-4, 1e-5):
        b.set_state(s0)
        b.step(h, *f, *m, *a)
        s = b.state
        y1 = np.array([*s.p_ned, *s.v_ned, *s.q, *s.omega_frd])
        np.testing.assert_allclose((y1 - y0) / h, d, atol=20 * h)


# --- vehicle ---------------------------------------------------------------------------------


def test_hover_at_a_third_of_the_weight_per_arm_keeps_still() -> None:
    v = Vehicle(AF, initial_position_ned=(3.0, -2.0, -10.0))
    w = hover_speed()
    v.set_hover_speed(w)
    v.apply_controls(controls(motor=w / AF.motor.max_speed_rad_s), armed=True)
    run(v, 5.0)
    s = v.body.state
    np.testing.assert_allclose(s.p_ned, (3.0, -2.0, -10.0), atol=1e-9)
    np.testing.assert_allclose(s.v_ned, (0.0, 0.0, 0.0), atol=1e-9)
    np.testing.assert_allclose(s.q, (1.0, 0.0, 0.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(s.omega_frd, (0.0, 0.0, 0.0), atol=1e-12)
    rec = v.snapshot()
    np.testing.assert_allclose(rec.thrust, [M * G / 3] * 3, rtol=1e-12)
    np.testing.assert_allclose(rec.specific_force_frd, (0.0, 0.0, -G), atol=1e-9)


def test_resting_on_the_ground_with_zero_thrust_stays_put() -> None:
    v = Vehicle(AF)
    assert v.ground.on_ground
    v.apply_controls(controls(), armed=True)
    run(v, 2.0)
    s = v.body.state
    assert v.ground.on_ground
    assert s.p_ned == (0.0, 0.0, -AF.vehicle.gear_height_m)
    assert s.v_ned == (0.0, 0.0, 0.0)
    np.testing.assert_allclose(v.snapshot().specific_force_frd, (0.0, 0.0, -G), atol=1e-12)


def test_ground_holds_below_weight_and_releases_above() -> None:
    v = Vehicle(AF)
    w = hover_speed()
    v.set_hover_speed(0.99 * w)
    v.apply_controls(controls(motor=0.99 * w / AF.motor.max_speed_rad_s), armed=True)
    run(v, 1.0)
    assert v.ground.on_ground and v.body.pz == -AF.vehicle.gear_height_m
    v.apply_controls(controls(motor=1.2 * w / AF.motor.max_speed_rad_s), armed=True)
    run(v, 1.0)
    assert not v.ground.on_ground
    assert v.body.pz < -AF.vehicle.gear_height_m - 0.1
    assert v.body.vz < 0.0


def test_landing_levels_the_vehicle_and_keeps_heading() -> None:
    v = Vehicle(AF, initial_position_ned=(0.0, 0.0, -1.0))
    v.body.set_state(RigidBodyState((0, 0, -1.0), (0, 0, 0), quat_from_euler(0.1, -0.1, 0.7), (0, 0, 0)))
    v.apply_controls(controls(), armed=False)
    run(v, 1.0)
    assert v.ground.on_ground and v.ground.touchdowns == 1
    s = v.body.state
    assert s.p_ned[2] == -AF.vehicle.gear_height_m
    np.testing.assert_allclose(s.q, (math.cos(0.35), 0.0, 0.0, math.sin(0.35)), atol=1e-12)


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_the_accelerometer_sees_the_touchdown(airframe) -> None:
    """A drop from 1 m with the motors off, sampled once per control period as the lockstep loop does:
    the snapshots' accelerations, each held over its period, add up to the velocity change (zero: at rest
    before, at rest after), the impact included, and the gyro's rates to the levelling at touchdown (scipy's
    rotations as the independent integral); the IMU is then consistent with the motion it reports. The
    truth's own rates stay the body's (no spike)."""
    af = load_airframe(airframe)
    v = build_vehicle(af, initial_position_ned=(0.0, 0.0, -1.0))
    v.body.vx = 0.3  # sliding too: the impact stops every component
    q0 = quat_from_euler(0.1, -0.15, 0.7)  # and tilted: the touchdown levels it
    v.body.qw, v.body.qx, v.body.qy, v.body.qz = q0
    period = 1.0 / af.autopilot.loop_rate_hz
    substeps = round(af.simulation.physics_rate_hz / af.autopilot.loop_rate_hz)
    dv = [0.0, 0.0, 0.0]
    q = Rotation.from_quat([q0[1], q0[2], q0[3], q0[0]])  # the gyro's integral, as a filter forms it
    peak = 0.0
    for _ in range(round(1.5 / period)):
        r = v.snapshot()
        for i in range(3):
            dv[i] += r.accel_ned[i] * period
        q = q * Rotation.from_rotvec(np.array(r.gyro_frd) * period)
        peak = max(peak, -r.accel_ned[2])
        assert max(map(abs, r.omega_frd)) < 1e-9  # released with no rate, at rest after: the truth has none
        for _ in range(substeps):
            v.step(1.0 / af.simulation.physics_rate_hz)
    r = v.snapshot()
    assert v.ground.on_ground and v.ground.touchdowns == 1
    # from (0.3, 0, 0) to rest: the sum is -0.3 m/s north and 0 down (the fall's g t, then the impact), but
    # for the touchdown's own period: its snapshot, taken before, holds g over the part spent on the ground
    assert dv[0] == pytest.approx(-0.3, abs=1e-9) and dv[1] == pytest.approx(0.0, abs=1e-9)
    assert 0.0 <= dv[2] <= af.vehicle.gravity_mps2 * period + 1e-9  # without the impact: 4.4 m/s
    assert peak > 100.0  # 4.4 m/s stopped within one 4 ms period: the mean deceleration, ~1100 m/s^2
    assert v.snapshot().accel_ned == (0.0, 0.0, 0.0)  # taken once: at rest afterwards
    qw, qx, qy, qz = v.body.qw, v.body.qx, v.body.qy, v.body.qz
    assert (q.inv() * Rotation.from_quat([qx, qy, qz, qw])).magnitude() < 1e-9  # the levelling, seen by the gyro


def test_disturbance_active_only_inside_its_window() -> None:
    v = Vehicle(AF, initial_position_ned=(0.0, 0.0, -1000.0), extra_disturbance_windows_s=[(1.0, 2.0)])
    seen = []
    for _ in range(3000):
        rec = v.snapshot()
        seen.append((rec.time_s, rec.disturbance_active, rec.disturbance))
        v.step(DT)
    for t, active, d in seen:
        inside = 1.0 <= t + 1e-9 < 2.0  # sim time is a sum of 1 ms steps
        if abs(t - 1.0) > 1e-6 and abs(t - 2.0) > 1e-6:
            assert active == inside, t
            assert d == (paper000_eq40(t) if inside else (0.0,) * 6)


def test_disturbance_acts_as_body_accelerations() -> None:
    v = Vehicle(AF, initial_position_ned=(0.0, 0.0, -1000.0))
    v.disturbance.switched_on = True
    b0 = v.body.state
    v.step(DT)
    d = paper000_eq40(0.0)
    b1 = v.body.state
    # over one step from rest: dw/dt = d[3:6] (no gyroscopic term yet), dv_z/dt = g + d[2]
    np.testing.assert_allclose(np.subtract(b1.omega_frd, b0.omega_frd) / DT, d[3:6], rtol=1e-3)
    assert (b1.v_ned[2] - b0.v_ned[2]) / DT == pytest.approx(G + d[2], rel=1e-3)


def test_disarmed_motors_spin_down() -> None:
    v = Vehicle(AF, initial_position_ned=(0.0, 0.0, -100.0))
    v.set_hover_speed(hover_speed())
    v.apply_controls(controls(motor=0.5), armed=False)
    run(v, 0.5)
    assert max(v.motors.speed) < 1e-6
    assert v.motors.setpoint == [0.0, 0.0, 0.0]


# --- actuators -------------------------------------------------------------------------------


def test_motor_lag_reaches_63_percent_at_tau() -> None:
    bank = MotorBank(AF.motor, 1)
    tau = AF.motor.time_constant_s
    u = 0.1  # small step: the slew limit is not reached (w_max u / tau < slew)
    assert AF.motor.max_speed_rad_s * u / tau < AF.motor.slew_limit_rad_s2
    bank.command(0, u)
    for _ in range(round(tau / DT)):
        bank.step(DT)
    target = motor_speed_from_command(u, AF.motor)
    assert bank.speed[0] / target == pytest.approx(1 - math.exp(-1), rel=1e-9)


def test_motor_slew_limit_and_saturation() -> None:
    bank = MotorBank(AF.motor, 1)
    bank.command(0, 1.0)
    for _ in range(10):
        bank.step(DT)
    assert bank.speed[0] == pytest.approx(AF.motor.slew_limit_rad_s2 * 10 * DT)
    for _ in range(2000):
        bank.step(DT)
    assert bank.speed[0] == pytest.approx(AF.motor.max_speed_rad_s, rel=1e-9)
    bank.command(0, 5.0)  # out of range: clipped to full speed
    bank.step(DT)
    assert bank.speed[0] <= AF.motor.max_speed_rad_s


def test_motor_nonfinite_command_counts_as_zero() -> None:
    bank = MotorBank(AF.motor, 2)
    bank.command(0, 0.7)
    bank.command(0, float("nan"))
    bank.command(1, float("inf"))
    assert bank.setpoint == [0.0, 0.0]
    assert bank.nonfinite_commands == 2


def test_motor_efficiency_scales_thrust() -> None:
    v = Vehicle(AF, initial_position_ned=(0.0, 0.0, -100.0))
    v.set_motor_efficiency(1, 0.25)
    v.apply_controls(controls(motor=0.6), armed=True)
    run(v, 1.0)
    rec = v.snapshot()
    assert rec.thrust[1] == pytest.approx(0.25 * rec.thrust[0], rel=1e-9)
    assert rec.thrust_cmd[1] == rec.thrust_cmd[0]
    v.set_motor_efficiency(2, 0.0)
    run(v, 1.0)
    assert v.snapshot().thrust[2] == 0.0


def test_servo_rate_limit_60_degrees_in_0_24_s() -> None:
    bank = ServoBank(AF.servo, 1, DT)
    bank.command(0, 1.0)  # +90 deg
    for _ in range(240):
        bank.step(DT)
    assert math.degrees(bank.angle[0]) == pytest.approx(60.0, abs=1e-4)
    for _ in range(200):
        bank.step(DT)
    assert bank.angle[0] == pytest.approx(AF.servo.max_rad)


def test_servo_position_limits() -> None:
    bank = ServoBank(AF.servo, 2, DT)
    bank.command(0, 3.0)
    bank.command(1, -7.0)
    for _ in range(2000):
        bank.step(DT)
    assert bank.angle == pytest.approx([AF.servo.max_rad, AF.servo.min_rad])
    bank.set_angle(0, 10.0)
    assert bank.angle[0] == AF.servo.max_rad


def test_servo_nonfinite_holds_last_setpoint_and_stuck_holds_angle() -> None:
    bank = ServoBank(AF.servo, 2, DT)
    bank.command(0, 0.5)
    bank.command(0, float("nan"))
    assert bank.setpoint[0] == pytest.approx(0.5 * AF.servo.max_rad)
    assert bank.nonfinite_commands == 1
    for _ in range(50):
        bank.step(DT)
    bank.stuck[0] = True
    held = bank.angle[0]
    for _ in range(500):
        bank.step(DT)
    assert bank.angle[0] == held


def test_servo_delay() -> None:
    servo = AF.servo.__class__(AF.servo.min_rad, AF.servo.max_rad, AF.servo.rate_limit_rad_s, 0.02)
    bank = ServoBank(servo, 1, DT)
    assert bank.delay_steps == 20
    bank.command(0, 1.0)
    for _ in range(20):
        bank.step(DT)
    assert bank.angle[0] == 0.0
    bank.step(DT)
    assert bank.angle[0] == pytest.approx(AF.servo.rate_limit_rad_s * DT)


# --- sensors ---------------------------------------------------------------------------------


def test_sensors_are_seeded() -> None:
    a, b, c = (Sensors(AF.simulation.sensor_noise, s) for s in (7, 7, 8))
    q, w, f, p = (1.0, 0.0, 0.0, 0.0), (0.1, 0.2, 0.3), (0.0, 0.0, -G), (1.0, 2.0, -3.0)
    ra = [a.imu_baro_mag(q, w, f, p) for _ in range(5)]
    assert ra == [b.imu_baro_mag(q, w, f, p) for _ in range(5)]
    assert ra != [c.imu_baro_mag(q, w, f, p) for _ in range(5)]


def test_noise_free_sensors_read_the_truth() -> None:
    s = Sensors({}, 0)
    q = quat_from_euler(0.0, 0.0, math.pi / 2)  # facing east: north is on the left (-y)
    r = s.imu_baro_mag(q, (0.1, 0.2, 0.3), (0.0, 0.0, -G), (0.0, 0.0, -100.0))
    assert r.gyro_frd == (0.1, 0.2, 0.3)
    assert r.mag_frd[1] == pytest.approx(-0.2139, abs=1e-6)
    assert r.pressure_alt_m == 100.0
    assert r.abs_pressure_hpa == pytest.approx(1001.29, abs=0.05)  # ISA at 100 m
    fix = s.gps((111.0, 0.0, -5.0), (1.0, 2.0, 3.0))
    assert fix.lat_deg == pytest.approx(47.397742 + 111.0 / 6378137.0 * 180 / math.pi)
    assert fix.alt_m == 5.0


def test_wind_fault_from_north_pushes_south_through_linear_drag() -> None:
    from mavlink_dialect import mavlink
    from simulator.faults import apply_fault

    v = Vehicle(AF, initial_position_ned=(0.0, 0.0, -100.0), linear_drag_n_per_m_s=0.3)
    w = hover_speed()
    v.set_hover_speed(w)
    v.apply_controls(controls(motor=w / AF.motor.max_speed_rad_s), armed=True)
    assert apply_fault(v, mavlink.TRI_FAULT_WIND, 0, 5.0, True) is None
    run(v, 1.0)
    assert v.body.vx < -0.5 and abs(v.body.vy) < 1e-12
    assert v.faults_active["wind"]
    assert apply_fault(v, mavlink.TRI_FAULT_CLEAR_ALL, 0, 0.0, False) is None
    assert not any(v.faults_active.values())
    assert apply_fault(v, 99, 0, 0.0, True) == "unknown fault type 99"
