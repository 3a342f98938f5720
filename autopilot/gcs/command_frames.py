"""COMMAND_INT's x, y, z in the form COMMAND_LONG carries them: latitude and longitude in
degrees and altitude AMSL, so a command handler reads both messages the same way.

Global frames carry x, y in degE7 (z AMSL, or above home in the RELATIVE_ALT frames);
MAV_FRAME_LOCAL_NED carries metres * 1e4 (z down) and is converted around home. INT32_MAX
in x or y means "not set" and becomes NaN, as NaN does in COMMAND_LONG. Other frames
(MAV_FRAME_MISSION: no position) pass x, y, z through as plain numbers.
"""

from __future__ import annotations

import math

from autopilot.geo import Home, local_to_global
from mavlink_dialect import mavlink as ml

INT32_MAX = 2**31 - 1
GLOBAL_AMSL = {ml.MAV_FRAME_GLOBAL, ml.MAV_FRAME_GLOBAL_INT}
GLOBAL_RELATIVE = {ml.MAV_FRAME_GLOBAL_RELATIVE_ALT, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}


def command_int_xyz(frame: int, x: int, y: int, z: float, home: Home) -> tuple[float, float, float]:
    unset = x == INT32_MAX or y == INT32_MAX
    if frame in GLOBAL_AMSL or frame in GLOBAL_RELATIVE:
        alt = z + home[2] if frame in GLOBAL_RELATIVE else z
        if unset:
            return (math.nan, math.nan, alt)
        return (x * 1e-7, y * 1e-7, alt)
    if frame == ml.MAV_FRAME_LOCAL_NED:
        alt = home[2] - z
        if unset:
            return (math.nan, math.nan, alt)
        lat, lon, _ = local_to_global(home, (x * 1e-4, y * 1e-4, z))
        return (lat, lon, alt)
    return (math.nan if x == INT32_MAX else float(x), math.nan if y == INT32_MAX else float(y), z)
