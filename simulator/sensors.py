"""Seeded sensor models: IMU, magnetometer, barometer, GPS.

Two models, chosen by the airframe file.

**White noise** (``simulation.sensor_noise`` only, the original model, kept bit for bit): one
``random.Random(seed)`` per Sensors object, drawn in a fixed order. Standard deviations (missing
keys mean no noise):

* ``accel_std_mps2``  specific force, body FRD, m/s^2
* ``gyro_std_rad_s``  body rates, FRD, rad/s
* ``mag_std_gauss``   magnetic field, body FRD, gauss
* ``baro_std_m``      on the barometric altitude, before conversion to pressure
* ``gps_std_m``       on each NED position component (m) and each velocity component (m/s)

GPS every ``LEGACY_GPS_DIVIDER``-th period, no latency.

**Realistic** (a ``simulation.sensors`` section, even empty: ``airframes.schema.SensorSpec``, which
then replaces ``sensor_noise``). Per control period of length T (the models are sampled once per
period, the rate HIL_SENSOR goes out at):

* gyro  = omega + b_g + n,  n ~ N(0, N_g^2 / T),  b_g += N(0, K_g^2 T),  b_g(0) ~ N(0, B_g^2)
* accel = f + b_a + n,  the same form (f: specific force, body FRD)
* mag   = R^T B_ned + hard iron + disturbance + N(0, s_m^2) per axis (gauss, body FRD)
* baro  = h_AMSL + d + step + N(0, s_b^2),  d += N(0, D_b^2 T) (a slow drift)
* GPS every ``round(loop_rate / gps_rate_hz)``-th period: the truth of ``gps_latency_s`` ago (a
  ring of past truth, one entry per period), plus white noise on position and velocity, plus an
  optional first-order Gauss-Markov wander of the position. ``fix_type`` 3, or 0 while the fault
  ``set_gps_available(False)`` holds; ``eph_cm`` / ``epv_cm`` are the model's 1-sigma horizontal /
  vertical position noise in cm, as PX4 reads HIL_GPS.eph/epv (cm -> m).

Defaults and their sources (N: noise density, B: turn-on bias, K: bias random walk):

==========================  ==========================  =============================================
key                          default                     source
==========================  ==========================  =============================================
gyro_noise_rad_s_rthz        4.887e-5 (2.8 mdps/rtHz)    TDK ICM-42688-P datasheet DS-000347, rate
                                                         noise spectral density, low-noise mode
gyro_bias_rad_s              1.745e-3 (0.1 deg/s)        ICM-42688-P ZRO variation over temperature,
                                                         +-0.005 dps/degC, x 20 degC away from the
                                                         calibration temperature (the residual a
                                                         calibrated autopilot flies with)
gyro_bias_walk_rad_s2_rthz   3.879e-5                    PX4 SITL (Gazebo classic) IMU plugin,
                                                         kDefaultAdisGyroscopeRandomWalk (ADIS16448)
accel_noise_mps2_rthz        6.865e-4 (70 ug/rtHz)       ICM-42688-P noise spectral density
accel_bias_mps2              0.0294 (3 mg)               ICM-42688-P zero-g change vs temperature,
                                                         +-0.15 mg/degC, x 20 degC
accel_bias_walk_mps3_rthz    6.0e-3                      PX4 SITL IMU plugin,
                                                         kDefaultAdisAccelerometerRandomWalk
mag_noise_gauss              0.004                       ST LIS3MDL datasheet, RMS noise 3.2 / 3.2 /
                                                         4.1 mgauss (x / y / z, +-4 gauss, UHP mode)
mag_offset_gauss             (0, 0, 0)                   a calibrated compass; set it to model hard
                                                         iron (the EKF fuses heading only and does not
                                                         estimate it: |offset_h| / 0.21 rad of yaw)
baro_noise_m                 0.1                         TE MS5611 datasheet, RMS resolution 0.012 mbar
                                                         at OSR 4096 (0.1 m at sea level); PX4 SITL's
                                                         barometer plugin applies 1 Pa (0.085 m)
baro_drift_m_rts             0.0125                      Bosch BMP388 datasheet, offset temperature
                                                         coefficient +-0.75 Pa/K: a 5 K warm-up over
                                                         10 min is 0.31 m, i.e. 0.0125 m/sqrt(s)
gps_rate_hz                  10                          u-blox NEO-M8N datasheet UBX-15031086, max
                                                         navigation update rate 10 Hz (concurrent GNSS)
gps_latency_s                0.12                        PX4 SITL GPS plugin, gps_delay_ 120 ms (PX4's
                                                         EKF2_GPS_DELAY default is 110 ms)
gps_pos_noise_m / alt        0.5 / 0.75                  PX4 EKF2_GPS_P_NOISE 0.5 m (the noise floor
                                                         PX4 assumes of a u-blox fix); down 1.5 x, as
                                                         receivers report epv ~ 1.5 eph
gps_vel_noise_mps / down     0.1 / 0.15                  NEO-M8N velocity accuracy 0.05 m/s (50 %):
                                                         1 sigma 0.074, rounded up; down 1.5 x
gps_wander_m, _tau_s         0 (off), 60 s               the datasheet's 2.5 m CEP is mostly a slow
                                                         wander (PX4 SITL GPS plugin: correlation time
                                                         60 s); off by default because no estimator
                                                         can observe it, so a NEES against the truth
                                                         would only measure it. Set 1.5-2 m to fly
                                                         with absolute errors of a real M8.
==========================  ==========================  =============================================

Reproducibility: one ``random.Random`` per sensor group (IMU, magnetometer, barometer, GPS), each
seeded from the seed and the group's name and drawn in a fixed order every period, whatever the
faults, so one group's configuration never shifts another's noise and a fault does not change
the noise after it clears. ``sample`` called twice for the same ``t_us`` (a batch sent again after
a reconnect) returns the same readings without drawing.

Faults (for simulator/faults.py): ``set_gps_available``, ``set_mag_disturbance`` (a body-frame
field added to the magnetometer), ``set_baro_offset`` (a step on the pressure altitude),
``clear_faults``. They act on both models.

Geodesy: a flat earth tangent at home (default 47.397742 N, 8.545594 E, 0 m AMSL, PX4's
SITL home), which is exact enough over a few kilometres.
"""

from __future__ import annotations

import math
import random
from collections import deque
from collections.abc import Mapping
from typing import TYPE_CHECKING, NamedTuple

from airframes.schema import SensorSpec
from simulator.gaussian import NormalStream
from simulator.rigid_body import Quat, Vec3, rotate_ned_to_body

if TYPE_CHECKING:
    from airframes.schema import Airframe

EARTH_RADIUS_M = 6378137.0
# Earth field near Zurich (WMM, rounded): 0.48 gauss, inclination 63.5 deg, declination 2.5 deg
MAG_FIELD_NED_GAUSS: Vec3 = (0.2139, 0.0093, 0.4296)
ISA_P0_PA = 101325.0
ISA_T0_C = 15.0
LEGACY_GPS_DIVIDER = 25  # the white-noise model's GPS period, == simulator.messages.SLOW_DIVIDER
GPS_FIX_3D = 3
GPS_NO_FIX = 0
UNKNOWN_ACCURACY = 65535  # HIL_GPS eph/epv "unknown"
NAN = float("nan")


class Home(NamedTuple):
    lat_deg: float = 47.397742
    lon_deg: float = 8.545594
    alt_m: float = 0.0  # AMSL


class ImuBaroMag(NamedTuple):
    """One HIL_SENSOR worth of readings, in HIL_SENSOR's units."""

    accel_frd: Vec3  # m/s^2, specific force
    gyro_frd: Vec3  # rad/s
    mag_frd: Vec3  # gauss
    abs_pressure_hpa: float
    pressure_alt_m: float
    temperature_c: float


class GpsFix(NamedTuple):
    """One HIL_GPS worth; NaN position and velocity without a fix."""

    lat_deg: float
    lon_deg: float
    alt_m: float  # AMSL
    v_ned: Vec3  # m/s
    fix_type: int = GPS_FIX_3D  # 3: 3D fix, 0: none
    eph_cm: int = 100  # 1-sigma horizontal position accuracy, cm (65535: unknown)
    epv_cm: int = 100
    satellites: int = 10


NO_FIX = GpsFix(NAN, NAN, NAN, (NAN, NAN, NAN), GPS_NO_FIX, UNKNOWN_ACCURACY, UNKNOWN_ACCURACY, 0)


def ned_to_geodetic(home: Home, n: float, e: float, d: float) -> tuple[float, float, float]:
    """(lat deg, lon deg, alt m AMSL) of a point at NED (n, e, d) m from home."""
    lat = home.lat_deg + math.degrees(n / EARTH_RADIUS_M)
    lon = home.lon_deg + math.degrees(e / (EARTH_RADIUS_M * math.cos(math.radians(home.lat_deg))))
    return lat, lon, home.alt_m - d


def isa_pressure_hpa(alt_m: float) -> float:
    """International Standard Atmosphere (troposphere formula) pressure at ``alt_m`` AMSL, hPa.

    The formula reaches 0 at about 44 km; above that (or for a non-finite altitude) 0 hPa."""
    base = 1.0 - 2.25577e-5 * alt_m
    if not base > 0.0:
        return 0.0
    return ISA_P0_PA * base**5.25588 / 100.0


def isa_temperature_c(alt_m: float) -> float:
    return ISA_T0_C - 0.0065 * alt_m


def _group_rng(seed: int, group: str) -> NormalStream:
    # str seeds are hashed with SHA-512 by random.Random: the same on every run and platform; drawn through
    # NormalStream: random.Random.gauss's numbers without its interpreted code (simulator/gaussian.py)
    return NormalStream(random.Random(f"trirotor-sensors:{seed}:{group}"))


class Sensors:
    def __init__(self, noise: Mapping[str, float], seed: int, home: Home | None = None, *,
                 spec: SensorSpec | None = None, loop_rate_hz: float = 250.0) -> None:
        self.home = home or Home()
        self.spec = spec
        self._rng = random.Random(seed)
        self._accel = float(noise.get("accel_std_mps2", 0.0))
        self._gyro = float(noise.get("gyro_std_rad_s", 0.0))
        self._mag = float(noise.get("mag_std_gauss", 0.0))
        self._baro = float(noise.get("baro_std_m", 0.0))
        self._gps = float(noise.get("gps_std_m", 0.0))
        self.period_us = round(1e6 / loop_rate_hz)
        self._gps_available = True
        self._mag_disturbance: Vec3 | None = None
        self._baro_step_m = 0.0
        self._last_t_us: int | None = None
        self._last: tuple[ImuBaroMag, GpsFix | None] | None = None
        if spec is not None:
            self._init_realistic(spec, seed, loop_rate_hz)

    @classmethod
    def for_airframe(cls, airframe: Airframe, seed: int, home: Home | None = None) -> Sensors:
        """The model the airframe file asks for, sampled at its control rate."""
        sim = airframe.simulation
        return cls(sim.sensor_noise, seed, home, spec=sim.sensors, loop_rate_hz=airframe.autopilot.loop_rate_hz)

    def _init_realistic(self, s: SensorSpec, seed: int, loop_rate_hz: float) -> None:
        t = 1.0 / loop_rate_hz
        self.gps_divider = s.gps_divider(loop_rate_hz)
        self._imu_rng = _group_rng(seed, "imu")
        self._mag_rng = _group_rng(seed, "mag")
        self._baro_rng = _group_rng(seed, "baro")
        self._gps_rng = _group_rng(seed, "gps")
        imu = self._imu_rng
        # turn-on biases: the first six draws of the IMU stream
        self.gyro_bias = [imu.gauss(0.0, s.gyro_bias_rad_s) for _ in range(3)]
        self.accel_bias = [imu.gauss(0.0, s.accel_bias_mps2) for _ in range(3)]
        self._gyro_sd = s.gyro_noise_rad_s_rthz / math.sqrt(t)
        self._gyro_walk_sd = s.gyro_bias_walk_rad_s2_rthz * math.sqrt(t)
        self._accel_sd = s.accel_noise_mps2_rthz / math.sqrt(t)
        self._accel_walk_sd = s.accel_bias_walk_mps3_rthz * math.sqrt(t)
        self.baro_drift_m = 0.0
        self._baro_drift_sd = s.baro_drift_m_rts * math.sqrt(t)
        lag = round(s.gps_latency_s * loop_rate_hz)  # whole periods (0.12 s at 250 Hz: 30)
        self.gps_latency_periods = lag
        self._truth: deque[tuple[Vec3, Vec3]] = deque(maxlen=lag + 1)
        a = math.exp(-self.gps_divider * t / s.gps_wander_tau_s)
        self._wander_a = a
        self._wander_sd = s.gps_wander_m * math.sqrt(1.0 - a * a)
        self.gps_wander = [self._gps_rng.gauss(0.0, s.gps_wander_m) if s.gps_wander_m > 0.0 else 0.0
                           for _ in range(3)]

    # --- faults (simulator/faults.py) ---------------------------------------------------------

    def set_gps_available(self, available: bool) -> None:
        """False: the receiver loses its fix (fix_type 0, no position) until set True again."""
        self._gps_available = bool(available)

    def set_mag_disturbance(self, field_frd_gauss: Vec3) -> None:
        """Add this field (gauss, body FRD: a magnetised payload, a current loop) to every reading;
        (0, 0, 0) removes it."""
        f = (float(field_frd_gauss[0]), float(field_frd_gauss[1]), float(field_frd_gauss[2]))
        self._mag_disturbance = None if f == (0.0, 0.0, 0.0) else f

    def set_baro_offset(self, step_m: float) -> None:
        """A step of ``step_m`` on the pressure altitude (a gust on the static port, a sealed
        enclosure opening); 0 removes it."""
        self._baro_step_m = float(step_m)

    def clear_faults(self) -> None:
        self.set_gps_available(True)
        self.set_mag_disturbance((0.0, 0.0, 0.0))
        self.set_baro_offset(0.0)

    @property
    def gps_available(self) -> bool:
        return self._gps_available

    @property
    def faults_active(self) -> dict[str, bool]:
        """The sensor faults in force, by TRI_SIM_STATUS.faults_active name (simulator.messages)."""
        return {"gps_loss": not self._gps_available, "mag_disturbance": self._mag_disturbance is not None,
                "baro_step": self._baro_step_m != 0.0}

    # --- one control period -------------------------------------------------------------------

    def sample(self, t_us: int, q: Quat, omega_frd: Vec3, specific_force_frd: Vec3, p_ned: Vec3,
               v_ned: Vec3) -> tuple[ImuBaroMag, GpsFix | None]:
        """This period's HIL_SENSOR readings and, when one is due, its GPS fix (else None).

        Call once per control period with the truth at sim time ``t_us``. The white-noise model
        draws exactly as ``gps`` then ``imu_baro_mag`` did (GPS every 25th period)."""
        if t_us == self._last_t_us and self._last is not None:
            return self._last
        if self.spec is None:
            fix = self.gps(p_ned, v_ned) if (t_us // self.period_us) % LEGACY_GPS_DIVIDER == 0 else None
            out = (self.imu_baro_mag(q, omega_frd, specific_force_frd, p_ned), fix)
        else:
            out = self._sample_realistic(t_us, q, omega_frd, specific_force_frd, p_ned, v_ned)
        self._last_t_us = t_us
        self._last = out
        return out

    def _sample_realistic(self, t_us: int, q: Quat, omega_frd: Vec3, f_frd: Vec3, p_ned: Vec3,
                          v_ned: Vec3) -> tuple[ImuBaroMag, GpsFix | None]:
        g = self._imu_rng
        bg, ba = self.gyro_bias, self.accel_bias
        sw, sn = self._gyro_walk_sd, self._gyro_sd
        bg[0] += g.gauss(0.0, sw)
        bg[1] += g.gauss(0.0, sw)
        bg[2] += g.gauss(0.0, sw)
        gyro = (omega_frd[0] + bg[0] + g.gauss(0.0, sn), omega_frd[1] + bg[1] + g.gauss(0.0, sn),
                omega_frd[2] + bg[2] + g.gauss(0.0, sn))
        sw, sn = self._accel_walk_sd, self._accel_sd
        ba[0] += g.gauss(0.0, sw)
        ba[1] += g.gauss(0.0, sw)
        ba[2] += g.gauss(0.0, sw)
        accel = (f_frd[0] + ba[0] + g.gauss(0.0, sn), f_frd[1] + ba[1] + g.gauss(0.0, sn),
                 f_frd[2] + ba[2] + g.gauss(0.0, sn))

        spec = self.spec
        assert spec is not None
        gm = self._mag_rng
        sm = spec.mag_noise_gauss
        mb = rotate_ned_to_body(q, MAG_FIELD_NED_GAUSS)
        off = spec.mag_offset_gauss
        mx = mb[0] + off[0] + gm.gauss(0.0, sm)
        my = mb[1] + off[1] + gm.gauss(0.0, sm)
        mz = mb[2] + off[2] + gm.gauss(0.0, sm)
        dist = self._mag_disturbance
        if dist is not None:
            mx, my, mz = mx + dist[0], my + dist[1], mz + dist[2]

        gb = self._baro_rng
        self.baro_drift_m += gb.gauss(0.0, self._baro_drift_sd)
        alt = (self.home.alt_m - p_ned[2] + self.baro_drift_m + self._baro_step_m
               + gb.gauss(0.0, spec.baro_noise_m))
        imu = ImuBaroMag(accel, gyro, (mx, my, mz), isa_pressure_hpa(alt), alt, isa_temperature_c(alt))

        self._truth.append((p_ned, v_ned))
        fix = None
        if (t_us // self.period_us) % self.gps_divider == 0:
            fix = self._gps_fix(spec)
        return imu, fix

    def _gps_fix(self, s: SensorSpec) -> GpsFix:
        p, v = self._truth[0]  # gps_latency_periods ago once the ring is full (the first truth before)
        g = self._gps_rng
        w = self.gps_wander
        if s.gps_wander_m > 0.0:
            a, sd = self._wander_a, self._wander_sd
            w[0] = a * w[0] + g.gauss(0.0, sd)
            w[1] = a * w[1] + g.gauss(0.0, sd)
            w[2] = a * w[2] + g.gauss(0.0, sd)
        sh, sv, svh, svv = s.gps_pos_noise_m, s.gps_alt_noise_m, s.gps_vel_noise_mps, s.gps_vel_down_noise_mps
        n = p[0] + w[0] + g.gauss(0.0, sh)
        e = p[1] + w[1] + g.gauss(0.0, sh)
        d = p[2] + w[2] + g.gauss(0.0, sv)
        vel = (v[0] + g.gauss(0.0, svh), v[1] + g.gauss(0.0, svh), v[2] + g.gauss(0.0, svv))
        if not self._gps_available:
            return NO_FIX  # drawn all the same: the noise after the outage is the one without it
        lat, lon, alt = ned_to_geodetic(self.home, n, e, d)
        eph = min(max(round(math.hypot(sh, s.gps_wander_m) * 100.0), 1), UNKNOWN_ACCURACY - 1)
        epv = min(max(round(math.hypot(sv, s.gps_wander_m) * 100.0), 1), UNKNOWN_ACCURACY - 1)
        return GpsFix(lat, lon, alt, vel, GPS_FIX_3D, eph, epv, 10)

    # --- the white-noise model (also what sample() uses without simulation.sensors) -------------

    def _n(self, std: float) -> float:
        return self._rng.gauss(0.0, std) if std > 0.0 else 0.0

    def imu_baro_mag(self, q: Quat, omega_frd: Vec3, specific_force_frd: Vec3, p_ned: Vec3) -> ImuBaroMag:
        """White-noise model only: IMU, magnetometer and barometer now (see ``sample``)."""
        if self.spec is not None:
            raise RuntimeError("simulation.sensors is set: call Sensors.sample once per period")
        n = self._n
        a, g, m = self._accel, self._gyro, self._mag
        accel = (specific_force_frd[0] + n(a), specific_force_frd[1] + n(a), specific_force_frd[2] + n(a))
        gyro = (omega_frd[0] + n(g), omega_frd[1] + n(g), omega_frd[2] + n(g))
        mb = rotate_ned_to_body(q, MAG_FIELD_NED_GAUSS)
        mag = (mb[0] + n(m), mb[1] + n(m), mb[2] + n(m))
        dist = self._mag_disturbance
        if dist is not None:
            mag = (mag[0] + dist[0], mag[1] + dist[1], mag[2] + dist[2])
        alt = self.home.alt_m - p_ned[2] + n(self._baro)
        if self._baro_step_m != 0.0:
            alt += self._baro_step_m
        return ImuBaroMag(accel, gyro, mag, isa_pressure_hpa(alt), alt, isa_temperature_c(alt))

    def gps(self, p_ned: Vec3, v_ned: Vec3) -> GpsFix:
        """White-noise model only: a fix of the truth now (see ``sample``)."""
        if self.spec is not None:
            raise RuntimeError("simulation.sensors is set: call Sensors.sample once per period")
        s = self._gps
        n = self._n
        lat, lon, alt = ned_to_geodetic(self.home, p_ned[0] + n(s), p_ned[1] + n(s), p_ned[2] + n(s))
        fix = GpsFix(lat, lon, alt, (v_ned[0] + n(s), v_ned[1] + n(s), v_ned[2] + n(s)))
        return fix if self._gps_available else NO_FIX
