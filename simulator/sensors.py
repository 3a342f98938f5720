"""Seeded sensor models: IMU, magnetometer, barometer, GPS.

One ``random.Random(seed)`` per Sensors object, drawn in a fixed order, so the same seed and
the same truth give the same readings bit for bit. Noise standard deviations come from the
airframe's ``simulation.sensor_noise`` (missing keys mean no noise):

* ``accel_std_mps2``  specific force, body FRD, m/s^2
* ``gyro_std_rad_s``  body rates, FRD, rad/s
* ``mag_std_gauss``   magnetic field, body FRD, gauss
* ``baro_std_m``      on the barometric altitude, before conversion to pressure
* ``gps_std_m``       on each NED position component (m) and each velocity component (m/s)

Geodesy: a flat earth tangent at home (default 47.397742 N, 8.545594 E, 0 m AMSL, PX4's
SITL home), which is exact enough over a few kilometres.
"""

from __future__ import annotations

import math
import random
from collections.abc import Mapping
from typing import NamedTuple

from simulator.rigid_body import Quat, Vec3, rotate_ned_to_body

EARTH_RADIUS_M = 6378137.0
# Earth field near Zurich (WMM, rounded): 0.48 gauss, inclination 63.5 deg, declination 2.5 deg
MAG_FIELD_NED_GAUSS: Vec3 = (0.2139, 0.0093, 0.4296)
ISA_P0_PA = 101325.0
ISA_T0_C = 15.0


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
    lat_deg: float
    lon_deg: float
    alt_m: float  # AMSL
    v_ned: Vec3  # m/s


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


class Sensors:
    def __init__(self, noise: Mapping[str, float], seed: int, home: Home | None = None) -> None:
        self.home = home or Home()
        self._rng = random.Random(seed)
        self._accel = float(noise.get("accel_std_mps2", 0.0))
        self._gyro = float(noise.get("gyro_std_rad_s", 0.0))
        self._mag = float(noise.get("mag_std_gauss", 0.0))
        self._baro = float(noise.get("baro_std_m", 0.0))
        self._gps = float(noise.get("gps_std_m", 0.0))

    def _n(self, std: float) -> float:
        return self._rng.gauss(0.0, std) if std > 0.0 else 0.0

    def imu_baro_mag(self, q: Quat, omega_frd: Vec3, specific_force_frd: Vec3, p_ned: Vec3) -> ImuBaroMag:
        n = self._n
        a, g, m = self._accel, self._gyro, self._mag
        accel = (specific_force_frd[0] + n(a), specific_force_frd[1] + n(a), specific_force_frd[2] + n(a))
        gyro = (omega_frd[0] + n(g), omega_frd[1] + n(g), omega_frd[2] + n(g))
        mb = rotate_ned_to_body(q, MAG_FIELD_NED_GAUSS)
        mag = (mb[0] + n(m), mb[1] + n(m), mb[2] + n(m))
        alt = self.home.alt_m - p_ned[2] + n(self._baro)
        return ImuBaroMag(accel, gyro, mag, isa_pressure_hpa(alt), alt, isa_temperature_c(alt))

    def gps(self, p_ned: Vec3, v_ned: Vec3) -> GpsFix:
        s = self._gps
        n = self._n
        lat, lon, alt = ned_to_geodetic(self.home, p_ned[0] + n(s), p_ned[1] + n(s), p_ned[2] + n(s))
        return GpsFix(lat, lon, alt, (v_ned[0] + n(s), v_ned[1] + n(s), v_ned[2] + n(s)))
