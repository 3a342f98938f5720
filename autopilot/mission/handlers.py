"""Mission-protocol messages into the ground-station handler table (autopilot/gcs/handlers.py), each to the
protocol of its mission_type: the mission's, the geofence's (mission/fence.py) or the rally points'
(mission/rally.py)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from autopilot.gcs.guided import GUIDED_WAYPOINT, guided_waypoint
from autopilot.gcs.handlers import for_us, handles
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot
    from autopilot.mission.protocol import MissionProtocol


def protocol_for(ap: Autopilot, msg: Any) -> MissionProtocol:
    kind = int(msg.mission_type)
    if kind == ml.MAV_MISSION_TYPE_FENCE:
        return ap.fence.protocol
    if kind == ml.MAV_MISSION_TYPE_RALLY:
        return ap.rally.protocol
    return ap.mission.protocol


@handles("MISSION_COUNT")
def mission_count(ap: Autopilot, msg: Any) -> None:
    if not for_us(ap, msg):
        return
    protocol = protocol_for(ap, msg)
    if int(msg.mission_type) in (ml.MAV_MISSION_TYPE_MISSION, ml.MAV_MISSION_TYPE_FENCE, ml.MAV_MISSION_TYPE_RALLY):
        for other in (ap.mission.protocol, ap.fence.protocol, ap.rally.protocol):
            if other is not protocol and other.upload is not None:
                # one transfer at a time, as PX4: an upload of another type is under way
                ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, f"{protocol.label} upload refused: a {other.label} "
                                  "upload is under way")
                ap.gcs.send(ml.MAVLink_mission_ack_message(msg.get_srcSystem(), msg.get_srcComponent(),
                                                           ml.MAV_MISSION_DENIED, int(msg.mission_type)))
                return
    protocol.on_count(msg, ap.t)


@handles("MISSION_ITEM_INT")
def mission_item_int(ap: Autopilot, msg: Any) -> None:
    if for_us(ap, msg):
        _item(ap, msg)


@handles("MISSION_ITEM")
def mission_item(ap: Autopilot, msg: Any) -> None:
    if for_us(ap, msg):
        _item(ap, msg)


def _item(ap: Autopilot, msg: Any) -> None:
    if int(msg.current) == GUIDED_WAYPOINT and int(msg.mission_type) == ml.MAV_MISSION_TYPE_MISSION:
        # ArduPilot's "fly there", not part of an upload (a mission item's meaning only)
        guided_waypoint(ap, msg)
    else:
        protocol_for(ap, msg).on_item(msg, ap.t)


@handles("MISSION_REQUEST_LIST")
def mission_request_list(ap: Autopilot, msg: Any) -> None:
    if for_us(ap, msg):
        protocol_for(ap, msg).on_request_list(msg)


@handles("MISSION_REQUEST_INT")
def mission_request_int(ap: Autopilot, msg: Any) -> None:
    if for_us(ap, msg):
        protocol_for(ap, msg).on_request(msg)


@handles("MISSION_REQUEST")
def mission_request(ap: Autopilot, msg: Any) -> None:
    if for_us(ap, msg):
        protocol_for(ap, msg).on_request(msg)


@handles("MISSION_CLEAR_ALL")
def mission_clear_all(ap: Autopilot, msg: Any) -> None:
    if for_us(ap, msg):
        kind = int(msg.mission_type)
        if kind in (ml.MAV_MISSION_TYPE_FENCE, ml.MAV_MISSION_TYPE_ALL):
            ap.fence.protocol.on_clear_all(msg, ack=kind == ml.MAV_MISSION_TYPE_FENCE)
        if kind in (ml.MAV_MISSION_TYPE_RALLY, ml.MAV_MISSION_TYPE_ALL):
            ap.rally.protocol.on_clear_all(msg, ack=kind == ml.MAV_MISSION_TYPE_RALLY)
        if kind not in (ml.MAV_MISSION_TYPE_FENCE, ml.MAV_MISSION_TYPE_RALLY):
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
