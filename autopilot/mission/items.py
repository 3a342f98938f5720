"""Mission items as they travel: one record for MISSION_ITEM and MISSION_ITEM_INT.

`WireItem` keeps what the ground station sent (frame, command, params) with x/y as plain
floats: degrees in global frames, metres in local ones. MISSION_ITEM_INT scales them by
1e7 (global) or 1e4 (local) on the wire; the conversion is done here once, so a mission
downloads exactly as it was uploaded, in either message.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from mavlink_dialect import mavlink as ml

GLOBAL_FRAMES = frozenset({
    ml.MAV_FRAME_GLOBAL, ml.MAV_FRAME_GLOBAL_INT, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
})
RELATIVE_ALT_FRAMES = frozenset({ml.MAV_FRAME_GLOBAL_RELATIVE_ALT, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT})
LOCAL_FRAMES = frozenset({ml.MAV_FRAME_LOCAL_NED})
INT_SCALE_GLOBAL = 1e7
INT_SCALE_LOCAL = 1e4


class WireItem(NamedTuple):
    seq: int
    frame: int
    command: int
    autocontinue: int
    params: tuple[float, float, float, float]
    x: float  # degrees (global frames) or metres (local frames) or a plain number (others)
    y: float
    z: float


def _scale(frame: int) -> float:
    if frame in GLOBAL_FRAMES:
        return INT_SCALE_GLOBAL
    if frame in LOCAL_FRAMES:
        return INT_SCALE_LOCAL
    return 1.0


def from_message(msg: Any) -> WireItem:
    """A WireItem from MISSION_ITEM_INT or MISSION_ITEM."""
    frame = int(msg.frame)
    if msg.get_type() == "MISSION_ITEM_INT":
        s = _scale(frame)
        x, y = int(msg.x) / s, int(msg.y) / s
    else:
        x, y = float(msg.x), float(msg.y)
    params = (float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4))
    return WireItem(int(msg.seq), frame, int(msg.command), int(msg.autocontinue), params, x, y, float(msg.z))


def _int32(v: float) -> int:
    if v != v:  # NaN cannot travel in an int field
        return 0
    return max(-(2**31), min(2**31 - 1, int(round(v))))


def to_message(item: WireItem, target: tuple[int, int], current: bool, as_int: bool,
               mission_type: int = ml.MAV_MISSION_TYPE_MISSION) -> Any:
    """MISSION_ITEM_INT (as_int) or MISSION_ITEM for a download."""
    p1, p2, p3, p4 = item.params
    common = (target[0], target[1], item.seq, item.frame, item.command, int(current), item.autocontinue,
              p1, p2, p3, p4)
    if as_int:
        s = _scale(item.frame)
        return ml.MAVLink_mission_item_int_message(*common, _int32(item.x * s), _int32(item.y * s), item.z,
                                                   mission_type)
    return ml.MAVLink_mission_item_message(*common, item.x, item.y, item.z, mission_type)


COMMAND_NAMES = {v: k for k, v in vars(ml).items() if k.startswith("MAV_CMD_") and isinstance(v, int)
                 and not k.endswith("ENUM_END")}


def command_name(command: int) -> str:
    return COMMAND_NAMES.get(command, str(command)).removeprefix("MAV_CMD_")
