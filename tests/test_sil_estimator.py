"""The ``ekf`` estimator in the loop (EST_TYPE 2), through real processes: the simulator's realistic
sensors (HIL_SENSOR, HIL_GPS with its latency), the autopilot flying on the estimate, a ground
station reading ESTIMATOR_STATUS, ODOMETRY and the relayed truth (TRI_LOCAL_TRUTH).

Every airframe: arming is refused (TEMPORARILY_REJECTED, with the reason) while a freshly selected
EKF aligns, accepted once it is healthy; the vehicle then flies on the estimate, whose error against
the truth is reported and bounded. GPS loss (10 s): announced, a hold on dead reckoning, then the
documented landing once the position estimate is invalid (autopilot/estimator_failsafe.py); no
fly-away; the fix is taken back when it returns and the vehicle is ready to arm again.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gcs_tools.testing import Vehicle
from mavlink_dialect import mavlink as ml

EKF, GROUND_TRUTH = 2, 0  # EST_TYPE
SLICE_POS = (1.0, 1.0, -3.0)  # issue 12's SIL slice: this point at this attitude, on the estimate
SLICE_ATT = (0.2, 0.1, 0.3)


def _switch_to_ekf_and_try_to_arm(v: Vehicle) -> None:
    v.wait(0.5)
    assert v.param_set("EST_TYPE", GROUND_TRUTH) == GROUND_TRUTH  # from another estimator, whatever
    assert v.param_set("EST_TYPE", EKF) == EKF  # the airframe's default: a fresh EKF, not aligned yet
    result = v.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert result == ml.MAV_RESULT_TEMPORARILY_REJECTED, result
    assert not v.armed
    assert any("arming refused: estimator" in s for s in v.gs.statustexts[-3:]), v.gs.statustexts[-3:]


def _airborne_on_the_ekf(v: Vehicle, settle_s: float) -> None:
    v.wait(0.5)
    v.param_set("EST_TYPE", EKF)  # the airframes' default; set all the same, as a user may have changed it
    v.takeoff(3.0)
    v.wait(settle_s)


class Truth:
    """Estimate (LOCAL_POSITION_NED) beside truth (TRI_LOCAL_TRUTH), sampled as they arrive."""

    def __init__(self, v: Vehicle) -> None:
        self.est: list[tuple[float, float, float]] = []
        self.truth: list[tuple[float, float, float]] = []
        self._last_truth: object = None
        self.gs = v.gs

    def sample(self) -> None:
        tr = self.gs.latest.get("TRI_LOCAL_TRUTH")
        p = self.gs.latest.get("LOCAL_POSITION_NED")
        if tr is None or p is None or tr is self._last_truth:
            return
        self._last_truth = tr
        self.truth.append((tr.x, tr.y, tr.z))
        self.est.append((p.x, p.y, p.z))

    def error(self) -> np.ndarray:
        return np.linalg.norm(np.array(self.est) - np.array(self.truth), axis=1)


@pytest.mark.every_airframe()
def test_arming_waits_for_the_ekf_then_the_vehicle_flies_on_it(ground_station: Vehicle) -> None:
    v = ground_station
    _switch_to_ekf_and_try_to_arm(v)
    v.takeoff(3.0)  # arm() waits for SYS_STATUS's pre-arm bit, as a MAVSDK script waits for is_armable
    gs = v.gs
    status, odo = gs.latest.get("ESTIMATOR_STATUS"), gs.latest.get("ODOMETRY")
    assert status is not None and odo is not None
    wanted = ml.ESTIMATOR_ATTITUDE | ml.ESTIMATOR_POS_HORIZ_ABS | ml.ESTIMATOR_POS_VERT_ABS
    assert status.flags & wanted == wanted, status.flags
    assert odo.quality == 100 and odo.frame_id == ml.MAV_FRAME_LOCAL_NED
    truth = Truth(v)
    if v.capabilities.independent_attitude:
        v.goto(SLICE_POS, attitude=SLICE_ATT, tol_m=0.15, tol_rad=0.03)
        worst = [0.0, 0.0]
        stream = gs.offboard_stream(lambda t: (SLICE_POS, SLICE_ATT))
        est_err: list[float] = []

        def each() -> None:
            stream()
            truth.sample()
            p, a = v.position(), v.attitude()
            est_err.append(math.dist(p, SLICE_POS))
            worst[1] = max(worst[1], max(abs(x - y) for x, y in zip(a, SLICE_ATT, strict=True)))

        gs.wait_sim_time(10.0, each)
        e = np.array(est_err)
        print(f"\n{v.airframe}: slice on the estimate: RMS {np.sqrt((e**2).mean()) * 100:.1f} cm, "
              f"max {e.max() * 100:.1f} cm, attitude max {worst[1]:.4f} rad")
        # issue 12's bound for paper 000's vehicle; paper 001's H-infinity loop follows the GPS-driven
        # wander of the estimate less tightly (about 4 cm RMS)
        assert e.max() < (0.05 if v.airframe == "tilt_tri_2dof" else 0.15) and worst[1] < 0.02
    else:  # paper 002's vehicle cannot hover: it circles on the estimate
        gs.wait_sim_time(10.0, truth.sample)
        assert v.mode == "ORBIT"
    err = truth.error()
    print(f"{v.airframe}: estimate vs truth over 10 s: RMS {np.sqrt((err**2).mean()) * 100:.1f} cm, "
          f"max {err.max() * 100:.1f} cm ({len(err)} samples)")
    assert len(err) > 50
    assert np.sqrt((err**2).mean()) < 0.25 and err.max() < 0.6
    v.land()
    assert not v.armed


@pytest.mark.every_airframe()
def test_gps_loss_holds_lands_without_a_fly_away_and_recovers(ground_station: Vehicle) -> None:
    v = ground_station
    gs = v.gs
    _airborne_on_the_ekf(v, settle_s=3.0)
    truth = Truth(v)
    gs.wait_sim_time(0.5, truth.sample)
    start = np.array(truth.truth[-1])
    seen = len(gs.statustexts)
    v.inject_fault("gps_loss")
    t_lost = v.t

    def said(text: str) -> bool:
        return any(text in s for s in gs.statustexts[seen:])

    gs.wait_until(lambda: said("GPS lost: dead reckoning"), 3.0, "the GPS-loss announcement", truth.sample)
    # after the take-off it already holds (AUTO.LOITER) or circles (ORBIT): that mode goes on
    assert said(f"{v.mode} continues") and v.mode in ("AUTO.LOITER", "ORBIT"), (v.mode, gs.statustexts[seen:])
    gs.wait_until(lambda: said("position estimate lost: landing"), 8.0, "the position-loss landing", truth.sample)
    assert 4.0 < v.t - t_lost < 7.0  # the EKF's 5 s of dead reckoning (EKF2_NOAID_TOUT), after the 0.5 s timeout
    gs.wait_until(lambda: v.t - t_lost >= 10.0, 12.0, "10 s of GPS loss", truth.sample)
    v.inject_fault("gps_loss", enable=False)
    gs.wait_until(lambda: said("GPS regained"), 3.0, "GPS to be regained", truth.sample)
    gs.wait_until(lambda: not v.armed, 60.0, "the landing to end", truth.sample)
    drift = np.linalg.norm((np.array(truth.truth) - start)[:, :2], axis=1)
    print(f"\n{v.airframe}: GPS lost 10 s: largest horizontal excursion {drift.max():.2f} m (truth)")
    assert drift.max() < (2.0 if v.capabilities.hover else 3.5)  # a circle of its own radius moves it too
    # recovered: healthy (ready to arm) and back on the truth, within 30 s of the fix's return
    t_back = v.t

    def recovered() -> bool:
        truth.sample()
        return gs.ready_to_arm and truth.error()[-1] < 0.3

    try:
        gs.wait_until(recovered, 30.0, "the estimator to be healthy and on the truth again")
    finally:
        s = gs.latest["ESTIMATOR_STATUS"]
        print(f"recovered {v.t - t_back:.1f} s after landing; flags {s.flags:#06x} ratios vel {s.vel_ratio:.2f} "
              f"pos {s.pos_horiz_ratio:.2f} vert {s.pos_vert_ratio:.2f} mag {s.mag_ratio:.2f}; {gs.statustexts[seen:]}")


CHI2_3_95 = (0.2158, 9.348)  # two-sided 95 % interval of a chi-square with 3 degrees of freedom


def _upper(cov21: list[float], first: int) -> np.ndarray:
    """The 3x3 block at (first, first) of a 6x6 matrix given as its row-major upper triangle."""
    full = np.zeros((6, 6))
    full[np.triu_indices(6)] = cov21
    full = full + np.triu(full, 1).T
    return full[first:first + 3, first:first + 3]


@pytest.mark.every_airframe()
def test_nees_of_a_60_s_sil_flight_from_odometry_and_the_relayed_truth(ground_station: Vehicle) -> None:
    """The filter's consistency through the processes: ODOMETRY (the filter's state and covariances,
    10 Hz) against TRI_LOCAL_TRUTH of the same tick. 600 strongly correlated samples: the fraction
    inside the 95 % interval is reported and asserted at 70 % (tests/test_ekf.py holds 80 % offline)."""
    from autopilot.mathutil import quat_to_euler, wrap_pi
    from gcs_tools.flight import goto

    v = ground_station
    gs = v.gs
    v.wait(0.5)
    v.param_set("EST_TYPE", EKF)
    v.takeoff(3.0)
    pairs: dict[int, tuple[object, object]] = {}

    def each() -> None:
        odo, tr = gs.latest.get("ODOMETRY"), gs.latest.get("TRI_LOCAL_TRUTH")
        if odo is not None and tr is not None and odo.time_usec == tr.time_usec:
            pairs[odo.time_usec] = (odo, tr)

    t0 = v.t
    if v.capabilities.hover:  # a square at 3 m, then a hold: the filter sees accelerations both ways
        for p in ((2.0, 0.0, -3.0), (2.0, 2.0, -3.0), (0.0, 2.0, -3.0), (0.0, 0.0, -3.0)):
            goto(gs, p, None, pos_tol_m=0.3, att_tol_rad=1.0, settle_s=0.5, timeout_s=20.0, each=each)
    gs.wait_until(lambda: v.t - t0 >= 60.0, 70.0, "60 s of flight", each)
    nees: dict[str, list[float]] = {"position": [], "velocity": [], "attitude": []}
    for odo, tr in pairs.values():
        o, t = odo, tr
        ep = np.array((o.x - t.x, o.y - t.y, o.z - t.z))  # type: ignore[attr-defined]
        w, x, y, z = t.q  # type: ignore[attr-defined]
        r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        v_body_true = r.T @ np.array((t.vx, t.vy, t.vz))  # type: ignore[attr-defined]
        ev = np.array((o.vx, o.vy, o.vz)) - v_body_true  # type: ignore[attr-defined]
        est_e, true_e = quat_to_euler(tuple(o.q)), quat_to_euler(tuple(t.q))  # type: ignore[attr-defined]
        ea = np.array([wrap_pi(a - b) for a, b in zip(est_e, true_e, strict=True)])
        nees["position"].append(float(ep @ np.linalg.solve(_upper(o.pose_covariance, 0), ep)))  # type: ignore[attr-defined]
        nees["velocity"].append(float(ev @ np.linalg.solve(_upper(o.velocity_covariance, 0), ev)))  # type: ignore[attr-defined]
        nees["attitude"].append(float(ea @ np.linalg.solve(_upper(o.pose_covariance, 3), ea)))  # type: ignore[attr-defined]
    lo, hi = CHI2_3_95
    report = []
    for name, values in nees.items():
        x = np.array(values)
        inside = float(np.mean((x >= lo) & (x <= hi)))
        report.append((name, inside, float(x.mean())))
    print(f"\n{v.airframe}: NEES over {len(pairs)} ODOMETRY samples: "
          + "; ".join(f"{n} {f:.1%} inside, mean {m:.2f}" for n, f, m in report))
    assert len(pairs) > 500
    for name, inside, _ in report:
        assert inside > 0.7, (name, report)
    v.land()


@pytest.mark.every_airframe()
def test_compass_disturbance_and_baro_step_are_reported_and_flown_through(ground_station: Vehicle) -> None:
    """TRI_SIM_FAULT 6 (0.15 gauss along body x, a third of the earth's field) and 7 (a 5 m step of
    the pressure altitude): each rejected by the EKF, announced, visible in ESTIMATOR_STATUS's test
    ratios, and flown through: the vehicle stays in the air, in its mode, at its height."""
    v = ground_station
    gs = v.gs
    _airborne_on_the_ekf(v, settle_s=2.0)
    mode = v.mode
    truth = Truth(v)
    seen = len(gs.statustexts)
    worst = {"mag": 0.0, "vert": 0.0}

    def each() -> None:
        truth.sample()
        s = gs.latest.get("ESTIMATOR_STATUS")
        if s is not None:
            worst["mag"] = max(worst["mag"], s.mag_ratio)
            worst["vert"] = max(worst["vert"], s.pos_vert_ratio)

    def said(text: str) -> bool:
        return any(text in s for s in gs.statustexts[seen:])

    v.inject_fault("mag_disturbance", index=0, value=0.15)
    gs.wait_until(lambda: said("compass rejected"), 5.0, "the compass rejection", each)
    gs.wait_sim_time(5.0, each)
    v.inject_fault("mag_disturbance", enable=False)
    gs.wait_until(lambda: said("compass fused again"), 10.0, "the compass back", each)
    baro_from = len(truth.truth)
    v.inject_fault("baro_step", value=5.0)
    gs.wait_until(lambda: said("barometer rejected"), 5.0, "the barometer rejection", each)
    gs.wait_sim_time(2.0, each)  # a step of about 3.5 s: under the 5 s after which the offset is re-estimated
    v.inject_fault("baro_step", enable=False)
    gs.wait_until(lambda: said("barometer fused again"), 10.0, "the barometer back", each)
    z = np.array(truth.truth)[baro_from:, 2]  # from the baro step on (the compass phase moves a spinning
    # skew_tri_3in's circle by decimetres: its heading is in its circle's phase)
    print(f"\n{v.airframe}: largest test ratios: heading {worst['mag']:.1f}, vertical {worst['vert']:.1f}; "
          f"true height {-z.max():.2f}..{-z.min():.2f} m; {gs.statustexts[seen:]}")
    assert worst["mag"] > 1.0 and worst["vert"] > 1.0  # rejected, as ESTIMATOR_STATUS reports it
    assert v.armed and v.in_air and v.mode == mode
    assert np.all(np.abs(z - z[0]) < 0.5)  # the 5 m baro step moved the vehicle by less than 0.5 m
    v.land()
