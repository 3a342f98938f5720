"""Estimator ``ekf``: a 16-state error-state Kalman filter on HIL_SENSOR and HIL_GPS.

States: attitude (quaternion, NED-frame rotation error), NED velocity, NED position around home,
gyro bias, accelerometer bias, barometer offset. The math: ekf_core.py; the measurement side
(history, queue, gates, resets): ekf_fusion.py; what it reports: ekf_records.py; parameters:
ekf_tuning.py.

Per HIL_SENSOR (every control period; dt from time_usec, a repeated or older stamp is ignored):
predict with the IMU; accumulate the barometer and magnetometer readings; every
``baro_decimation`` / ``mag_decimation`` periods queue their averaged measurement; then fuse at most
one queued measurement group (two when more than two wait), so no tick carries every update.
In the autopilot (``settle_later``) HIL_SENSOR predicts the nominal state only, which is what the
control step reads; the covariance's prediction and the fusion wait for ``settle()``, which the
autopilot calls once the period's actuators have left: the lockstep simulator does not wait for them.

Measurements and the choices made:

* GPS position and velocity, delayed. A fix sent at t describes t - ``gps_delay_s`` (PX4's
  EKF2_GPS_DELAY convention: HIL_GPS.time_usec is the sending time). A ring of the nominal position
  and velocity of the last periods is kept; the innovation is taken against the estimate *of the
  fix's time*, moved by every correction made since (the ring stores p - sum of corrections), and
  the correction is applied to the current state with the current covariance. This is the
  state-history form of delayed fusion; PX4's EKF2 instead runs the whole filter at the delayed
  horizon and predicts forward with an output observer. Neglected: the error growth over the
  delay in the covariance (sigma_v x 0.12 s, a few cm against a 0.5 m GPS).
* Barometer: pressure altitude = home altitude - p_d + b_b + noise; the offset b_b is a state (a
  random walk) observed through GPS altitude, so a slow baro drift does not become a height error.
* Magnetometer: heading only. Each sample is rotated to NED with the current attitude and averaged;
  the measured declination of that vector is compared with the known one, with the full Jacobian
  (tilt errors leak into the tilt-compensated heading through the vertical field), evaluated at the
  known earth field: taken at the noisy reading, it correlates with the reading's own noise and
  walks the tilt along its unobservable direction (0.035 rad a minute at 50 Hz). No earth or
  body field states: hard iron is not estimated. A field whose strength or inclination is off by
  more than ``mag_field_tolerance`` / ``mag_inclination_tolerance_deg`` is not fused (a
  disturbance along the field would pass the heading gate).
* Zero velocity while the ground-contact switch is closed (TRI_LOCAL_TRUTH.on_ground, read as a
  landing-gear switch; that message's position and velocity are ignored).
* Constant position (CONST_POS_MODE) before the first GPS fix (sigma ``const_pos_noise_m``) and
  after ``noaid_timeout_s`` without horizontal aiding (sigma ``fake_pos_noise_m``), as EKF2 does.

Gating: every scalar innovation y with variance S gets a test ratio |y| / (gate sqrt(S)); a group
(GPS horizontal position, GPS altitude, GPS velocity, baro, heading) is rejected, and counted, when
any of its ratios exceeds 1 (a 1-DoF chi-square test per component). Test ratios and innovations
of the last attempt are kept for ESTIMATOR_STATUS.

Start-up: ``align_s`` of stationary alignment (mean accel -> roll and pitch, tilt-compensated mean
field -> yaw, mean gyro -> gyro bias when at rest; the initial covariance carries the correlation
of the levelled tilt with the accelerometer bias), then filtering; the first usable GPS fix resets
horizontal position and velocity to it (delay-compensated), and the height too unless the
ground-contact switch says the vehicle rests at the height it started at. Until alignment ends,
``estimate`` returns the attitude of the readings so far and the last fix's position. A start in
accelerated flight (e.g. tri-sim --initial-rates) levels on a specific force that is not gravity:
the filter starts with 0.05 rad of tilt and 0.1 rad of heading uncertainty and must converge in
flight; in-flight alignment is not implemented.

GPS loss: no usable fix (fix_type >= 3, eph <= gps_max_eph_m) for ``gps_timeout_s`` sets
``gps_lost_s`` running; the filter dead-reckons on the IMU and the barometer. Horizontal velocity and
position flags stay set for ``noaid_timeout_s`` (PX4's EKF2_NOAID_TOUT), then clear and constant
position fusion starts. When GPS returns the fix is fused with the normal gate, which has widened
by itself as P grew (a Kalman blend, no jump of a whole fix's noise into the estimate); only
``gps_reset_s`` of continuous rejection resets position and velocity to the fix (``reset_counter``
counts resets, the first fix's included).

Baro step: rejected by the gate; the height follows GPS altitude and the IMU; after
``baro_reset_s`` of continuous rejection the offset b_b is re-estimated from the current height,
and baro fusion resumes (counted in ``baro_resets``). Mag disturbance: rejected by the field check
and the heading gate, heading held by the gyros (and by GPS velocity when manoeuvring).

Health: ``valid`` = aligned, attitude converged and horizontal position aided (or dead-reckoned for
less than ``noaid_timeout_s``) and height aided: usable to fly on. ``healthy`` = valid, GPS-aided
for ``settle_s``, no aiding source in a fault (3 rejections in a row, reported for
``health_window_s`` after), accuracies within ``max_*``: good enough to arm (PX4's preflight EKF
checks).

Interface (besides the estimator contract of ground_truth.py, plus on_hil_sensor / on_hil_gps):
``valid``, ``healthy``, ``flags`` (ESTIMATOR_STATUS_FLAGS), ``status()`` (ESTIMATOR_STATUS's
fields), ``odometry()`` (ODOMETRY's), ``test_ratios``, ``innovations``, ``fused`` / ``rejected``
(counts per source), ``gps_lost_s``, ``gps_glitch``, ``mag_fault``, ``mag_field_disturbed``,
``baro_fault``, ``const_pos_mode``, ``reset_counter``, ``baro_resets``, ``pos_horiz_accuracy`` /
``pos_vert_accuracy``, biases, ``covariance()``.

Costs as pure Python (CPython 3.11, the 2-core SIL machine shared with running SIL tests, medians
over a 20 s flight; ``python -m benchmarks.bench_estimator`` measures them as the program runs,
compiled by native/build.py where it is built):
predict (state and covariance) 6.4 us every tick; GPS position group 20 us and velocity group 16 us
(10 Hz each, on different ticks); baro 12.5 us (25 Hz); heading 16 us (10 Hz); on_hil_sensor plus
estimate() per tick: median 12.5 us, mean 19 us.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from airframes import Airframe
from autopilot.estimation.ekf_core import BA, TH, ErrorStateKF, heading_jacobian, rotation
from autopilot.estimation.ekf_fusion import (
    JOB_BARO,
    JOB_CONST_POS,
    JOB_GPS_POS,
    JOB_GPS_RESET,
    JOB_GPS_VEL,
    JOB_MAG,
    JOB_ZUPT,
    Fusion,
)
from autopilot.estimation.ekf_records import (
    AIDING,
    BARO,
    GPS_ALT,
    GPS_POS,
    GPS_VEL,
    MAG,
    EstimatorStatus,
    Innovations,
    Odometry,
    SourceCounts,
    TestRatios,
    odometry_covariances,
)
from autopilot.estimation.ekf_tuning import EkfTuning
from autopilot.mathutil import euler_to_quat, quat_to_euler, wrap_pi
from autopilot.registry import ESTIMATORS
from autopilot.types import Vec3, VehicleState
from mavlink_dialect import mavlink as ml

EARTH_RADIUS_M = 6378137.0
SYMMETRISE_EVERY = 100  # periods
SUPERVISE_EVERY = 25  # periods: constant-position fusion at 10 Hz
UNKNOWN = 65535  # HIL_GPS eph / epv


class EkfEstimator:
    type_id: ClassVar[int] = 2  # EST_TYPE (PX4's SYS_MC_EST_GROUP numbers EKF2 2)

    def __init__(self, airframe: Airframe, config: dict[str, Any], seed: int = 0,
                 home_lat_lon: tuple[float, ...] = (47.397742, 8.545594), home_alt_m: float = 0.0) -> None:
        """``home_lat_lon`` (deg) may carry the home altitude (m AMSL) as a third element."""
        self.settle_later = False  # True: on_hil_sensor predicts the state only, the rest waits for settle()
        self._unsettled = False
        tn = EkfTuning.from_airframe(airframe, config)
        self.tuning = tn
        self._lat0, self._lon0 = float(home_lat_lon[0]), float(home_lat_lon[1])
        self._alt0 = float(home_lat_lon[2]) if len(home_lat_lon) > 2 else float(home_alt_m)
        self._m_per_deg_n = math.radians(1.0) * EARTH_RADIUS_M
        self._m_per_deg_e = self._m_per_deg_n * math.cos(math.radians(self._lat0))
        self._g = airframe.vehicle.gravity_mps2
        self._p_start = (0.0, 0.0, -airframe.vehicle.gear_height_m)
        self._period_us = round(1e6 / airframe.autopilot.loop_rate_hz)
        self._delay_us = round(tn.gps_delay_s * 1e6)
        self._n_rotors = len(airframe.rotors)
        self._rotor_speed: tuple[float, ...] = (0.0,) * self._n_rotors

        q_density = ([tn.gyro_noise_rad_s_rthz**2] * 3 + [tn.accel_noise_mps2_rthz**2] * 3 + [0.0] * 3
                     + [tn.gyro_bias_walk_rad_s2_rthz**2] * 3 + [tn.accel_bias_walk_mps3_rthz**2] * 3
                     + [tn.baro_drift_m_rts**2])
        self._kf = ErrorStateKF(self._g, tuple(q_density))
        self._fusion = Fusion(self._kf, tn, self._alt0, self._period_us)

        self._t_us: int | None = None
        self._t0_us: int | None = None
        self._tick = 0
        self._aligned = False
        self._align_sum = [0.0] * 10  # accel 3, gyro 3, mag 3, baro
        self._align_gyro_sq = 0.0
        self._align_n = self._align_mag_n = self._align_baro_n = 0
        self._prev_gyro: Vec3 = (0.0, 0.0, 0.0)
        self._prev_accel: Vec3 = (0.0, 0.0, -self._g)
        self._omega: Vec3 = (0.0, 0.0, 0.0)
        self._on_ground = False
        self._baro_acc = 0.0
        self._baro_n = 0
        self._mag_acc = [0.0, 0.0, 0.0]
        self._mag_n = 0
        self._last_fix_us: int | None = None  # the last usable fix received
        self._coarse_pv: tuple[Vec3, Vec3] = (self._p_start, (0.0, 0.0, 0.0))  # before alignment: last fix
        self.bad_messages = 0
        self._out_offset = [0.0] * 6  # output minus filter, velocity then position (decays by output_tau_s)
        self._out_seen = [0.0] * 6  # the filter's accumulated corrections when the output last looked
        self._out_t: float | None = None
        self._rev = 0  # counts the inputs that may change the filter: valid is worked out once per change
        self._valid_rev = -1
        self._valid_memo = False

    # --- messages ---------------------------------------------------------------------------

    def on_hil_state_quaternion(self, msg: Any) -> None:
        """Truth: not used."""

    def on_local_truth(self, msg: Any) -> None:
        """Only its on_ground flag, read as a landing-gear contact switch."""
        self._on_ground = bool(msg.on_ground)

    def on_actuator_state(self, msg: Any) -> None:
        speeds = tuple(float(w) for w in msg.rotor_speed[: self._n_rotors])
        if all(math.isfinite(w) for w in speeds):
            self._rotor_speed = speeds

    def on_hil_sensor(self, msg: Any) -> None:
        """One control period: predict, accumulate baro and mag, queue what is due, fuse one group."""
        self._rev += 1
        t_us = int(msg.time_usec)
        last = self._t_us
        if last is not None and t_us <= last:
            return  # the same tick again (a resent HIL_SENSOR) or a stale one
        self.settle()  # the previous period's, if serve() has not run
        gx, gy, gz = float(msg.xgyro), float(msg.ygyro), float(msg.zgyro)
        ax, ay, az = float(msg.xacc), float(msg.yacc), float(msg.zacc)
        if not (math.isfinite(gx + gy + gz + ax + ay + az) and abs(gx) + abs(gy) + abs(gz) < 1e3):
            self.bad_messages += 1
            return
        self._t_us = t_us
        fu = self._fusion
        fu.t_us = t_us
        fu.on_ground = self._on_ground
        mx, my, mz = float(msg.xmag), float(msg.ymag), float(msg.zmag)
        baro = float(msg.pressure_alt)
        mag_ok = math.isfinite(mx + my + mz)
        baro_ok = math.isfinite(baro)
        if baro_ok:
            fu.last_baro = baro
        if not self._aligned:
            self._accumulate_alignment(t_us, (ax, ay, az), (gx, gy, gz), (mx, my, mz) if mag_ok else None,
                                       baro if baro_ok else None)
            self._prev_gyro, self._prev_accel = (gx, gy, gz), (ax, ay, az)
            return
        kf = self._kf
        dt = min((t_us - last) * 1e-6, 0.1) if last is not None else self._period_us * 1e-6
        pg, pa = self._prev_gyro, self._prev_accel
        kf.predict_state(0.5 * (pg[0] + gx) - kf.bgx, 0.5 * (pg[1] + gy) - kf.bgy, 0.5 * (pg[2] + gz) - kf.bgz,
                         0.5 * (pa[0] + ax) - kf.bax, 0.5 * (pa[1] + ay) - kf.bay, 0.5 * (pa[2] + az) - kf.baz, dt)
        self._prev_gyro, self._prev_accel = (gx, gy, gz), (ax, ay, az)
        self._omega = (gx - kf.bgx, gy - kf.bgy, gz - kf.bgz)
        tick = self._tick = self._tick + 1
        fu.record(t_us)

        tn, c, jobs = self.tuning, kf.corrections, fu.jobs
        if baro_ok:
            self._baro_acc += baro - (self._alt0 - kf.pd + kf.bb)
            self._baro_n += 1
        if mag_ok:
            r, acc = kf.R, self._mag_acc
            acc[0] += r[0] * mx + r[1] * my + r[2] * mz
            acc[1] += r[3] * mx + r[4] * my + r[5] * mz
            acc[2] += r[6] * mx + r[7] * my + r[8] * mz
            self._mag_n += 1
        # phases keep the decimated groups off the GPS's ticks
        if tick % tn.baro_decimation == 3 % tn.baro_decimation and self._baro_n:
            jobs.append((JOB_BARO, (self._baro_acc / self._baro_n, self._baro_n, c[8], c[15])))
            self._baro_acc, self._baro_n = 0.0, 0
        if tick % tn.mag_decimation == 12 % tn.mag_decimation and self._mag_n:
            n, acc = self._mag_n, self._mag_acc
            jobs.append((JOB_MAG, (acc[0] / n, acc[1] / n, acc[2] / n, n, c[0], c[1], c[2])))
            self._mag_acc, self._mag_n = [0.0, 0.0, 0.0], 0
        if self._on_ground and tick % tn.zupt_decimation == 7 % tn.zupt_decimation:
            jobs.append((JOB_ZUPT, ()))
        self._unsettled = True
        if not self.settle_later:
            self.settle()

    def settle(self) -> None:
        """The rest of the last HIL_SENSOR's period, which its control step does not read: the
        covariance's prediction, aiding supervision, the fusion of one queued group, symmetrising.
        With ``settle_later`` the autopilot calls it after the period's actuators have left (serve),
        so a correction reaches the controllers one period after its measurement (4 ms; PX4's EKF2
        fuses on a horizon 100+ ms behind and blends the corrections into its output over
        EKF2_TAU_POS): the filter's own sequence is the same either way. Called again before the next
        period's input, whoever forgets it."""
        if not self._unsettled:
            return
        self._unsettled = False
        self._rev += 1
        kf, fu, tick = self._kf, self._fusion, self._tick
        kf.propagate_covariance()
        if tick % SUPERVISE_EVERY == 17:
            self._supervise_aiding(fu.t_us)
        jobs = fu.jobs
        if jobs:
            fu.run_one()
            if len(jobs) > 2:
                fu.run_one()
        if tick % SYMMETRISE_EVERY == 0:
            kf.symmetrise()

    def on_hil_gps(self, msg: Any) -> None:
        """Queue a usable fix (3D, accuracy within gps_max_eph_m / gps_max_epv_m) for fusion."""
        self._rev += 1
        self.settle()  # after the previous period's fusion, as without settle_later
        tn = self.tuning
        eph, epv = int(msg.eph), int(msg.epv)
        usable = (int(msg.fix_type) >= 3 and eph < UNKNOWN and eph * 0.01 <= tn.gps_max_eph_m
                  and (epv >= UNKNOWN or epv * 0.01 <= tn.gps_max_epv_m))
        n = (msg.lat * 1e-7 - self._lat0) * self._m_per_deg_n
        e = (msg.lon * 1e-7 - self._lon0) * self._m_per_deg_e
        d = self._alt0 - msg.alt * 1e-3
        vn, ve, vd = msg.vn * 0.01, msg.ve * 0.01, msg.vd * 0.01
        if not (usable and math.isfinite(n + e + d + vn + ve + vd)):
            return
        t_us = int(msg.time_usec)
        self._last_fix_us = t_us
        if not self._aligned:
            self._coarse_pv = ((n, e, d), (vn, ve, vd))
            return
        r_h = max(tn.gps_pos_noise_m, eph * 0.01) ** 2
        r_v = max(tn.gps_alt_noise_m, epv * 0.01 if epv < UNKNOWN else 0.0) ** 2
        fix = (t_us - self._delay_us, n, e, d, vn, ve, vd, r_h, r_v, tn.gps_vel_noise_mps**2,
               tn.gps_vel_down_noise_mps**2)
        jobs = self._fusion.jobs
        if self._fusion.gates.last_of(GPS_POS, GPS_VEL) is None:
            # only the first fix resets; after an outage the fix is fused (P, and the gate, have grown)
            jobs.append((JOB_GPS_RESET, fix))
        else:
            jobs.append((JOB_GPS_POS, fix))
            jobs.append((JOB_GPS_VEL, fix))

    # --- output -----------------------------------------------------------------------------

    def estimate(self, t: float) -> VehicleState:
        """What the controllers fly on: the filter's state with its velocity and position corrections
        passed through the output lag (``output_tau_s``), so a 10 Hz GPS correction is no step in the
        controllers' input (PX4's output predictor does the same for EKF2)."""
        s = self.filter_estimate(t)
        if not self._aligned or self.tuning.output_tau_s <= 0.0:
            return s
        kf, off, seen = self._kf, self._out_offset, self._out_seen
        c = kf.corrections
        if self._out_t is None:  # the first aligned look: the output starts on the filter
            seen[:] = c[3:9]
        dt = t - self._out_t if self._out_t is not None else 0.0
        self._out_t = t
        decay = math.exp(-dt / self.tuning.output_tau_s) if dt > 0.0 else 1.0
        for i in range(6):  # velocity 3..5, position 6..8 of the error state
            ci = c[3 + i]
            off[i] = (off[i] + ci - seen[i]) * decay
            seen[i] = ci
        # the output position is p - off_p with off_p decaying: its derivative is v + off_p / tau, and
        # that is the velocity reported with it. A controller whose position and velocity disagree
        # (the position moved by GPS corrections the velocity never saw) settles off its target by
        # Kd / Kp times the mean correction rate: 3 cm at a 0.5 m GPS, before this term
        rate = 1.0 / self.tuning.output_tau_s if self.tuning.output_velocity_consistent else 0.0
        vel = (kf.vn - off[0] + off[3] * rate, kf.ve - off[1] + off[4] * rate, kf.vd - off[2] + off[5] * rate)
        pos = (kf.pn - off[3], kf.pe - off[4], kf.pd - off[5])
        return s._replace(pos_ned=pos, vel_ned=vel)

    def filter_estimate(self, t: float) -> VehicleState:
        """The filter's own state, the one its covariance describes (ODOMETRY, consistency tests)."""
        kf = self._kf
        if not self._aligned:  # the readings so far: a start in the air is not flown blind
            q = self._coarse_attitude()
            p, v = self._coarse_pv
            return VehicleState(t, p, v, q, quat_to_euler(q), self._prev_gyro, self._on_ground, self._rotor_speed)
        q = (kf.qw, kf.qx, kf.qy, kf.qz)
        return VehicleState(t, (kf.pn, kf.pe, kf.pd), (kf.vn, kf.ve, kf.vd), q, quat_to_euler(q), self._omega,
                            self._on_ground, self._rotor_speed)

    # --- start-up ---------------------------------------------------------------------------

    def _accumulate_alignment(self, t_us: int, accel: Vec3, gyro: Vec3, mag: Vec3 | None, baro: float | None) -> None:
        if self._t0_us is None:
            self._t0_us = t_us
        s = self._align_sum
        for k in range(3):
            s[k] += accel[k]
            s[3 + k] += gyro[k]
        self._align_gyro_sq += gyro[0] ** 2 + gyro[1] ** 2 + gyro[2] ** 2
        if mag is not None:
            for k in range(3):
                s[6 + k] += mag[k]
            self._align_mag_n += 1
        if baro is not None:
            s[9] += baro
            self._align_baro_n += 1
        self._align_n += 1
        if t_us - self._t0_us >= self.tuning.align_s * 1e6 and self._align_n >= 10:
            self._align()

    def _coarse_attitude(self) -> tuple[float, float, float, float]:
        """Before alignment completes: the attitude of the readings so far (identity before any)."""
        n = self._align_n
        if n == 0:
            return (1.0, 0.0, 0.0, 0.0)
        s, nm = self._align_sum, max(self._align_mag_n, 1)
        return euler_to_quat(*self._level_from((s[0] / n, s[1] / n, s[2] / n), (s[6] / nm, s[7] / nm, s[8] / nm)))

    def _level_from(self, f: Vec3, m: Vec3) -> Vec3:
        """Roll, pitch from a mean specific force at rest; yaw from the tilt-compensated field."""
        roll = math.atan2(-f[1], -f[2])
        pitch = math.atan2(f[0], math.hypot(f[1], f[2]))
        r = rotation(*euler_to_quat(roll, pitch, 0.0))
        mx = r[0] * m[0] + r[1] * m[1] + r[2] * m[2]
        my = r[3] * m[0] + r[4] * m[1] + r[5] * m[2]
        yaw = wrap_pi(self._fusion.decl - math.atan2(my, mx)) if mx or my else 0.0
        return roll, pitch, yaw

    def _align(self) -> None:
        """End of the stationary alignment: initial state and covariance."""
        tn, kf, n = self.tuning, self._kf, self._align_n
        s = self._align_sum
        f = (s[0] / n, s[1] / n, s[2] / n)
        w = (s[3] / n, s[4] / n, s[5] / n)
        nm = max(self._align_mag_n, 1)
        roll, pitch, yaw = self._level_from(f, (s[6] / nm, s[7] / nm, s[8] / nm))
        kf.set_attitude(*euler_to_quat(roll, pitch, yaw))
        gyro_var = max(self._align_gyro_sq / n - (w[0] ** 2 + w[1] ** 2 + w[2] ** 2), 0.0) / 3.0
        rate = 1e6 / self._period_us
        gyro_sample_sd = tn.gyro_noise_rad_s_rthz * math.sqrt(rate)
        at_rest = (abs(math.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2) - self._g) < 0.3
                   and math.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2) < 0.05
                   and gyro_var < (5.0 * gyro_sample_sd) ** 2 + 1e-8)
        if at_rest:  # the mean rate at rest is the gyro bias (the earth's rate, 7e-5 rad/s, neglected)
            kf.bgx, kf.bgy, kf.bgz = w
            bg_sd = max(math.hypot(gyro_sample_sd / math.sqrt(n),
                                   tn.gyro_bias_walk_rad_s2_rthz * math.sqrt(tn.align_s)), 1e-5)
        else:
            bg_sd = tn.gyro_bias_rad_s
        vel_sd = 0.1 if (at_rest or self._on_ground) else 1.0
        pos_v_sd = 0.1 if self._on_ground else 1.0
        # a start in the air: from the last fix (reset properly by the next one); on the ground: at rest
        (kf.pn, kf.pe, pd), (kf.vn, kf.ve, kf.vd) = self._coarse_pv
        kf.pd = self._p_start[2] if self._on_ground else pd
        if at_rest or self._on_ground:
            kf.vn = kf.ve = kf.vd = 0.0
        baro = s[9] / self._align_baro_n if self._align_baro_n else self._fusion.last_baro
        kf.bb = baro - (self._alt0 - kf.pd) if math.isfinite(baro) else 0.0
        bb_sd = math.hypot(pos_v_sd, tn.baro_noise_m / math.sqrt(max(self._align_baro_n, 1)))
        ba = tn.accel_bias_mps2
        kf.set_covariance_diag((0.05, 0.05, 0.1, vel_sd, vel_sd, vel_sd, 1.0, 1.0, pos_v_sd,
                                bg_sd, bg_sd, bg_sd, ba, ba, ba, bb_sd))
        if at_rest:
            self._attitude_prior(n, nm, (s[6] / nm, s[7] / nm, s[8] / nm))
        self._aligned = True
        self._fusion.const_pos = (kf.pn, kf.pe)
        self._fusion.const_pos_sd = tn.const_pos_noise_m
        self._omega = (w[0] - kf.bgx, w[1] - kf.bgy, w[2] - kf.bgz)

    def _attitude_prior(self, n: int, nm: int, m_body: Vec3) -> None:
        """The attitude block of P0 after a levelling at rest, with its correlations.

        The levelled attitude absorbs the accelerometer bias: with the NED-frame error,
        dtheta_x = (R b_a)_y / g and dtheta_y = -(R b_a)_x / g; the heading then absorbs that tilt
        error through the vertical field (dtheta_z = -(h_x dtheta_x + h_y dtheta_y), the heading
        Jacobian). So dtheta = J b_a + noise: P_theta = J S J^T + N, P_theta,ba = J S. Left
        independent, tilt and bias would look separately known once GPS velocity pins their sum,
        and the filter would be over-confident about both until it manoeuvres."""
        tn, kf, g = self.tuning, self._kf, self._g
        r = np.array(kf.R).reshape(3, 3)
        hx, hy = heading_jacobian(*(r @ np.array(m_body)))
        j = np.zeros((3, 3))
        j[0], j[1] = r[1] / g, -r[0] / g
        j[2] = -(hx * j[0] + hy * j[1])
        bias_var = np.eye(3) * tn.accel_bias_mps2**2
        rate = 1e6 / self._period_us
        tilt_noise = max(tn.accel_noise_mps2_rthz * math.sqrt(rate) / (g * math.sqrt(n)), 1e-3)
        b_h = max(tn.mag_field_gauss * math.cos(self._fusion.incl), 1e-3)
        yaw_noise = max(math.hypot(tn.mag_noise_gauss / (b_h * math.sqrt(nm)), math.hypot(hx, hy) * tilt_noise), 5e-3)
        P = kf.P
        P[TH:TH + 3, TH:TH + 3] = j @ bias_var @ j.T + np.diag((tilt_noise**2, tilt_noise**2, yaw_noise**2))
        P[TH:TH + 3, BA:BA + 3] = j @ bias_var
        P[BA:BA + 3, TH:TH + 3] = (j @ bias_var).T

    def _supervise_aiding(self, t_us: int) -> None:
        """Constant-position fusion while no GPS aids: before the first fix, after noaid_timeout_s."""
        fu, kf = self._fusion, self._kf
        aided = fu.gates.last_of(GPS_POS, GPS_VEL)
        if aided is None:
            fu.jobs.append((JOB_CONST_POS, ()))
        elif t_us - aided > self.tuning.noaid_timeout_s * 1e6:
            if fu.const_pos is None:
                fu.const_pos = (kf.pn, kf.pe)
                fu.const_pos_sd = self.tuning.fake_pos_noise_m
            fu.jobs.append((JOB_CONST_POS, ()))
        else:
            fu.const_pos = None

    # --- status -----------------------------------------------------------------------------

    def _age_s(self, t_us: int | None) -> float:
        if t_us is None or self._t_us is None:
            return math.inf
        return (self._t_us - t_us) * 1e-6

    @property
    def aligned(self) -> bool:
        return self._aligned

    @property
    def gps_lost_s(self) -> float:
        """Seconds without a usable fix, once longer than gps_timeout_s (counted from the first
        message if there was never one); 0 while fixes come."""
        if self._t_us is None:
            return 0.0
        age = self._age_s(self._last_fix_us if self._last_fix_us is not None else self._t0_us)
        return age if age > self.tuning.gps_timeout_s else 0.0

    @property
    def attitude_valid(self) -> bool:
        if not self._aligned:
            return False
        P, tn = self._kf.P, self.tuning
        return (math.sqrt(float(P[0, 0] + P[1, 1])) < tn.max_tilt_sd_rad
                and math.sqrt(float(P[2, 2])) < tn.max_yaw_sd_rad)

    @property
    def position_valid(self) -> bool:
        """Horizontal position and velocity aided, or dead-reckoned for less than noaid_timeout_s."""
        aided = self._fusion.gates.last_of(GPS_POS, GPS_VEL)
        return self._aligned and self._age_s(aided) <= self.tuning.noaid_timeout_s

    @property
    def height_valid(self) -> bool:
        aided = self._fusion.gates.last_of(BARO, GPS_ALT)
        return self._aligned and self._age_s(aided) <= self.tuning.noaid_timeout_s

    @property
    def const_pos_mode(self) -> bool:
        return self._aligned and self._fusion.const_pos is not None

    @property
    def gps_glitch(self) -> bool:
        """The last fix's position or velocity was refused by its gate (while fixes come)."""
        return self._fusion.gps_glitch and self.gps_lost_s == 0.0

    def _in_fault(self, src: int) -> bool:
        return self._t_us is not None and self._fusion.gates.in_fault(src, self._t_us)

    @property
    def mag_fault(self) -> bool:
        """The heading is refused (gate or disturbed field) three times in a row, now or within
        health_window_s: a lone outlier of the 3-sigma gate is no fault."""
        return self._in_fault(MAG)

    @property
    def mag_field_disturbed(self) -> bool:
        return self._age_s(self._fusion.mag_disturbed_us) <= self.tuning.health_window_s

    @property
    def baro_fault(self) -> bool:
        """The baro is refused three times in a row, now or within health_window_s."""
        return self._in_fault(BARO)

    @property
    def flags(self) -> int:
        """ESTIMATOR_STATUS_FLAGS: attitude; velocity and position horizontal (rel and abs: GPS)
        while aided or briefly dead-reckoned; vertical while baro or GPS altitude aids; predicted
        horizontal position (rel, abs) while usable fixes come; CONST_POS_MODE; GPS_GLITCH. Never
        POS_VERT_AGL (no range finder) or ACCEL_ERROR."""
        f = 0
        if self.attitude_valid:
            f |= ml.ESTIMATOR_ATTITUDE
            if self.position_valid:
                f |= ml.ESTIMATOR_VELOCITY_HORIZ | ml.ESTIMATOR_POS_HORIZ_REL | ml.ESTIMATOR_POS_HORIZ_ABS
            if self.height_valid:
                f |= ml.ESTIMATOR_VELOCITY_VERT | ml.ESTIMATOR_POS_VERT_ABS
            if self._last_fix_us is not None and self.gps_lost_s == 0.0:
                f |= ml.ESTIMATOR_PRED_POS_HORIZ_REL | ml.ESTIMATOR_PRED_POS_HORIZ_ABS
        if self.const_pos_mode:
            f |= ml.ESTIMATOR_CONST_POS_MODE
        if self.gps_glitch:
            f |= ml.ESTIMATOR_GPS_GLITCH
        return f

    @property
    def valid(self) -> bool:
        """Usable to fly on: attitude converged, horizontal position and height aided (or dead-reckoned
        for less than noaid_timeout_s). Worked out once per input (the loop, its failsafes and telemetry
        ask it several times a period); a tuning parameter changed takes effect with the next input."""
        if self._valid_rev != self._rev:
            self._valid_rev = self._rev
            self._valid_memo = self.attitude_valid and self.position_valid and self.height_valid
        return self._valid_memo

    @property
    def healthy(self) -> bool:
        """Good enough to arm: valid, GPS-aided for settle_s, no aiding source in a fault (three
        rejections in a row, now or within health_window_s), no GPS glitch, accuracies within
        max_pos_sd_m / max_vel_sd_mps."""
        fu, tn = self._fusion, self.tuning
        if not self.valid or fu.first_gps_aided_us is None or self.const_pos_mode or self.gps_glitch:
            return False
        if self._age_s(fu.first_gps_aided_us) < tn.settle_s or self.gps_lost_s > 0.0:
            return False
        if any(self._in_fault(s) for s in AIDING):
            return False
        P = self._kf.P
        return (math.sqrt(float(P[6, 6] + P[7, 7])) < tn.max_pos_sd_m
                and math.sqrt(float(P[3, 3] + P[4, 4])) < tn.max_vel_sd_mps)

    @property
    def unhealthy_reason(self) -> str:
        """Why ``healthy`` is False, as PX4's preflight check words it ("" when healthy)."""
        if self.healthy:
            return ""
        fu, tn = self._fusion, self.tuning
        if not self._aligned:
            return "estimator aligning (keep the vehicle still)"
        if fu.first_gps_aided_us is None or self.gps_lost_s > 0.0 or self.const_pos_mode:
            return "no usable GPS fix"
        if self._age_s(fu.first_gps_aided_us) < tn.settle_s:
            return "estimator settling on GPS"
        if self.gps_glitch or any(self._in_fault(s) for s in AIDING):
            return "estimator rejecting a sensor (GPS, baro or compass inconsistent)"
        return "estimator accuracy too low"

    @property
    def test_ratios(self) -> TestRatios:
        r = self._fusion.gates.ratio
        return TestRatios(r[GPS_VEL], r[GPS_POS], max(r[BARO], r[GPS_ALT]), r[MAG], r[BARO], r[GPS_ALT])

    @property
    def innovations(self) -> Innovations:
        i, v = self._fusion.innov, self._fusion.innov_var
        return Innovations((i[0], i[1], i[2]), (i[3], i[4], i[5]), i[6], i[7],
                           (v[0], v[1], v[2]), (v[3], v[4], v[5]), v[6], v[7])

    @property
    def fused(self) -> SourceCounts:
        return SourceCounts(*self._fusion.gates.fused)

    @property
    def rejected(self) -> SourceCounts:
        return SourceCounts(*self._fusion.gates.rejected)

    @property
    def reset_counter(self) -> int:
        """Position / velocity resets to GPS, the first fix's included (ODOMETRY.reset_counter)."""
        return self._fusion.reset_counter

    @property
    def baro_resets(self) -> int:
        return self._fusion.baro_resets

    @property
    def pos_horiz_accuracy(self) -> float:
        P = self._kf.P
        return math.sqrt(float(P[6, 6] + P[7, 7]))

    @property
    def pos_vert_accuracy(self) -> float:
        return math.sqrt(float(self._kf.P[8, 8]))

    def status(self) -> EstimatorStatus:
        r = self.test_ratios
        return EstimatorStatus(self.flags, r.vel, r.pos_horiz, r.pos_vert, r.mag, 0.0, 0.0,
                               self.pos_horiz_accuracy, self.pos_vert_accuracy)

    @property
    def gyro_bias(self) -> Vec3:
        kf = self._kf
        return (kf.bgx, kf.bgy, kf.bgz)

    @property
    def accel_bias(self) -> Vec3:
        kf = self._kf
        return (kf.bax, kf.bay, kf.baz)

    @property
    def baro_offset_m(self) -> float:
        return self._kf.bb

    def covariance(self) -> Any:
        """A copy of the 16x16 error covariance (numpy), states [dtheta (NED), dv, dp, db_g, db_a, db_b]."""
        return self._kf.P.copy()

    def odometry(self) -> Odometry:
        """ODOMETRY (telemetry rate, not per tick: numpy, about 60 us)."""
        kf = self._kf
        q = (kf.qw, kf.qx, kf.qy, kf.qz)
        roll, pitch, _ = quat_to_euler(q)
        rate_var = self.tuning.gyro_noise_rad_s_rthz**2 * 1e6 / self._period_us
        pose, twist = odometry_covariances(kf.P, kf.R, roll, pitch, rate_var)
        r = kf.R
        vb = (r[0] * kf.vn + r[3] * kf.ve + r[6] * kf.vd, r[1] * kf.vn + r[4] * kf.ve + r[7] * kf.vd,
              r[2] * kf.vn + r[5] * kf.ve + r[8] * kf.vd)
        quality = 100 if self.healthy else 50 if self.valid else 0
        return Odometry(kf.pn, kf.pe, kf.pd, q, *vb, *self._omega, pose, twist, self.reset_counter,
                        ml.MAV_ESTIMATOR_TYPE_AUTOPILOT, quality)


ESTIMATORS.register("ekf")(EkfEstimator)
