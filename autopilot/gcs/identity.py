"""Who the vehicle is and what it speaks: AUTOPILOT_VERSION, PROTOCOL_VERSION, TIMESYNC, and the
quick refusals QGroundControl's connect sequence needs so it never waits for a time-out.

Capability bits are the truth: only what this build answers. MISSION_INT is reported once the
mission protocol's handlers are registered. There is no capability bit for MAVLink 2 signing
(MAV_PROTOCOL_CAPABILITY has none); FTP is not offered (see ftp.py).
"""

from __future__ import annotations

import hashlib
import re
from importlib import metadata
from typing import TYPE_CHECKING, Any

from autopilot.commander import ACCEPTED, UNSUPPORTED
from autopilot.gcs.commands import Params, command
from autopilot.gcs.handlers import HANDLERS, handles
from autopilot.gcs.on_request import on_request
from autopilot.gcs.telemetry import STREAMS
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot

MSG_ID_COMPONENT_INFORMATION = 395  # deprecated by COMPONENT_METADATA; neither is offered
MSG_ID_COMPONENT_METADATA = 397
MSG_ID_PROTOCOL_VERSION = 300

BASE_CAPABILITIES = (
    ml.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | ml.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | ml.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | ml.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | ml.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
)
MISSION_MESSAGES = ("MISSION_REQUEST_LIST", "MISSION_COUNT", "MISSION_ITEM_INT")
VERSION_TYPES = {"dev": ml.FIRMWARE_VERSION_TYPE_DEV, "a": ml.FIRMWARE_VERSION_TYPE_ALPHA,
                 "b": ml.FIRMWARE_VERSION_TYPE_BETA, "rc": ml.FIRMWARE_VERSION_TYPE_RC}


def capabilities() -> int:
    bits = BASE_CAPABILITIES
    if all(m in HANDLERS for m in MISSION_MESSAGES):
        # the mission protocol serves missions, geofences (mission/fence.py) and rally points (mission/rally.py);
        # QGC offers its GeoFence and Rally uploads by the last two bits
        bits |= (ml.MAV_PROTOCOL_CAPABILITY_MISSION_INT | ml.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                 | ml.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY)
    return bits


def package_version() -> str:
    try:
        return metadata.version("trirotor-sil")
    except metadata.PackageNotFoundError:
        return "0.0.0"


def encode_version(version: str) -> int:
    """'1.2.3' -> 0x01020300 | type (PX4's flight_sw_version layout: major minor patch type)."""
    m = re.match(r"^(\d+)(?:\.(\d+))?(?:\.(\d+))?(.*)$", version)
    if m is None:
        return 0
    major, minor, patch = (int(x or 0) & 0xFF for x in m.group(1, 2, 3))
    suffix = m.group(4).lstrip(".-+").lower()
    kind = next((v for k, v in VERSION_TYPES.items() if suffix.startswith(k)), ml.FIRMWARE_VERSION_TYPE_OFFICIAL)
    if suffix and kind == ml.FIRMWARE_VERSION_TYPE_OFFICIAL:
        kind = ml.FIRMWARE_VERSION_TYPE_DEV  # a local or unknown suffix is not an official release
    return (major << 24) | (minor << 16) | (patch << 8) | kind


def autopilot_version(ap: Autopilot) -> Any:
    uid = int.from_bytes(hashlib.sha256(f"trirotor-sil/{ap.airframe.name}/{ap.sysid}".encode()).digest()[:8],
                         "little")
    zeros8 = [0] * 8
    return ml.MAVLink_autopilot_version_message(capabilities(), encode_version(package_version()), 0, 0, 0,
                                                zeros8, zeros8, zeros8, 0, 0, uid)


def protocol_version(ap: Autopilot) -> Any:
    return ml.MAVLink_protocol_version_message(200, 100, 200, [0] * 8, [0] * 8)


@on_request(ml.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
def request_autopilot_version(ap: Autopilot, p: tuple[float, ...]) -> tuple[int, str, list[Any]]:
    return ACCEPTED, "", [autopilot_version(ap)]


@on_request(MSG_ID_PROTOCOL_VERSION)
def request_protocol_version(ap: Autopilot, p: tuple[float, ...]) -> tuple[int, str, list[Any]]:
    return ACCEPTED, "", [protocol_version(ap)]


@on_request(MSG_ID_COMPONENT_METADATA)
@on_request(MSG_ID_COMPONENT_INFORMATION)
def refuse_component_metadata(ap: Autopilot, p: tuple[float, ...]) -> tuple[int, str, list[Any]]:
    return UNSUPPORTED, "", []  # an expected probe: refuse quietly, no STATUSTEXT


@command(ml.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES)
def request_autopilot_capabilities(ap: Autopilot, p: Params) -> tuple[int, str]:
    ap.gcs_outbox.append(autopilot_version(ap))  # deprecated form of REQUEST_MESSAGE(148)
    return ACCEPTED, ""


@command(ml.MAV_CMD_REQUEST_PROTOCOL_VERSION)
def request_protocol_version_cmd(ap: Autopilot, p: Params) -> tuple[int, str]:
    ap.gcs_outbox.append(protocol_version(ap))
    return ACCEPTED, ""


@command(ml.MAV_CMD_GET_HOME_POSITION)
def get_home_position(ap: Autopilot, p: Params) -> tuple[int, str]:
    ap.gcs_outbox.append(STREAMS["HOME_POSITION"][1](ap))  # deprecated form of REQUEST_MESSAGE(242)
    return ACCEPTED, ""


@handles("TIMESYNC")
def timesync(ap: Autopilot, msg: Any) -> None:
    """A request (tc1 = 0) is answered with tc1 = our clock in ns (sim time in lockstep), ts1 echoed."""
    if int(msg.tc1) != 0:
        return  # an answer to someone else's request
    ap.gcs.send(ml.MAVLink_timesync_message(max(1, ap.time_usec * 1000), int(msg.ts1)))  # 0 would read as a request
