"""The MAVLink mission microservice, vehicle side, for one mission_type (MISSION; FENCE: mission/fence.py; RALLY:
mission/rally.py).

Upload (the vehicle requests): MISSION_COUNT -> MISSION_REQUEST_INT(i) -> MISSION_ITEM_INT
... -> MISSION_ACK. An item with the wrong seq is dropped and the expected one re-requested
at once; a request not answered within REQUEST_TIMEOUT_S is sent again, up to MAX_RETRIES
times, then the upload is cancelled. All on the autopilot clock (sim time in lockstep).
Each item is validated on arrival: the first bad one ends the upload with its error code
and a STATUSTEXT; the previous mission stays. A client that sends MISSION_ITEM is answered
with MISSION_REQUEST from then on. A station for which ``old_requests`` holds (one speaking ArduPilot's) is
asked with MISSION_REQUEST from the start, as ArduPilot asks: DroneKit answers nothing else (its
``commands.upload()`` timed out), MAVProxy answers either with MISSION_ITEM_INT. Either item type is taken
in reply. Where even the first item does not come after two retries, the later ones alternate the two forms
(a modern station taken for an ArduPilot one). MISSION_COUNT 0 clears.

Download (the ground station requests): MISSION_REQUEST_LIST -> MISSION_COUNT, then each
MISSION_REQUEST_INT / MISSION_REQUEST is answered from the stored mission. The ground
station drives retries there, so the vehicle keeps no download state. ``home_item`` may give the station
asking an item 0 of an empty mission (ArduPilot's home: mission/service.py).

An instance serves one mission_type (mission/handlers.py routes by it); a message of another type gets that
type's empty answer (0 items, an upload UNSUPPORTED). ``validate_all`` checks a whole upload once its last item
arrived (a fence's polygons), before it replaces the stored one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from autopilot.mission.items import WireItem, from_message, to_message
from autopilot.mission.plan import ItemRejected
from autopilot.mission.store import MAX_ITEMS
from mavlink_dialect import mavlink as ml

REQUEST_TIMEOUT_S = 0.25  # per item, as the mission protocol specifies
MAX_RETRIES = 5

Send = Callable[[Any], None]
Notify = Callable[[int, str], None]
Validate = Callable[[WireItem], Any]  # a mission's Step, a fence's FencePoint
ValidateAll = Callable[[list[Any]], object]  # raises ItemRejected
Peer = tuple[int, int]


@dataclass
class Upload:
    peer: Peer
    count: int
    use_int: bool = True
    items: list[WireItem] = field(default_factory=list)
    steps: list[Any] = field(default_factory=list)
    last_request_t: float = 0.0
    retries: int = 0
    either_form: bool = False  # asked the old way for ArduPilot's sake: may try the other before any item came


def peer_of(msg: Any) -> Peer:
    return (int(msg.get_srcSystem()), int(msg.get_srcComponent()))


class MissionProtocol:
    def __init__(self, store: Any, send: Send, notify: Notify, validate: Validate,
                 on_new_mission: Callable[[], None], mission_type: int = ml.MAV_MISSION_TYPE_MISSION,
                 label: str = "mission", validate_all: ValidateAll | None = None, max_items: int = MAX_ITEMS,
                 home_item: Callable[[Any], WireItem | None] | None = None,
                 old_requests: Callable[[Any], bool] | None = None) -> None:
        """store: a MissionStore, or any with items, current, len, replace(items, steps) and clear().
        home_item: for a download request while the mission is empty, an item 0 to give that station (None:
        none, the empty mission). old_requests: whether the upload that this MISSION_COUNT starts is asked
        with MISSION_REQUEST (see the module text)."""
        self.store = store
        self.home_item = home_item
        self.old_requests = old_requests
        self.max_items = max_items
        self.mission_type = mission_type
        self.label = label
        self.validate_all = validate_all
        self.send = send
        self.notify = notify
        self.validate = validate
        self.on_new_mission = on_new_mission
        self.upload: Upload | None = None
        self._last_done: tuple[Peer, int] | None = None  # (peer, count) of the last finished upload
        self.rerequests = 0
        self.timeouts = 0

    # --- replies --------------------------------------------------------------------------

    def _ack(self, peer: Peer, result: int, mission_type: int | None = None) -> None:
        mtype = self.mission_type if mission_type is None else mission_type
        self.send(ml.MAVLink_mission_ack_message(peer[0], peer[1], result, mtype))

    def _request(self, up: Upload, t: float) -> None:
        seq = len(up.items)
        up.last_request_t = t
        if up.use_int:
            self.send(ml.MAVLink_mission_request_int_message(up.peer[0], up.peer[1], seq, self.mission_type))
        else:
            self.send(ml.MAVLink_mission_request_message(up.peer[0], up.peer[1], seq, self.mission_type))

    # --- upload -----------------------------------------------------------------------------

    def on_count(self, msg: Any, t: float) -> None:
        peer = peer_of(msg)
        mtype = int(msg.mission_type)
        if mtype != self.mission_type:
            self.notify(ml.MAV_SEVERITY_WARNING,
                        f"mission type {mtype} unsupported (missions, geofences and rally points only)")
            self._ack(peer, ml.MAV_MISSION_UNSUPPORTED, mtype)
            return
        if self.upload is not None and self.upload.peer != peer:
            self.notify(ml.MAV_SEVERITY_WARNING, f"{self.label} refused: another upload in progress")
            self._ack(peer, ml.MAV_MISSION_DENIED)
            return
        count = int(msg.count)
        self._last_done = None  # a new upload: an ACK repeated from here on would be of an old one
        if count > self.max_items:
            self.upload = None
            self.notify(ml.MAV_SEVERITY_WARNING, f"{self.label} refused: {count} items, at most {self.max_items}")
            self._ack(peer, ml.MAV_MISSION_NO_SPACE)
            return
        if count == 0:
            self.upload = None
            self.store.clear()
            self.on_new_mission()
            self._ack(peer, ml.MAV_MISSION_ACCEPTED)
            return
        # a repeated MISSION_COUNT (our first request was lost) restarts the upload
        old = self.old_requests is not None and self.old_requests(msg)
        self.upload = Upload(peer, count, use_int=not old, either_form=old)
        self._request(self.upload, t)

    def on_item(self, msg: Any, t: float) -> None:
        if int(msg.mission_type) != self.mission_type:
            return
        peer = peer_of(msg)
        up = self.upload
        if up is None or up.peer != peer:
            if self._last_done == (peer, int(msg.seq) + 1):  # our final ACK was lost: repeat it
                self._ack(peer, ml.MAV_MISSION_ACCEPTED)
            return
        if msg.get_type() == "MISSION_ITEM":
            up.use_int = False  # an old client: speak MISSION_REQUEST to it
        up.either_form = False
        expected = len(up.items)
        seq = int(msg.seq)
        if seq != expected:
            if seq > expected:  # one went missing or they arrive out of order: ask again now
                self.rerequests += 1
                self._request(up, t)
            return  # a duplicate of one we have: the timer re-requests if needed
        item = from_message(msg)
        try:
            step = self.validate(item)
        except ItemRejected as e:
            self.upload = None
            self.notify(ml.MAV_SEVERITY_WARNING, str(e))  # the reason first, then the result
            self._ack(peer, e.code)
            return
        up.items.append(item)
        up.steps.append(step)
        up.retries = 0
        if len(up.items) < up.count:
            self._request(up, t)
            return
        self.upload = None
        if self.validate_all is not None:
            try:
                self.validate_all(up.steps)
            except ItemRejected as e:
                self.notify(ml.MAV_SEVERITY_WARNING, str(e))
                self._ack(peer, e.code)
                return
        self.store.replace(up.items, up.steps)
        self._last_done = (peer, up.count)
        self._ack(peer, ml.MAV_MISSION_ACCEPTED)
        self.notify(ml.MAV_SEVERITY_INFO, f"{self.label} accepted: {up.count} items")
        self.on_new_mission()

    def tick(self, t: float) -> None:
        up = self.upload
        if up is None or t - up.last_request_t < REQUEST_TIMEOUT_S:
            return
        if up.retries >= MAX_RETRIES:
            self.upload = None
            self.timeouts += 1
            self.notify(ml.MAV_SEVERITY_WARNING, f"{self.label} upload timed out at item {len(up.items)}")
            self._ack(up.peer, ml.MAV_MISSION_OPERATION_CANCELLED)
            return
        up.retries += 1
        if up.either_form and up.retries > 2:
            up.use_int = not up.use_int
        self._request(up, t)

    # --- download, clear, current ------------------------------------------------------------

    def _home_for(self, msg: Any) -> WireItem | None:
        """The item 0 of an empty mission for this station, if any."""
        if self.home_item is None or len(self.store) or int(msg.mission_type) != self.mission_type:
            return None
        return self.home_item(msg)

    def on_request_list(self, msg: Any) -> None:
        peer = peer_of(msg)
        mtype = int(msg.mission_type)
        count = len(self.store) if mtype == self.mission_type else 0
        if self._home_for(msg) is not None:
            count = 1
        self.send(ml.MAVLink_mission_count_message(peer[0], peer[1], count, mtype))

    def on_request(self, msg: Any) -> None:
        peer = peer_of(msg)
        mtype = int(msg.mission_type)
        seq = int(msg.seq)
        as_int = msg.get_type() == "MISSION_REQUEST_INT"
        home = self._home_for(msg) if seq == 0 else None
        if home is not None:
            self.send(to_message(home, peer, False, as_int, self.mission_type))
            return
        if mtype != self.mission_type or not 0 <= seq < len(self.store):
            self._ack(peer, ml.MAV_MISSION_INVALID_SEQUENCE, mtype)
            return
        item = self.store.items[seq]
        current = seq == self.store.current and self.mission_type == ml.MAV_MISSION_TYPE_MISSION
        self.send(to_message(item, peer, current, as_int, self.mission_type))

    def on_clear_all(self, msg: Any, ack: bool = True) -> None:
        """Cleared when it names this type or ALL (then answered once, by the mission's: ack False here)."""
        peer = peer_of(msg)
        mtype = int(msg.mission_type)
        if mtype in (self.mission_type, ml.MAV_MISSION_TYPE_ALL):
            self.upload = None
            self._last_done = None
            self.store.clear()
            self.on_new_mission()
        if ack:
            self._ack(peer, ml.MAV_MISSION_ACCEPTED, mtype)
