"""The standard modes microservice (https://mavlink.io/en/services/standard_modes.html).

* AVAILABLE_MODES on request (REQUEST_MESSAGE 435; param2 = 0: every mode, else that 1-based
  index): each FlightMode with its name, its PX4 custom mode, and its MAV_STANDARD_MODE where one
  applies; modes this build or this airframe cannot fly (an airframe without hover cannot hold
  position; ORBIT is the circle motion of one that cannot hover) are marked NOT_USER_SELECTABLE.
* CURRENT_MODE streamed at 1 Hz and sent at once on every mode change.
* MAV_CMD_DO_SET_STANDARD_MODE: FAILED for a standard mode we do not have, as the spec says.
AVAILABLE_MODES_MONITOR is not sent: the set of modes never changes while running.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from autopilot.commander import ACCEPTED, DENIED, FAILED
from autopilot.gcs.commands import Params, command
from autopilot.gcs.on_request import on_request
from autopilot.gcs.telemetry import stream
from autopilot.gcs.tick_hooks import tick_hook
from autopilot.modes import FlightMode
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot

STANDARD = {  # as PX4 maps its modes; AUTO.LOITER and OFFBOARD have no standard meaning
    FlightMode.POSCTL: ml.MAV_STANDARD_MODE_POSITION_HOLD,
    FlightMode.AUTO_TAKEOFF: ml.MAV_STANDARD_MODE_TAKEOFF,
    FlightMode.AUTO_MISSION: ml.MAV_STANDARD_MODE_MISSION,
    FlightMode.AUTO_RTL: ml.MAV_STANDARD_MODE_SAFE_RECOVERY,
    FlightMode.AUTO_LAND: ml.MAV_STANDARD_MODE_LAND,
    FlightMode.ORBIT: ml.MAV_STANDARD_MODE_ORBIT,
}
FROM_STANDARD = {v: k for k, v in STANDARD.items()}
MODES = list(FlightMode)


def available_modes_message(ap: Autopilot, index: int) -> Any:
    """AVAILABLE_MODES for the 1-based index."""
    mode = MODES[index - 1]
    props = 0 if ap.commander.selectable(mode) else ml.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE
    return ml.MAVLink_available_modes_message(len(MODES), index, STANDARD.get(mode, ml.MAV_STANDARD_MODE_NON_STANDARD),
                                              mode.custom_mode, props, mode.label.encode())


@on_request(ml.MAVLINK_MSG_ID_AVAILABLE_MODES)
def request_available_modes(ap: Autopilot, p: tuple[float, ...]) -> tuple[int, str, list[Any]]:
    which = int(p[1]) if math.isfinite(p[1]) else 0  # an unused parameter (NaN, as MAVSDK sends it): every mode
    if which == 0:
        return ACCEPTED, "", [available_modes_message(ap, i) for i in range(1, len(MODES) + 1)]
    if not 1 <= which <= len(MODES):
        return DENIED, f"no mode index {which} (1..{len(MODES)})", []
    return ACCEPTED, "", [available_modes_message(ap, which)]


@stream("CURRENT_MODE", 1.0)
def current_mode(ap: Autopilot) -> Any:
    mode = ap.commander.status.mode
    # intended_custom_mode 0 = "not supplied": the commander does not keep the last commanded mode
    return ml.MAVLink_current_mode_message(STANDARD.get(mode, ml.MAV_STANDARD_MODE_NON_STANDARD),
                                           mode.custom_mode, 0)


@tick_hook
def announce_mode_change(ap: Autopilot) -> None:
    mode = ap.commander.status.mode
    if ap.announced_mode != mode:
        ap.announced_mode = mode
        ap.gcs.send(current_mode(ap))


@command(ml.MAV_CMD_DO_SET_STANDARD_MODE)
def do_set_standard_mode(ap: Autopilot, p: Params) -> tuple[int, str]:
    mode = FROM_STANDARD.get(int(p[0]))
    if mode is None:
        return FAILED, f"standard mode {int(p[0])} is not available"
    return ap.commander.set_mode(mode, ap.t)
