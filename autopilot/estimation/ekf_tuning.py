"""The EKF's parameters: its sensor noise model, gates, timeouts and health thresholds.

Every key of the airframe's ``autopilot.estimator`` section overrides one field. A key left out
takes its default from the airframe's sensor model, as PX4's EKF2 parameters are tuned to the
sensors it flies with (the noise densities of the datasheets, not the seeded realisations):

* with ``simulation.sensors``: its values (or airframes.schema.SensorSpec's datasheet defaults);
* without it (the white-noise ``sensor_noise`` model): the per-sample standard deviations turned
  into densities at the control rate, no bias and no GPS latency; floors keep every variance
  positive (a key missing there means a perfect sensor, which no filter should believe).

One deliberate mismatch: the bias random walks are tuned at ``BIAS_WALK_MARGIN`` (2) times the
sensor model's. It covers what the filter does not model (the strapdown's first-order
discretisation, trapezoidal samples of forces that change within a period): on the 60 s paper-000
flight the attitude NEES mean was 3.7-4.7 for two seeds at 1x and 2.5-3.0 at 2x (3 is consistent),
at no cost in accuracy.

Gates are in standard deviations of the innovation (PX4's EKF2_*_GATE): a scalar innovation y
with variance S is rejected when y^2 > gate^2 S, the chi-square test of one degree of freedom
(5 sigma: p = 6e-7; 3 sigma: 0.27 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

from airframes import Airframe
from airframes.schema import SensorSpec

# the simulator's earth field at PX4's default home (WMM, rounded): 0.2139, 0.0093, 0.4296 gauss NED
DEFAULT_DECLINATION_DEG = math.degrees(math.atan2(0.0093, 0.2139))
DEFAULT_INCLINATION_DEG = math.degrees(math.atan2(0.4296, math.hypot(0.2139, 0.0093)))
DEFAULT_FIELD_GAUSS = math.sqrt(0.2139**2 + 0.0093**2 + 0.4296**2)
BIAS_WALK_MARGIN = 2.0
# the stage's name and the ground-truth estimator's keys may share the section (EST_TYPE switches)
OTHER_ESTIMATORS_KEYS = frozenset({"name", "position_noise_m", "attitude_noise_rad"})


@dataclass(frozen=True)
class EkfTuning:
    # sensor noise model (densities per sqrt(Hz), as airframes.schema.SensorSpec)
    gyro_noise_rad_s_rthz: float
    gyro_bias_walk_rad_s2_rthz: float
    gyro_bias_rad_s: float  # prior 1 sigma of the turn-on bias
    accel_noise_mps2_rthz: float
    accel_bias_walk_mps3_rthz: float
    accel_bias_mps2: float
    mag_noise_gauss: float
    baro_noise_m: float
    baro_drift_m_rts: float
    gps_pos_noise_m: float
    gps_alt_noise_m: float
    gps_vel_noise_mps: float
    gps_vel_down_noise_mps: float
    gps_delay_s: float  # HIL_GPS.time_usec is when the fix is sent; it describes this long before
    # earth field at home
    mag_declination_deg: float = DEFAULT_DECLINATION_DEG
    mag_inclination_deg: float = DEFAULT_INCLINATION_DEG
    mag_field_gauss: float = DEFAULT_FIELD_GAUSS
    mag_field_tolerance: float = 0.15  # relative strength error beyond which the field is "disturbed"
    mag_inclination_tolerance_deg: float = 10.0
    # gates (sigma)
    gps_pos_gate: float = 5.0
    gps_vel_gate: float = 5.0
    baro_gate: float = 5.0
    mag_gate: float = 3.0
    # fusion rates: measurements averaged over this many control periods, fused once (at 250 Hz:
    # baro 25 Hz, heading 10 Hz, zero velocity 25 Hz); their phases keep them off the GPS's ticks
    baro_decimation: int = 10
    mag_decimation: int = 25
    zupt_decimation: int = 10
    zupt_noise_mps: float = 0.03  # zero-velocity updates while the ground-contact switch is closed
    # start-up and aiding
    align_s: float = 1.0  # stationary alignment: accel -> tilt, mag -> heading, gyro mean -> bias
    settle_s: float = 3.0  # GPS-aided time before ``healthy``
    gps_timeout_s: float = 0.5  # no usable fix this long: GPS lost
    noaid_timeout_s: float = 5.0  # inertial dead reckoning this long: horizontal position invalid (EKF2_NOAID_TOUT)
    gps_reset_s: float = 2.0  # GPS rejected this long (while it was aiding): reset to it
    mag_reset_s: float = 3.0  # undisturbed compass rejected this long: reset the heading to it
    baro_reset_s: float = 5.0  # baro rejected this long: re-estimate its offset from the height estimate
    const_pos_noise_m: float = 0.5  # constant-position fusion before the first GPS fix
    fake_pos_noise_m: float = 10.0  # after noaid_timeout_s (EKF2_NOAID_NOISE): keeps P bounded
    gps_max_eph_m: float = 3.0  # a fix reporting worse accuracy is not used (EKF2_REQ_EPH)
    gps_max_epv_m: float = 5.0
    # health
    max_tilt_sd_rad: float = 0.05
    max_yaw_sd_rad: float = 0.1
    max_pos_sd_m: float = 2.0
    max_vel_sd_mps: float = 0.5
    # output: corrections reach the controllers through a first-order lag of this time constant
    # (PX4's output predictor, EKF2_TAU_POS / EKF2_TAU_VEL 0.25 s); 0 passes them at once
    output_tau_s: float = 0.25
    # 1: the output velocity is the output position's derivative (it carries the decaying position
    # correction, off_p / tau); 0: the filter's velocity. Paper 000's feedback linearization holds
    # its target on the estimate to 1 cm with it (3 cm off without); paper 001's H-infinity loop
    # tracks worse with it (8.5 against 3.7 cm RMS) and sets 0 in its airframe file
    output_velocity_consistent: int = 1
    health_window_s: float = 1.0  # a source's fault (3 rejections in a row) stays reported this long

    @classmethod
    def from_airframe(cls, airframe: Airframe, config: dict[str, Any]) -> EkfTuning:
        base = cls(**_sensor_defaults(airframe))
        known = {f.name: f for f in fields(cls)}
        over: dict[str, Any] = {}
        for key, value in config.items():
            if key in OTHER_ESTIMATORS_KEYS:
                continue
            if key not in known:
                raise ValueError(f"autopilot.estimator.{key}: unknown EKF parameter; known: {', '.join(known)}")
            v = float(value)
            if not math.isfinite(v) or v < 0.0:
                raise ValueError(f"autopilot.estimator.{key}: must be a finite number >= 0, got {value!r}")
            over[key] = int(v) if known[key].type in ("int", int) else v
        t = replace(base, **over)
        for name in ("baro_decimation", "mag_decimation", "zupt_decimation"):
            if getattr(t, name) < 1:
                raise ValueError(f"autopilot.estimator.{name}: must be >= 1")
        return t


def _sensor_defaults(airframe: Airframe) -> dict[str, Any]:
    spec = airframe.simulation.sensors
    if spec is not None:
        return _from_spec(spec)
    # white-noise model: per-sample sigma s at the control rate f is a density s / sqrt(f)
    noise = airframe.simulation.sensor_noise
    root_t = 1.0 / math.sqrt(airframe.autopilot.loop_rate_hz)

    def get(key: str, floor: float) -> float:
        return max(float(noise.get(key, 0.0)), floor)

    gps = get("gps_std_m", 0.01)  # 1e-7 deg of latitude is 1.1 cm: a floor on any fix
    return {
        "gyro_noise_rad_s_rthz": get("gyro_std_rad_s", 1e-4) * root_t,
        "gyro_bias_walk_rad_s2_rthz": 1e-6,
        "gyro_bias_rad_s": 1e-3,
        "accel_noise_mps2_rthz": get("accel_std_mps2", 1e-3) * root_t,
        "accel_bias_walk_mps3_rthz": 1e-5,
        "accel_bias_mps2": 1e-2,
        "mag_noise_gauss": get("mag_std_gauss", 1e-3),
        "baro_noise_m": get("baro_std_m", 0.01),
        "baro_drift_m_rts": 1e-3,
        "gps_pos_noise_m": gps,
        "gps_alt_noise_m": gps,
        "gps_vel_noise_mps": gps,
        "gps_vel_down_noise_mps": gps,
        "gps_delay_s": 0.0,
    }


def _from_spec(s: SensorSpec) -> dict[str, Any]:
    return {
        "gyro_noise_rad_s_rthz": max(s.gyro_noise_rad_s_rthz, 1e-6),
        "gyro_bias_walk_rad_s2_rthz": max(BIAS_WALK_MARGIN * s.gyro_bias_walk_rad_s2_rthz, 1e-7),
        "gyro_bias_rad_s": max(s.gyro_bias_rad_s, 1e-4),
        "accel_noise_mps2_rthz": max(s.accel_noise_mps2_rthz, 1e-5),
        "accel_bias_walk_mps3_rthz": max(BIAS_WALK_MARGIN * s.accel_bias_walk_mps3_rthz, 1e-6),
        "accel_bias_mps2": max(s.accel_bias_mps2, 1e-3),
        "mag_noise_gauss": max(s.mag_noise_gauss, 1e-4),
        "baro_noise_m": max(s.baro_noise_m, 0.01),
        "baro_drift_m_rts": max(s.baro_drift_m_rts, 1e-4),
        "gps_pos_noise_m": max(math.hypot(s.gps_pos_noise_m, s.gps_wander_m), 0.01),
        "gps_alt_noise_m": max(math.hypot(s.gps_alt_noise_m, s.gps_wander_m), 0.01),
        "gps_vel_noise_mps": max(s.gps_vel_noise_mps, 0.01),
        "gps_vel_down_noise_mps": max(s.gps_vel_down_noise_mps, 0.01),
        "gps_delay_s": s.gps_latency_s,
    }
