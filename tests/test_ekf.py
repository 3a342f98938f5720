"""The ``ekf`` estimator, offline: the simulator's vehicle and realistic sensors, the HIL messages
of simulator/messages.py through a MAVLink round trip (float32 fields, integer GPS), the EKF fed as
the autopilot feeds an estimator.

Flights are closed loops on the truth (the paper-000 airframe's feedback linearization, guidance
and allocation fly a scripted plan; the EKF watches), so the estimate is judged against a
trajectory it does not steer. Consistency is the normalised estimation error squared (NEES,
e^T P^-1 e over position, velocity and attitude, 3 degrees of freedom each) against its 95 %
two-sided chi-square interval [0.216, 9.35]: a consistent filter is inside 95 % of the time.
Consecutive samples are strongly correlated (the errors wander at the filter's time constants), so
one 60 s flight gives that fraction to within several per cent; the bound asserted is 80 %.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np
import pytest

import autopilot.stages  # noqa: F401  (fills the registries)
from airframes import Airframe, load_airframe
from airframes.schema import SensorSpec
from autopilot.allocation.reversible_mapping import ReversibleMappingAllocator
from autopilot.control.base import NO_DISTURBANCE
from autopilot.control.feedback_linearization import FeedbackLinearization
from autopilot.estimation.ekf import EkfEstimator
from autopilot.estimation.ekf_core import ErrorStateKF, heading_jacobian, rotation
from autopilot.guidance.goals import AttitudeGoal, PositionGoal
from autopilot.guidance.navigator import Navigator
from autopilot.mathutil import quat_to_euler
from autopilot.output_map import OutputMap
from autopilot.registry import ESTIMATORS
from autopilot.types import VehicleState
from mavlink_dialect import mavlink as ml
from mavlink_dialect import new_mav
from simulator import messages
from simulator.rigid_body import quat_from_euler
from simulator.sensors import GpsFix, Sensors
from simulator.torque_vehicle import build_vehicle

PERIOD_US = 4000
CHI2_3_95 = (0.2158, 9.348)  # two-sided 95 % interval of chi-square with 3 degrees of freedom
F = ml.ESTIMATOR_POS_HORIZ_ABS | ml.ESTIMATOR_POS_HORIZ_REL | ml.ESTIMATOR_VELOCITY_HORIZ
ALL_GOOD = (ml.ESTIMATOR_ATTITUDE | F | ml.ESTIMATOR_VELOCITY_VERT | ml.ESTIMATOR_POS_VERT_ABS
            | ml.ESTIMATOR_PRED_POS_HORIZ_REL | ml.ESTIMATOR_PRED_POS_HORIZ_ABS)


def realistic(name: str = "tilt_tri_2dof", **spec: Any) -> Airframe:
    af = load_airframe(name)
    return dataclasses.replace(af, simulation=dataclasses.replace(af.simulation,
                                                                  sensors=SensorSpec(**spec)))


def hil_gps(t_us: int, fix: GpsFix) -> Any:
    """simulator.messages.hil_gps with the fix's own fix_type, eph/epv, satellites (asked of the lead)."""
    m = messages.hil_gps(t_us, fix)
    m.fix_type, m.eph, m.epv, m.satellites_visible = fix.fix_type, fix.eph_cm, fix.epv_cm, fix.satellites
    return m


class Link:
    """A MAVLink 2 round trip, as the sim link does it."""

    def __init__(self) -> None:
        self.mav = new_mav(1, 1)

    def __call__(self, msg: Any) -> Any:
        return self.mav.parse_buffer(msg.pack(self.mav))[0]


def feed(ekf: EkfEstimator, batch: Sequence[Any]) -> None:
    """The autopilot's order: truth, actuator feedback, GPS, then HIL_SENSOR (the tick)."""
    for m in batch:
        kind = m.get_type()
        if kind == "TRI_LOCAL_TRUTH":
            ekf.on_local_truth(m)
        elif kind == "HIL_STATE_QUATERNION":
            ekf.on_hil_state_quaternion(m)
        elif kind == "TRI_ACTUATOR_STATE":
            ekf.on_actuator_state(m)
        elif kind == "HIL_GPS":
            ekf.on_hil_gps(m)
        elif kind == "HIL_SENSOR":
            ekf.on_hil_sensor(m)


def attitude_error(q_true: tuple[float, ...], q_est: tuple[float, ...]) -> np.ndarray:
    """The filter's error convention: q_true = exp(dtheta) (x) q_est, dtheta in NED."""
    w1, x1, y1, z1 = q_true
    w2, x2, y2, z2 = q_est[0], -q_est[1], -q_est[2], -q_est[3]
    w = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
    v = np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                  w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])
    return 2.0 * v * (1.0 if w >= 0.0 else -1.0)


class Sample(NamedTuple):
    t: float
    p_true: np.ndarray
    v_true: np.ndarray
    q_true: tuple[float, ...]
    est: VehicleState
    P: np.ndarray | None  # every 5th period
    flags: int
    valid: bool
    healthy: bool
    gps_lost_s: float
    ratios: Any
    mag_fault: bool
    baro_fault: bool
    fused: Any
    rejected: Any
    imu: Any
    fix: GpsFix | None


# (time s, position NED, yaw, attitude goal (roll, pitch, yaw) or None)
PLAN: tuple[tuple[float, tuple[float, float, float], float, tuple[float, float, float] | None], ...] = (
    (2.0, (0.0, 0.0, -3.0), 0.0, None),
    (10.0, (4.0, 0.0, -3.0), 0.5, None),
    (18.0, (4.0, 4.0, -4.0), 1.5, None),
    (26.0, (0.0, 4.0, -3.0), -1.0, None),
    (34.0, (1.0, 1.0, -3.0), 0.3, (0.2, 0.1, 0.3)),  # the SIL slice's tilted hold
    (44.0, (2.0, -2.0, -2.5), 2.5, (0.0, 0.0, 2.5)),
    (54.0, (0.0, 0.0, -3.0), 0.0, None),
    (62.0, (3.0, 3.0, -3.0), 1.0, None),
)


def fly(seconds: float, seed: int = 1, events: Sequence[tuple[float, Callable[[Sensors], None]]] = (),
        config: dict[str, Any] | None = None, plan: Sequence[Any] = PLAN,
        batches: list[list[Any]] | None = None) -> tuple[list[Sample], EkfEstimator]:
    """Take off at 2 s and fly ``plan`` on the truth; the EKF runs on the sensors alongside (each
    period's messages appended to ``batches`` when given)."""
    af = realistic()
    v = build_vehicle(af, seed)
    v.sensors = Sensors.for_airframe(af, seed)  # the lead's vehicle.py change, made here
    cfg = af.autopilot
    ekf = EkfEstimator(af, {"name": "ekf", **(config or {})})
    nav, ctl = Navigator(cfg.guidance), FeedbackLinearization(af, cfg.controller)
    alloc, out = ReversibleMappingAllocator(af, cfg.allocator), OutputMap(af)
    link = Link()
    pending = sorted(events, key=lambda e: e[0])
    legs = list(plan)
    log: list[Sample] = []
    armed = False
    substeps = round(af.simulation.physics_rate_hz / cfg.loop_rate_hz)
    for k in range(round(seconds * 250)):
        t_us = k * PERIOD_US
        t = t_us * 1e-6
        while pending and pending[0][0] <= t + 1e-9:
            pending.pop(0)[1](v.sensors)
        v.time_s = t
        r = v.snapshot()
        imu, fix = v.sensors.sample(t_us, r.q, r.gyro_frd, r.specific_force_frd, r.p_ned, r.v_ned)
        batch = [link(messages.local_truth(t_us, r)), link(messages.state_quaternion(t_us, r, v.sensors, (0, 0, 0))),
                 link(messages.actuator_state(t_us, r))]
        if fix is not None:
            batch.append(link(hil_gps(t_us, fix)))
        batch.append(link(messages.hil_sensor(t_us, imu)))
        feed(ekf, batch)
        if batches is not None:
            batches.append(batch)
        est = ekf.filter_estimate(t)  # the state its covariance describes (estimate() adds the output lag)
        truth = VehicleState(t, r.p_ned, r.v_ned, r.q, quat_to_euler(r.q), r.omega_frd, r.on_ground, r.rotor_speed)
        if not armed and t >= plan[0][0]:
            armed = True
            nav.reset(truth)
        if armed:
            while legs and t >= legs[0][0]:
                _, p, yaw, att = legs.pop(0)
                nav.set_position_goal(PositionGoal(p, None, None, yaw, None))
                if att is not None:
                    nav.set_attitude_goal(AttitudeGoal(att))
            u = ctl.update(t, truth, nav.step(0.004), NO_DISTURBANCE)
            channels = out.channels(alloc.allocate(u, truth).setpoint)
        else:
            channels = [0.0] * 16
        v.apply_controls(channels, armed)
        log.append(Sample(t, np.array(r.p_ned), np.array(r.v_ned), r.q, est,
                          ekf.covariance() if k % 5 == 0 else None, ekf.flags, ekf.valid, ekf.healthy,
                          ekf.gps_lost_s, ekf.test_ratios, ekf.mag_fault, ekf.baro_fault, ekf.fused, ekf.rejected,
                          imu, fix))
        for _ in range(substeps):
            v.step(1.0 / af.simulation.physics_rate_hz)
    return log, ekf


def errors(s: Sample) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (s.p_true - np.array(s.est.pos_ned), s.v_true - np.array(s.est.vel_ned),
            attitude_error(s.q_true, s.est.quat))


def window(log: list[Sample], t0: float, t1: float) -> list[Sample]:
    return [s for s in log if t0 <= s.t < t1]


@pytest.fixture(scope="module")
def flight() -> tuple[list[Sample], EkfEstimator]:
    return fly(68.0)


# --- the filter's math against independent computations -----------------------------------------


def _boxplus(kf: ErrorStateKF, dx: np.ndarray) -> None:
    kf.inject(np.asarray(dx, dtype=float))


def _state(kf: ErrorStateKF) -> tuple[tuple[float, ...], np.ndarray]:
    q = (kf.qw, kf.qx, kf.qy, kf.qz)
    rest = np.array([kf.vn, kf.ve, kf.vd, kf.pn, kf.pe, kf.pd, kf.bgx, kf.bgy, kf.bgz, kf.bax, kf.bay, kf.baz, kf.bb])
    return q, rest


def test_transition_matrix_is_the_numerical_jacobian_of_the_strapdown() -> None:
    """F's columns against central differences of the nominal propagation in the error coordinates."""
    dt, eps = 0.004, 1e-6
    imu = (0.3, -0.5, 0.8, 1.2, -0.7, -9.0)

    def make() -> ErrorStateKF:
        kf = ErrorStateKF(9.81, (0.0,) * 16)
        kf.set_attitude(*quat_from_euler(0.3, -0.2, 1.1))
        kf.vn, kf.ve, kf.vd, kf.pn, kf.pe, kf.pd = 1.0, -2.0, 0.5, 3.0, 4.0, -5.0
        kf.bgx, kf.bgy, kf.bgz, kf.bax, kf.bay, kf.baz = 0.01, -0.02, 0.03, 0.1, -0.2, 0.05
        return kf

    def propagate(dx: np.ndarray) -> tuple[tuple[float, ...], np.ndarray]:
        kf = make()
        _boxplus(kf, dx)
        w, f = imu[:3], imu[3:]
        kf.predict(w[0] - kf.bgx, w[1] - kf.bgy, w[2] - kf.bgz, f[0] - kf.bax, f[1] - kf.bay, f[2] - kf.baz, dt)
        return _state(kf)

    base = make()
    base.P[:] = np.eye(16)
    base.predict(imu[0] - base.bgx, imu[1] - base.bgy, imu[2] - base.bgz, imu[3] - base.bax, imu[4] - base.bay,
                 imu[5] - base.baz, dt)
    f_filter = base.P  # F I F^T with Q = 0: F F^T; compare F itself through its recorded entries
    f_model = np.eye(16)
    f_model.reshape(-1)[base._f_idx] = base._F_flat[base._f_idx]
    assert np.allclose(f_model @ f_model.T, f_filter)
    numeric = np.zeros((16, 16))
    for j in range(16):
        d = np.zeros(16)
        d[j] = eps
        qp, xp = propagate(d)
        qm, xm = propagate(-d)
        numeric[0:3, j] = (attitude_error(qp, qm)) / (2 * eps)
        numeric[3:, j] = (xp - xm) / (2 * eps)
    # first-order discretisation: the dt^2 terms it drops are O(dt^2 |f|) = 2e-4 of the unit diagonal
    assert np.allclose(numeric, f_model, atol=2e-4)


def test_block_update_is_the_textbook_kalman_update() -> None:
    rng = np.random.default_rng(0)
    a = rng.normal(size=(16, 16))
    p0 = a @ a.T * 0.1 + np.eye(16)
    cases = ((6, (0.3, -0.2, 0.1), (0.25, 0.25, 0.5)), (3, (0.1, 0.2), (0.01, 0.02)), (15, (0.4,), (0.3,)))
    for first, ys, rs in cases:
        kf = ErrorStateKF(9.81, (0.0,) * 16)
        kf.P[:] = p0
        dx = np.zeros(16)
        kf.update_block(first, ys, rs, dx)
        k = len(ys)
        h = np.zeros((k, 16))
        h[:, first:first + k] = np.eye(k)
        s = h @ p0 @ h.T + np.diag(rs)
        gain = p0 @ h.T @ np.linalg.inv(s)
        assert np.allclose(dx, gain @ np.array(ys))
        assert np.allclose(kf.P, p0 - gain @ s @ gain.T)


def test_heading_jacobian_is_numerical() -> None:
    v = np.array([0.18, 0.11, 0.43])
    hx, hy = heading_jacobian(*v)
    eps = 1e-7
    for axis, expected in ((0, hx), (1, hy), (2, 1.0)):
        d = np.zeros(3)
        d[axis] = eps
        plus, minus = v + np.cross(d, v), v - np.cross(d, v)
        numeric = (math.atan2(plus[1], plus[0]) - math.atan2(minus[1], minus[0])) / (2 * eps)
        assert numeric == pytest.approx(expected, rel=1e-6)


def test_rotation_matches_the_simulators() -> None:
    from simulator.rigid_body import rotate_body_to_ned

    q = quat_from_euler(0.4, -0.3, 2.0)
    r = np.array(rotation(*q)).reshape(3, 3)
    assert np.allclose(r @ np.array([0.1, 0.2, 0.3]), rotate_body_to_ned(q, (0.1, 0.2, 0.3)))


# --- a kinematic truth: fast start-up, delay and message-handling checks ---------------------------


def kinematic(af: Airframe, seconds: float, truth: Callable[[float], tuple[Any, ...]], seed: int = 0,
              config: dict[str, Any] | None = None,
              events: Sequence[tuple[float, Callable[[Sensors], None]]] = ()
              ) -> tuple[list[tuple[float, Any, VehicleState]], EkfEstimator]:
    """truth(t) -> (p, v, q, omega, f_body, on_ground); returns (t, truth, estimate) per period."""
    ekf = EkfEstimator(af, {"name": "ekf", **(config or {})})
    sensors = Sensors.for_airframe(af, seed)
    link = Link()
    pending = sorted(events, key=lambda e: e[0])
    out = []
    for k in range(round(seconds * 250)):
        t_us = k * PERIOD_US
        t = t_us * 1e-6
        while pending and pending[0][0] <= t + 1e-9:
            pending.pop(0)[1](sensors)
        p, v, q, w, f, ground = truth(t)
        imu, fix = sensors.sample(t_us, q, w, f, p, v)
        batch = [link(ml.MAVLink_tri_local_truth_message(t_us, *p, *v, int(ground)))]
        if fix is not None:
            batch.append(link(hil_gps(t_us, fix)))
        batch.append(link(messages.hil_sensor(t_us, imu)))
        feed(ekf, batch)
        out.append((t, (p, v, q), ekf.estimate(t)))
    return out, ekf


def at_rest(g: float, height: float) -> Callable[[float], tuple[Any, ...]]:
    q = quat_from_euler(0.0, 0.0, 0.7)
    return lambda t: ((0.0, 0.0, -height), (0.0, 0.0, 0.0), q, (0.0, 0.0, 0.0), (0.0, 0.0, -g), True)


@pytest.mark.parametrize("name", ["tilt_tri_2dof", "tilt_tri_1dof", "skew_tri_3in"])
def test_start_up_aligns_then_becomes_healthy(name: str) -> None:
    af = realistic(name)
    run, ekf = kinematic(af, 6.0, at_rest(af.vehicle.gravity_mps2, af.vehicle.gear_height_m))
    assert ekf.aligned and ekf.valid and ekf.healthy and ekf.flags == ALL_GOOD
    _, (p, _, q), est = run[-1]
    assert np.linalg.norm(attitude_error(q, est.quat)) < 0.01
    assert np.linalg.norm(np.array(p) - np.array(est.pos_ned)) < 0.5
    assert est.on_ground  # the contact switch passes through
    assert ekf.reset_counter == 1  # the first fix set the horizontal position


def test_status_and_odometry_fill_their_mavlink_messages() -> None:
    af = realistic()
    run, ekf = kinematic(af, 5.0, at_rest(af.vehicle.gravity_mps2, af.vehicle.gear_height_m))
    mav = new_mav(1, 1)
    st = ekf.status()
    m = mav.parse_buffer(ml.MAVLink_estimator_status_message(5_000_000, *st).pack(mav))[0]
    assert m.flags == ALL_GOOD and 0.0 < m.pos_horiz_accuracy < 1.0 and m.vel_ratio < 1.0
    od = ekf.odometry()
    msg = ml.MAVLink_odometry_message(5_000_000, ml.MAV_FRAME_LOCAL_NED, ml.MAV_FRAME_BODY_FRD, *od)
    m = mav.parse_buffer(msg.pack(mav))[0]
    P = ekf.covariance()
    assert len(od.pose_covariance) == len(od.velocity_covariance) == 21
    assert od.pose_covariance[0] == pytest.approx(P[6, 6]) and od.pose_covariance[6] == pytest.approx(P[7, 7])
    assert od.pose_covariance[20] == pytest.approx(P[2, 2], rel=0.05)  # yaw ~ dtheta_z when level
    assert m.quality == 100 and m.reset_counter == 1 and m.x == pytest.approx(od.x, abs=1e-5)
    assert math.sqrt(od.velocity_covariance[0] + od.velocity_covariance[6]) < 0.1  # at rest, ZUPT


def test_start_hovering_in_the_air_uses_the_fixes_before_and_after_alignment() -> None:
    af = realistic("tilt_tri_1dof")
    g = af.vehicle.gravity_mps2
    q = quat_from_euler(0.1, -0.05, 2.0)
    f = tuple(np.array(rotation(*q)).reshape(3, 3).T @ np.array([0.0, 0.0, -g]))
    run, ekf = kinematic(af, 8.0, lambda t: ((5.0, -3.0, -10.0), (0.0, 0.0, 0.0), q, (0.0, 0.0, 0.0), f, False))
    early = [est for t, _, est in run if 0.2 <= t < 1.0]  # aligning: the last fix and the readings' attitude
    assert all(np.linalg.norm(np.array(e.pos_ned) - (5.0, -3.0, -10.0)) < 3.0 for e in early)
    assert all(np.linalg.norm(attitude_error(q, e.quat)) < 0.02 for e in early)
    _, (p, _, _), est = run[-1]
    assert ekf.healthy and np.linalg.norm(np.array(p) - np.array(est.pos_ned)) < 0.6
    assert np.linalg.norm(attitude_error(q, est.quat)) < 0.01


def test_health_needs_alignment_gps_and_settling() -> None:
    af = realistic()
    g, hgt = af.vehicle.gravity_mps2, af.vehicle.gear_height_m
    ekf = EkfEstimator(af, {"name": "ekf"})
    sensors, link = Sensors.for_airframe(af, 2), Link()
    seen: dict[str, float] = {}
    for k in range(round(6.0 * 250)):
        t_us = k * PERIOD_US
        p, v, q, w, f, ground = at_rest(g, hgt)(t_us * 1e-6)
        imu, fix = sensors.sample(t_us, q, w, f, p, v)
        batch = [link(ml.MAVLink_tri_local_truth_message(t_us, *p, *v, 1))]
        if fix is not None:
            batch.append(link(hil_gps(t_us, fix)))
        batch.append(link(messages.hil_sensor(t_us, imu)))
        feed(ekf, batch)
        for name, on in (("aligned", ekf.aligned), ("valid", ekf.valid), ("healthy", ekf.healthy),
                         ("const_pos", bool(ekf.flags & ml.ESTIMATOR_CONST_POS_MODE))):
            if on and name not in seen:
                seen[name] = t_us * 1e-6
    assert seen["aligned"] == pytest.approx(1.0, abs=0.01)
    assert seen["const_pos"] == pytest.approx(1.0, abs=0.01)  # until the first fix is fused
    assert 1.0 <= seen["valid"] <= 1.2
    assert seen["valid"] + 3.0 <= seen["healthy"] <= seen["valid"] + 3.2


def test_gps_delay_is_compensated() -> None:
    """Level flight north at 3 m/s: the 120 ms old fix, fused against the estimate of its time,
    leaves no along-track error; fused as if current, the estimate lags behind by v x delay.
    A 5 cm GPS, so that the filter's own position error (a few cm) does not hide the 36 cm."""
    af = realistic(gps_pos_noise_m=0.05, gps_alt_noise_m=0.05)
    g = af.vehicle.gravity_mps2

    def cruise(t: float) -> tuple[Any, ...]:
        return ((3.0 * t, 0.0, -20.0), (3.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, -g), False)

    def along_track(config: dict[str, Any]) -> float:
        run, _ = kinematic(af, 30.0, cruise, seed=5, config=config)
        return statistics.fmean(p[0][0] - est.pos_ned[0] for t, p, est in run if t >= 10.0)

    compensated, ignored = along_track({}), along_track({"gps_delay_s": 0.0})
    assert abs(compensated) < 0.03
    assert 0.3 < ignored < 0.42  # the estimate trails the truth by 3 m/s x 0.12 s


def test_stale_repeated_and_broken_messages() -> None:
    af = realistic()
    ekf = EkfEstimator(af, {"name": "ekf"})
    link = Link()
    imu = Sensors.for_airframe(af, 0).sample(0, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, -9.81),
                                            (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))[0]
    for k in range(300):
        ekf.on_hil_sensor(link(messages.hil_sensor(k * PERIOD_US, imu)))
    state = ekf.estimate(0.0)
    ekf.on_hil_sensor(link(messages.hil_sensor(299 * PERIOD_US, imu)))  # the same tick resent
    ekf.on_hil_sensor(link(messages.hil_sensor(100 * PERIOD_US, imu)))  # an old one
    assert ekf.estimate(0.0) == state
    broken = link(messages.hil_sensor(300 * PERIOD_US, imu._replace(gyro_frd=(math.nan, 0.0, 0.0))))
    ekf.on_hil_sensor(broken)
    assert ekf.bad_messages == 1 and ekf.estimate(0.0) == state
    no_fix = link(hil_gps(300 * PERIOD_US, GpsFix(math.nan, math.nan, math.nan, (0.0, 0.0, 0.0), 0, 65535, 65535, 0)))
    ekf.on_hil_gps(no_fix)
    assert not ekf.fused.gps_pos and ekf.gps_lost_s > 1.0


def test_rotor_speeds_and_registry() -> None:
    af = realistic("skew_tri_3in")
    ekf = ESTIMATORS.create("ekf", af, {"name": "ekf", "position_noise_m": 0.0, "attitude_noise_rad": 0.0},
                            seed=0, home_lat_lon=(47.397742, 8.545594))
    msg = ml.MAVLink_tri_actuator_state_message(0, [0.0] * 3, [100.0, -120.0, 90.0], *([[0.0] * 3] * 7))
    ekf.on_actuator_state(msg)
    assert ekf.estimate(0.0).rotor_speed_rad_s == (100.0, -120.0, 90.0)
    with pytest.raises(ValueError, match="unknown EKF parameter"):
        EkfEstimator(af, {"name": "ekf", "gps_delay": 0.1})
    with pytest.raises(ValueError, match=">= 0"):
        EkfEstimator(af, {"name": "ekf", "mag_gate": -1})


def test_white_noise_airframes_get_a_matching_tuning() -> None:
    """Without simulation.sensors the defaults follow sensor_noise: no GPS delay, densities at 250 Hz."""
    packaged = load_airframe("tilt_tri_2dof")
    af = dataclasses.replace(packaged, simulation=dataclasses.replace(packaged.simulation, sensors=None))
    tn = EkfEstimator(af, {"name": "ekf"}).tuning
    assert tn.gps_delay_s == 0.0
    assert tn.gyro_noise_rad_s_rthz == pytest.approx(af.simulation.sensor_noise["gyro_std_rad_s"] / math.sqrt(250))
    assert tn.gps_pos_noise_m == pytest.approx(0.01)


# --- the 60 s flight --------------------------------------------------------------------------------


def test_nees_within_chi_square_bounds_most_of_the_time(flight: tuple[list[Sample], EkfEstimator]) -> None:
    log, ekf = flight
    nees: dict[str, list[float]] = {"position": [], "velocity": [], "attitude": []}
    for s in window(log, 8.0, 68.0):
        if s.P is None:
            continue
        ep, ev, ea = errors(s)
        nees["position"].append(float(ep @ np.linalg.solve(s.P[6:9, 6:9], ep)))
        nees["velocity"].append(float(ev @ np.linalg.solve(s.P[3:6, 3:6], ev)))
        nees["attitude"].append(float(ea @ np.linalg.solve(s.P[0:3, 0:3], ea)))
    lo, hi = CHI2_3_95
    report = []
    for name, values in nees.items():
        x = np.array(values)
        inside = float(np.mean((x > lo) & (x < hi)))
        report.append(f"{name}: {inside:.1%} inside [{lo}, {hi}], mean NEES {x.mean():.2f} (3 if consistent)")
        assert inside >= 0.80, report[-1]
        assert 1.0 < x.mean() < 6.0, report[-1]  # neither grossly optimistic nor pessimistic
    print("\nNEES over 60 s of flight, 3000 samples:\n  " + "\n  ".join(report))
    assert ekf.rejected.gps_pos == ekf.rejected.gps_vel == ekf.rejected.baro == 0  # nothing wrong was flown


def test_rms_errors_are_bounded(flight: tuple[list[Sample], EkfEstimator]) -> None:
    log, _ = flight
    samples = window(log, 8.0, 68.0)
    ep, ev, ea = (np.array([errors(s)[i] for s in samples]) for i in range(3))
    rms = {name: np.sqrt(np.mean(e**2, axis=0)) for name, e in (("position m", ep), ("velocity m/s", ev),
                                                                ("attitude rad", ea))}
    print("\nRMS error (N E D / about N E D):\n  " + "\n  ".join(f"{k}: {np.round(v, 4)}" for k, v in rms.items()))
    assert np.all(rms["position m"][:2] < 0.25) and rms["position m"][2] < 0.15
    assert np.all(rms["velocity m/s"] < 0.08)
    assert np.all(rms["attitude rad"] < 0.01)
    travelled = sum(np.linalg.norm(b.p_true - a.p_true) for a, b in zip(samples, samples[1:], strict=False))
    assert travelled > 25.0  # a moving trajectory, not a hover


def test_flight_converges_and_stays_healthy(flight: tuple[list[Sample], EkfEstimator]) -> None:
    log, ekf = flight
    assert all(s.healthy and s.flags == ALL_GOOD for s in window(log, 6.0, 68.0))
    assert ekf.reset_counter == 1 and ekf.baro_resets == 0
    gb = np.array(ekf.gyro_bias)
    assert np.linalg.norm(gb) < 0.01


# --- faults -----------------------------------------------------------------------------------------


def test_gps_loss_dead_reckons_reports_and_recovers() -> None:
    log, ekf = fly(40.0, seed=2, events=((20.0, lambda s: s.set_gps_available(False)),
                                         (30.0, lambda s: s.set_gps_available(True))))
    before, early, late, after = (window(log, 15.0, 20.0), window(log, 20.6, 24.9), window(log, 25.2, 30.0),
                                  window(log, 32.0, 40.0))
    assert all(s.healthy and s.gps_lost_s == 0.0 for s in before)
    # dead reckoning: flagged as lost, position still valid until EKF2_NOAID_TOUT's 5 s
    assert all(s.gps_lost_s > 0.5 and s.valid and s.flags & F == F and not s.healthy for s in early)
    assert all(s.flags & ml.ESTIMATOR_PRED_POS_HORIZ_ABS == 0 for s in early)
    assert all(not s.valid and s.flags & F == 0 and s.flags & ml.ESTIMATOR_CONST_POS_MODE for s in late)
    assert all(s.flags & ml.ESTIMATOR_ATTITUDE and s.flags & ml.ESTIMATOR_POS_VERT_ABS for s in early + late)
    assert late[-1].gps_lost_s == pytest.approx(30.0 - 19.9, abs=0.01)  # since the last fix, at 19.9 s
    lost = window(log, 20.0, 30.0)
    horizontal = [float(np.linalg.norm(errors(s)[0][:2])) for s in lost]
    last_p = next(s.P for s in reversed(lost) if s.P is not None)
    reported = math.sqrt(last_p[6, 6] + last_p[7, 7])
    print(f"\nGPS loss, 10 s while manoeuvring: horizontal error {horizontal[-1]:.2f} m at the end (max "
          f"{max(horizontal):.2f} m), reported accuracy {reported:.2f} m")
    assert max(horizontal) < 5.0  # no fly-away: 10 s of a MEMS IMU alone while manoeuvring is metres
    assert horizontal[-1] < 3.0 * reported  # and the filter knows how far off it may be
    assert all(s.healthy and s.flags == ALL_GOOD for s in after)  # recovered within 2 s of the fixes' return
    assert max(float(np.linalg.norm(errors(s)[0])) for s in after) < 0.6
    assert ekf.reset_counter == 1  # fused back, not reset: the gate had widened with P


def test_mag_disturbance_and_baro_step_are_rejected_and_reported() -> None:
    events = ((15.0, lambda s: s.set_mag_disturbance((0.15, 0.0, 0.0))),
              (23.0, lambda s: s.set_mag_disturbance((0.0, 0.0, 0.0))),
              (30.0, lambda s: s.set_baro_offset(5.0)))
    log, ekf = fly(44.0, seed=3, events=events)
    at = {round(s.t, 3): s for s in log}
    mag, after_mag = window(log, 15.5, 23.0), window(log, 25.0, 30.0)
    assert max(s.ratios.mag for s in mag) > 1.0
    assert at[23.0].rejected.mag - at[15.0].rejected.mag >= 15  # about all of the 20 heading updates
    assert all(s.mag_fault for s in window(log, 15.5, 23.0))
    assert not any(s.mag_fault for s in after_mag) and after_mag[-1].fused.mag > at[23.0].fused.mag
    yaw = max(abs(float(errors(s)[2][2])) for s in window(log, 15.0, 30.0))
    assert yaw < 0.02  # heading held by the gyros (and GPS velocity)

    step = window(log, 30.2, 35.0)
    assert max(s.ratios.baro for s in step) > 1.0 and all(s.baro_fault for s in step)
    assert at[35.0].rejected.baro - at[30.0].rejected.baro >= 100
    height = max(abs(float(errors(s)[0][2])) for s in window(log, 30.0, 44.0))
    print(f"\nmag disturbance: max yaw error {yaw:.4f} rad; baro step 5 m: max height error {height:.3f} m, "
          f"baro offset re-estimated {ekf.baro_resets}x to {ekf.baro_offset_m:.2f} m")
    assert height < 0.3
    assert ekf.baro_resets == 1 and 4.6 < ekf.baro_offset_m < 5.4  # the step (and a few cm of drift)
    assert not at[43.996].baro_fault and at[43.996].fused.baro > at[36.0].fused.baro  # fused again


# --- reproducibility and cost -------------------------------------------------------------------


def test_sensors_and_filter_are_bit_reproducible() -> None:
    a, ekf_a = fly(8.0, seed=4)
    b, ekf_b = fly(8.0, seed=4)
    c, _ = fly(8.0, seed=5)
    assert [s.imu for s in a] == [s.imu for s in b]
    assert [s.est for s in a] == [s.est for s in b]
    assert np.array_equal(ekf_a.covariance(), ekf_b.covariance())
    assert [s.est for s in a] != [s.est for s in c]


def test_settling_later_runs_the_same_filter() -> None:
    """The autopilot's split (settle_later: HIL_SENSOR predicts the state, settle() in serve does the
    covariance and the fusion) is the same filter, bit for bit, as the whole period at once, whether
    settle() comes after each period or is left to the next period's messages; in between, the
    control step reads the predicted state (a fusion of that period not yet in it)."""
    batches: list[list[Any]] = []
    fly(12.0, seed=3, batches=batches)  # alignment, the first fix, take-off and legs: every kind of fusion
    af = realistic()
    whole = EkfEstimator(af, {"name": "ekf"})
    split = EkfEstimator(af, {"name": "ekf"})
    lazy = EkfEstimator(af, {"name": "ekf"})
    split.settle_later = lazy.settle_later = True
    held = 0
    for k, batch in enumerate(batches):
        t = k * PERIOD_US * 1e-6
        feed(whole, batch)
        feed(split, batch)
        feed(lazy, batch)
        before = split.filter_estimate(t)
        assert lazy.filter_estimate(t) == before, k  # last period settled by this one's messages, not this one
        split.settle()
        assert split.filter_estimate(t) == whole.filter_estimate(t), k
        held += before != whole.filter_estimate(t)
        if k % 50 == 0:
            assert np.array_equal(split.covariance(), whole.covariance()), k
    # the fusions (GPS 10 Hz x 2, baro 25 Hz, heading 10 Hz, resets) really waited for settle(); on the
    # other periods the control step read the very state the period ends with
    assert 100 < held < len(batches) / 2
    lazy.settle()
    assert lazy.filter_estimate(t) == whole.filter_estimate(t)
    assert np.array_equal(lazy.covariance(), whole.covariance())
    assert whole.status() == split.status() == lazy.status()
