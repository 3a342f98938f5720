"""Rally points (mission type RALLY: QGC's Plan "Rally", MAVProxy's rally module, MAVSDK's mission_raw
``upload_rally_points``): safe places a return may land at instead of home. They were refused ("rally points:
empty, uploads refused").

The return goes to the nearest of home and the rally points, measured from where it starts, as PX4's RTL_TYPE 0
("home or the closest rally point") and ArduCopter's rally points do: climb to the return altitude, fly across
at it, land at the point. Every return takes it: the RTL mode (a ground station's, the failsafes', GF_ACTION's),
a mission's RETURN_TO_LAUNCH item, and the circle motion of the airframe that cannot hover, which returns on its
circle about the point and lands there. HOME_POSITION stays home: a rally point is where to land, not a new home.

Items: MAV_CMD_NAV_RALLY_POINT (5100) in a global frame (GLOBAL, GLOBAL_RELATIVE_ALT, and their _INT twins),
latitude and longitude within MAX_RANGE_M of home, at most MAX_RALLY_POINTS. The point's altitude is kept for the
download and not flown (the ground is the ground plane here; the return altitude is RTL's own), as PX4 flies its
safe points. A point outside the geofence, as the fence is when the return starts, is passed over. Each item is
checked on arrival, with the reason for a refusal; the previous points stay. The protocol is the mission's
(mission/protocol.py), one transfer of any type at a time; MISSION_CLEAR_ALL with
RALLY or ALL clears them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from autopilot.gcs.tick_hooks import tick_hook
from autopilot.mission.fence import global_point_ne
from autopilot.mission.items import WireItem
from autopilot.mission.plan import ItemRejected, command_name
from autopilot.mission.protocol import MissionProtocol
from autopilot.mission.rtl import Destination
from autopilot.types import VehicleState
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot

MAX_RALLY_POINTS = 20
MAX_RANGE_M = 10_000.0  # from home


@dataclass
class RallyStore:
    """The points as uploaded (for downloads) and as (north, east) about home; the mission protocol's store."""

    items: list[WireItem] = field(default_factory=list)
    steps: list[tuple[float, float]] = field(default_factory=list)
    current: int = 0

    def __len__(self) -> int:
        return len(self.items)

    def replace(self, items: list[WireItem], steps: list[tuple[float, float]]) -> None:
        self.items, self.steps = list(items), list(steps)

    def clear(self) -> None:
        self.replace([], [])


def parse_rally_item(item: WireItem, home: tuple[float, float, float]) -> tuple[float, float]:
    """One uploaded rally point: its (north, east) about home (ItemRejected with the MAV_MISSION_RESULT and why)."""
    where = f"rally item {item.seq} ({command_name(item.command)})"
    if item.command != ml.MAV_CMD_NAV_RALLY_POINT:
        raise ItemRejected(ml.MAV_MISSION_UNSUPPORTED, f"{where}: not a rally point")
    point = global_point_ne(item, home, where, MAX_RANGE_M)  # (a fence item's checks: frame, lat / lon, range)
    if not math.isfinite(item.z):
        raise ItemRejected(ml.MAV_MISSION_INVALID_PARAM7, f"{where}: no altitude")
    return point


class RallyPoints:
    """The uploaded rally points and where a return goes; wires itself into every return (module text)."""

    def __init__(self, ap: Autopilot) -> None:
        self.ap = ap
        self.store = RallyStore()
        self.protocol = MissionProtocol(self.store, ap.gcs.send, ap.gcs.statustext,
                                        lambda item: parse_rally_item(item, ap.home), lambda: None,
                                        mission_type=ml.MAV_MISSION_TYPE_RALLY, label="rally points",
                                        max_items=MAX_RALLY_POINTS)
        ap.mission.rtl_destination = self.destination
        ap.mission.executor.rtl_destination = self.destination
        if ap.circles is not None:
            ap.circles.rtl_destination = self.destination

    def destination(self, state: VehicleState) -> Destination:
        """The nearest of home and the rally points to the vehicle, and its name for the announcement. A point the
        geofence guards against as it is now is passed over (ArduPilot's AP_Rally drops those too): a return there
        would breach it, and GF_ACTION 4 would stop the motors in the air."""
        n, e, d = state.pos_ned
        fence = self.ap.fence
        guarded = fence.guards()
        best, name = (0.0, 0.0), "home"
        best_d = math.hypot(n, e)
        for i, (pn, pe) in enumerate(self.store.steps):
            dist = math.hypot(n - pn, e - pe)
            if dist < best_d and not (guarded and fence.violation((pn, pe, d))):
                best, name, best_d = (pn, pe), f"rally point {i + 1}", dist
        return best, name


@tick_hook
def rally_transfer_tick(ap: Autopilot) -> None:
    """An upload's re-requests and time-out (mission/protocol.py): a lost item is asked again, a silent station's
    upload cancelled, and the one-transfer-at-a-time rule frees the other types again."""
    if ap.rally.protocol.upload is not None:
        ap.rally.protocol.tick(ap.t)
