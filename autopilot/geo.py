"""Flat-earth conversions between local NED (m, around home) and global coordinates.

Home is (lat deg, lon deg, alt m AMSL). The tangent-plane approximation is the one the
GLOBAL_POSITION_INT stream uses (autopilot/gcs/telemetry.py), so a point converted here
comes back as the same telemetry; it is good to centimetres within the 10 km a mission
may reach.
"""

from __future__ import annotations

import math

from autopilot.types import Vec3

EARTH_RADIUS_M = 6378137.0
Home = tuple[float, float, float]


def global_to_local(home: Home, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> Vec3:
    lat0, lon0, alt0 = home
    north = math.radians(lat_deg - lat0) * EARTH_RADIUS_M
    east = math.radians(lon_deg - lon0) * EARTH_RADIUS_M * math.cos(math.radians(lat0))
    return (north, east, alt0 - alt_amsl_m)


def local_to_global(home: Home, pos_ned: Vec3) -> tuple[float, float, float]:
    """(lat deg, lon deg, alt m AMSL) of a local NED point."""
    lat0, lon0, alt0 = home
    lat = lat0 + math.degrees(pos_ned[0] / EARTH_RADIUS_M)
    lon = lon0 + math.degrees(pos_ned[1] / (EARTH_RADIUS_M * math.cos(math.radians(lat0))))
    return (lat, lon, alt0 - pos_ned[2])
