"""The ground-station side of the mission protocol, on a GroundStation: upload, download, clear, fly.

Uploads answer the vehicle's MISSION_REQUEST_INT (or MISSION_REQUEST) for whichever item it
asks, as often as it asks; the vehicle drives re-requests. Our own time-outs (wall clock,
1.5 s, 5 retries as the protocol says) only cover a lost MISSION_COUNT or final ACK.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from gcs_tools.client import GcsError, GroundStation
from gcs_tools.mission_file import PlanItem
from mavlink_dialect import mavlink as ml

TIMEOUT_S = 1.5
RETRIES = 5
PX4_MISSION = (4, 4)
MISSION_RESULTS = {v: k.removeprefix("MAV_MISSION_") for k, v in vars(ml).items()
                   if k.startswith("MAV_MISSION_") and isinstance(v, int) and not k.startswith("MAV_MISSION_TYPE")}
GLOBAL_FRAMES = {ml.MAV_FRAME_GLOBAL, ml.MAV_FRAME_GLOBAL_INT, ml.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                 ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}


class MissionInbox:
    """Collects the mission messages the vehicle sends to a GroundStation."""

    TYPES = {"MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK", "MISSION_COUNT", "MISSION_ITEM_INT",
             "MISSION_ITEM", "MISSION_ITEM_REACHED", "MISSION_CURRENT"}

    def __init__(self, gs: GroundStation) -> None:
        self.gs = gs
        self.queue: deque[Any] = deque()
        self.reached: list[int] = []
        gs.listeners.append(self._on)

    def _on(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind not in self.TYPES or msg.get_srcSystem() != self.gs.target_system:
            return
        if kind == "MISSION_ITEM_REACHED":
            self.reached.append(int(msg.seq))
        elif kind != "MISSION_CURRENT":
            self.queue.append(msg)

    def next(self, timeout_s: float, accept: Callable[[Any], bool]) -> Any | None:
        deadline = time.monotonic() + timeout_s
        while True:
            while self.queue:
                msg = self.queue.popleft()
                if accept(msg):
                    return msg
            if time.monotonic() > deadline:
                return None
            self.gs.pump(0.02)

    def close(self) -> None:
        self.gs.listeners.remove(self._on)


def item_message(gs: GroundStation, seq: int, item: PlanItem, as_int: bool,
                 mission_type: int = ml.MAV_MISSION_TYPE_MISSION) -> Any:
    p1, p2, p3, p4 = item.params
    args = (gs.target_system, gs.target_component, seq, item.frame, item.command, int(seq == 0), item.autocontinue,
            p1, p2, p3, p4)
    if not as_int:
        return ml.MAVLink_mission_item_message(*args, item.x, item.y, item.z, mission_type)
    scale = 1e7 if item.frame in GLOBAL_FRAMES else 1e4 if item.frame == ml.MAV_FRAME_LOCAL_NED else 1.0
    x, y = (0 if math.isnan(v) else int(round(v * scale)) for v in (item.x, item.y))
    return ml.MAVLink_mission_item_int_message(*args, x, y, item.z, mission_type)


def _ack_error(gs: GroundStation, what: str, code: int) -> GcsError:
    reason = gs.statustexts[-1] if gs.statustexts else ""
    return GcsError(f"{what}: {MISSION_RESULTS.get(code, code)} {reason}".strip())


def upload(gs: GroundStation, items: list[PlanItem], force_item_messages: bool = False,
           mission_type: int = ml.MAV_MISSION_TYPE_MISSION) -> None:
    """Upload items (MISSION_ITEM_INT, or MISSION_ITEM with force_item_messages) of a mission, or of a geofence
    (mission_type FENCE); raises on refusal."""
    inbox = MissionInbox(gs)
    try:
        def send_count() -> None:
            gs.conn.mav.mission_count_send(gs.target_system, gs.target_component, len(items), mission_type)

        gs.statustexts.clear()
        send_count()
        retries = 0
        while True:
            msg = inbox.next(TIMEOUT_S, lambda m: m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST",
                                                                     "MISSION_ACK"))
            if msg is None:
                retries += 1
                if retries > RETRIES:
                    raise GcsError("mission upload: no answer from the vehicle")
                send_count()
                continue
            retries = 0
            if msg.get_type() == "MISSION_ACK":
                if msg.type != ml.MAV_MISSION_ACCEPTED:
                    raise _ack_error(gs, "mission upload refused", int(msg.type))
                return
            seq = int(msg.seq)
            if not 0 <= seq < len(items):
                raise GcsError(f"mission upload: vehicle asked for item {seq} of {len(items)}")
            as_int = msg.get_type() == "MISSION_REQUEST_INT" and not force_item_messages
            gs.conn.mav.send(item_message(gs, seq, items[seq], as_int, mission_type))
    finally:
        inbox.close()


def _is_item(seq: int) -> Callable[[Any], bool]:
    return lambda m: m.get_type() == "MISSION_ITEM_INT" and int(m.seq) == seq


def download(gs: GroundStation, mission_type: int = ml.MAV_MISSION_TYPE_MISSION) -> list[PlanItem]:
    inbox = MissionInbox(gs)
    try:
        count_msg = None
        for _ in range(RETRIES):
            gs.conn.mav.mission_request_list_send(gs.target_system, gs.target_component, mission_type)
            count_msg = inbox.next(TIMEOUT_S, lambda m: m.get_type() == "MISSION_COUNT")
            if count_msg is not None:
                break
        if count_msg is None:
            raise GcsError("mission download: no MISSION_COUNT from the vehicle")
        items: list[PlanItem] = []
        for seq in range(int(count_msg.count)):
            got = None
            for _ in range(RETRIES):
                gs.conn.mav.mission_request_int_send(gs.target_system, gs.target_component, seq, mission_type)
                got = inbox.next(TIMEOUT_S, _is_item(seq))
                if got is not None:
                    break
            if got is None:
                raise GcsError(f"mission download: item {seq} never came")
            scale = 1e7 if got.frame in GLOBAL_FRAMES else 1e4 if got.frame == ml.MAV_FRAME_LOCAL_NED else 1.0
            items.append(PlanItem(int(got.frame), int(got.command), (got.param1, got.param2, got.param3, got.param4),
                                  got.x / scale, got.y / scale, got.z, int(got.autocontinue)))
        gs.conn.mav.mission_ack_send(gs.target_system, gs.target_component, ml.MAV_MISSION_ACCEPTED, mission_type)
        return items
    finally:
        inbox.close()


def clear(gs: GroundStation, mission_type: int = ml.MAV_MISSION_TYPE_MISSION) -> None:
    inbox = MissionInbox(gs)
    try:
        for _ in range(RETRIES):
            gs.conn.mav.mission_clear_all_send(gs.target_system, gs.target_component, mission_type)
            ack = inbox.next(TIMEOUT_S, lambda m: m.get_type() == "MISSION_ACK")
            if ack is not None:
                if ack.type != ml.MAV_MISSION_ACCEPTED:
                    raise _ack_error(gs, "mission clear refused", int(ack.type))
                return
        raise GcsError("mission clear: no MISSION_ACK from the vehicle")
    finally:
        inbox.close()


def fly(gs: GroundStation, timeout_s: float, progress: Callable[[str], None] = print) -> None:
    """Arm, switch to AUTO.MISSION and follow MISSION_CURRENT / MISSION_ITEM_REACHED until the
    mission is complete (and, if it landed, the vehicle has disarmed)."""
    inbox = MissionInbox(gs)
    try:
        def has_mission() -> bool:
            cur = gs.latest.get("MISSION_CURRENT")
            return cur is not None and cur.total > 0

        try:  # MISSION_CURRENT comes at 1 Hz and right after an upload
            gs.wait_until(has_mission, 2.0, "a mission on the vehicle")
        except GcsError as e:
            raise GcsError("the vehicle has no mission (upload one first)") from e
        if not gs.armed:
            gs.arm()
        gs.set_mode(*PX4_MISSION)
        shown = {"seq": -1, "reached": 0}

        def report() -> None:
            cur = gs.latest["MISSION_CURRENT"]
            if cur.seq != shown["seq"]:
                shown["seq"] = cur.seq
                progress(f"t {gs.t:7.2f}  current item {cur.seq} of {cur.total}")
            for seq in inbox.reached[shown["reached"]:]:
                progress(f"t {gs.t:7.2f}  reached item {seq}")
            shown["reached"] = len(inbox.reached)

        started = {"seen": False}  # a COMPLETE from the previous run must not end this one

        def done() -> bool:
            cur = gs.latest["MISSION_CURRENT"]
            if cur.mission_state == ml.MISSION_STATE_ACTIVE:
                started["seen"] = True
            if cur.mission_state != ml.MISSION_STATE_COMPLETE or not started["seen"]:
                return False
            return gs.px4_mode != PX4_MISSION or (not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND)

        gs.wait_until(done, timeout_s, "the mission to complete", report)
        report()
    finally:
        inbox.close()
