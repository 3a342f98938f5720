"""Mission-protocol messages into the ground-station handler table (autopilot/gcs/handlers.py)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from autopilot.gcs.guided import GUIDED_WAYPOINT, guided_waypoint
from autopilot.gcs.handlers import for_us, handles
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot


@handles("MISSION_COUNT")
def mission_count(ap: Autopilot, msg: Any) -> None:
    if for_us(ap, msg):
        ap.mission.protocol.on_count(msg, ap.t)


@handles("MISSION_ITEM_INT")
def mission_item_int(ap: Autopilot, msg: Any) -> None:
    if for_us(ap, msg):
        _item(ap, msg)


@handles("MISSION_ITEM")
def mission_item(ap: Autopilot, msg: Any) -> None:
    if for_us(ap, msg):
        _item(ap, msg)


def _item(ap: Autopilot, msg: Any) -> None:
    if int(msg.current) == GUIDED_WAYPOINT:  # ArduPilot's "fly there", not part of an upload
        guided_waypoint(ap, msg)
    else:
        ap.mission.protocol.on_item(msg, ap.t)


@handles("MISSION_REQUEST_LIST")
def mission_request_list(ap: Autopilot, msg: Any) -> None:
    if for_us(ap, msg):
        ap.mission.protocol.on_request_list(msg)


@handles("MISSION_REQUEST_INT")
def mission_request_int(ap: Autopilot, msg: Any) -> None:
    if for_us(ap, msg):
        ap.mission.protocol.on_request(msg)


@handles("MISSION_REQUEST")
def mission_request(ap: Autopilot, msg: Any) -> None:
    if for_us(ap, msg):
        ap.mission.protocol.on_request(msg)


@handles("MISSION_CLEAR_ALL")
def mission_clear_all(ap: Autopilot, msg: Any) -> None:
    if for_us(ap, msg):
        ap.mission.protocol.on_clear_all(msg)


@handles("MISSION_SET_CURRENT")
def mission_set_current(ap: Autopilot, msg: Any) -> None:
    """Deprecated in favour of DO_SET_MISSION_CURRENT, still sent by MAVProxy and older QGC:
    answered with MISSION_CURRENT either way (unchanged, plus a STATUSTEXT, when refused)."""
    if not for_us(ap, msg):
        return
    service = ap.mission
    if service.store.set_current(int(msg.seq)):
        service.executor.jump()
    else:
        ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, f"set current refused: no mission item {msg.seq}")
    service.force_current = True


@handles("MISSION_ACK")
def mission_ack(ap: Autopilot, msg: Any) -> None:
    """The end of a download; the vehicle keeps no download state, so nothing to do."""
