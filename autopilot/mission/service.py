"""Missions, RTL, orbit and reposition wired into the autopilot.

The Autopilot owns one MissionService. It holds the mission store, the mission protocol
and the AUTO.MISSION executor, registers the entries of AUTO.MISSION and AUTO.RTL with the
commander, and on each tick runs the protocol's time-outs and sends MISSION_CURRENT as soon
as what it says changes (the 1 Hz stream is in autopilot/mission/telemetry.py).
Importing this module registers the mission message handlers, commands and stream.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from autopilot.commander import ACCEPTED, DENIED
from autopilot.mission import commands, handlers, telemetry  # noqa: F401  (fill the registries)
from autopilot.mission.circle_mode import CircleMode
from autopilot.mission.executor import MissionExecutor
from autopilot.mission.items import WireItem
from autopilot.mission.plan import PlanLimits, Step, parse_upload_item
from autopilot.mission.protocol import MissionProtocol
from autopilot.mission.rtl import Destination, ReturnToLaunch, home_destination
from autopilot.mission.store import MissionStore
from autopilot.modes import FlightMode
from autopilot.types import VehicleState
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot

DEFAULT_RTL_MIN_ALTITUDE_M = 3.0
DEFAULT_ACCEPTANCE_RADIUS_M = 0.2


class MissionService:
    def __init__(self, ap: Autopilot) -> None:
        self.ap = ap
        guidance = ap.airframe.autopilot.guidance
        self.rtl_min_altitude_m = float(guidance.get("rtl_min_altitude_m", DEFAULT_RTL_MIN_ALTITUDE_M))
        self.acceptance_radius_m = float(guidance.get("acceptance_radius_m", DEFAULT_ACCEPTANCE_RADIUS_M))
        self.max_accel_m_s2 = float(guidance["max_accel_m_s2"])
        self.store = MissionStore()
        commander = ap.commander
        self.executor = MissionExecutor(self.store, commander, ap.gcs.statustext, self._reached,
                                        self.rtl_min_altitude_m)
        self.protocol = MissionProtocol(self.store, ap.gcs.send, ap.gcs.statustext, self.validate,
                                        lambda: self.executor.on_new_mission(ap.t),
                                        home_item=self.ardupilot_home_item,
                                        old_requests=lambda msg: ap.mode_styles.speaks_ardupilot(msg))
        commander.mode_entries[FlightMode.AUTO_MISSION] = self.executor.enter
        commander.mode_entries[FlightMode.AUTO_RTL] = self.enter_rtl
        # CIRCLE on a hovering airframe (circle motion, registered after this, replaces it where it cannot hover)
        self.circle_mode = CircleMode(commander, guidance)
        commander.mode_entries[FlightMode.ORBIT] = self.circle_mode.enter
        self._sent: tuple[int, ...] | None = None
        self.force_current = False
        # where a return lands: home, or the nearest rally point once mission/rally.py is wired in
        self.rtl_destination: Callable[[VehicleState], Destination] = home_destination

    def ardupilot_home_item(self, msg: Any) -> WireItem | None:
        """ArduPilot's missions begin with home, item 0, never flown, and so are never empty: DroneKit's
        ``commands`` asks for item 0 even of an empty mission and waited for it for ever (``commands.download()``
        timed out); its ``clear()`` keeps that item for the upload, which brings it back as ArduPilot's home item
        (plan.HomeItem). A station speaking ArduPilot's gets it as the empty mission's only item. (Only then: put
        ahead of a PX4 station's mission, every item's number would differ between the two stations, in
        MISSION_CURRENT and MISSION_SET_CURRENT too.)"""
        if not self.ap.mode_styles.speaks_ardupilot(msg):
            return None
        lat, lon, alt = self.ap.home
        return WireItem(0, ml.MAV_FRAME_GLOBAL, ml.MAV_CMD_NAV_WAYPOINT, 1, (0.0, 0.0, 0.0, 0.0), lat, lon, alt)

    @property
    def limits(self) -> PlanLimits:
        caps = self.ap.airframe.capabilities
        return PlanLimits(self.ap.home, self.ap.navigator.max_tilt, self.max_accel_m_s2, self.acceptance_radius_m,
                          caps.no_hover_reason, caps.independent_attitude)

    def validate(self, item: WireItem) -> Step:
        return parse_upload_item(item, self.limits)

    def enter_rtl(self, state: VehicleState, t: float) -> tuple[int, str]:
        commander = self.ap.commander
        if not commander.status.flying:
            return DENIED, "RTL refused: not flying"
        rtl = ReturnToLaunch(commander, self.rtl_min_altitude_m, self.ap.gcs.statustext, self.rtl_destination(state))
        rtl.start(state)
        commander.activity = rtl
        return ACCEPTED, ""

    def _reached(self, seq: int) -> None:
        self.ap.gcs.send(ml.MAVLink_mission_item_reached_message(seq))

    # --- MISSION_CURRENT --------------------------------------------------------------------

    def mission_state(self) -> int:
        store = self.store
        if not store.items:
            return ml.MISSION_STATE_NO_MISSION
        if store.complete:
            return ml.MISSION_STATE_COMPLETE
        if self.executor.active:
            return ml.MISSION_STATE_ACTIVE
        if store.started:
            return ml.MISSION_STATE_PAUSED
        return ml.MISSION_STATE_NOT_STARTED

    def current_fields(self) -> tuple[int, int, int, int]:
        in_mission = self.ap.commander.status.mode == FlightMode.AUTO_MISSION
        return (self.store.current, len(self.store), self.mission_state(), 1 if in_mission else 2)

    def mission_current_message(self) -> Any:
        fields = self.current_fields()
        self._sent = fields
        return ml.MAVLink_mission_current_message(*fields)

    def tick(self, t: float) -> None:
        self.protocol.tick(t)
        if self.force_current or self.current_fields() != self._sent:
            self.force_current = False
            self.ap.gcs.send(self.mission_current_message())
