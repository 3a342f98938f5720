"""GPS_RAW_INT: the receiver's own fix, as PX4 and ArduPilot send it for ground stations (QGroundControl's GPS
indicator, MAVProxy's status line, MAVSDK's ``gps_info`` and ``raw_gps``, DroneKit's ``gps_0``), from the
simulator's HIL_GPS as it came: the GPS model's fix type, satellites, position, velocity and accuracy (eph /
epv, cm, also as h_acc / v_acc in mm). None was sent: MAVSDK read "no GPS, 0 satellites" all flight.

A receiver silent for GPS_STALE_S of vehicle time (a simulator that stopped sending it) is reported as
NO_FIX with no position; before its first message there is no GPS to report (nothing is sent).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from autopilot.gcs.telemetry import stream
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot

GPS_STALE_S = 1.0
UNKNOWN_U16 = 65535


def _mm(cm: int) -> int:
    return 0 if cm == UNKNOWN_U16 else int(cm) * 10  # h_acc / v_acc: 0 is "unknown" there


@stream("GPS_RAW_INT", 2.0)
def gps_raw_int(ap: Autopilot) -> Any:
    g = ap.last_gps
    if g is None:
        return None
    if ap.t - g.time_usec * 1e-6 > GPS_STALE_S:
        return ml.MAVLink_gps_raw_int_message(ap.time_usec, ml.GPS_FIX_TYPE_NO_FIX, 0, 0, 0, UNKNOWN_U16, UNKNOWN_U16,
                                              UNKNOWN_U16, UNKNOWN_U16, 0, 0, 0, 0, 0, 0, 0)
    return ml.MAVLink_gps_raw_int_message(g.time_usec, g.fix_type, g.lat, g.lon, g.alt, g.eph, g.epv, g.vel, g.cog,
                                          g.satellites_visible, 0, _mm(g.eph), _mm(g.epv), 0, 0, g.yaw)
