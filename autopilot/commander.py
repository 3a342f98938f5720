"""Commander: arming, flight modes, take-off / landing progress and failsafes.

Everything here runs on the autopilot clock (sim time in lockstep). Each request returns
an honest (MAV_RESULT, reason) pair; the reason goes out as STATUSTEXT when refused.
Offboard-stream loss is handled here; crash and flip detection, the uncontrollable vehicle
and ground-station link loss are in autopilot/failsafes.py, the estimator's checks (arming,
GPS and position loss) in autopilot/estimator_failsafe.py, both run from update().
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from airframes import Capabilities
from autopilot.estimator_failsafe import EstimatorFailsafe
from autopilot.failsafes import Failsafes, HealthView
from autopilot.guidance.goals import AttitudeGoal, PositionGoal
from autopilot.guidance.navigator import Navigator
from autopilot.modes import CIRCLE_ONLY_MODES, HOVER_MODES, IMPLEMENTED, FlightMode, mode_name
from autopilot.types import VehicleState

HOVERING = Capabilities(hover=True, independent_attitude=True, circle_motion=False, no_hover_reason="")

ACCEPTED, TEMPORARILY_REJECTED, DENIED, UNSUPPORTED, FAILED = 0, 1, 2, 3, 4

LANDED_SPEED_M_S = 0.15
LANDED_HEIGHT_M = 0.15
LANDED_CONFIRM_S = 0.5
OBSERVER_MIN_HEIGHT_M = 0.3
AUTO_DISARM_S = 10.0  # PX4's COM_DISARM_PRFLT and ArduCopter's DISARM_DELAY default


class Activity(Protocol):
    """Per-tick guidance logic of a mode that is more than a goal (mission, RTL, orbit)."""

    def update(self, t: float, state: VehicleState) -> None: ...


# Entry of a mode the commander does not fly itself (AUTO.MISSION, AUTO.RTL): checks the
# request, sets `activity` and returns (MAV_RESULT, reason); the commander then switches.
ModeEntry = Callable[[VehicleState, float], tuple[int, str]]


@dataclass
class CommanderStatus:
    armed: bool = False
    mode: FlightMode = FlightMode.AUTO_LOITER
    flying: bool = False  # motors producing lift under control (take-off started, not yet landed)


class Commander:
    def __init__(self, navigator: Navigator, guidance: dict[str, float], failsafe: dict[str, float],
                 rest_height_m: float, notify: Callable[[int, str], None],
                 capabilities: Capabilities = HOVERING) -> None:
        self.nav = navigator
        self.capabilities = capabilities
        self.status = CommanderStatus()
        self.takeoff_alt = float(guidance["takeoff_altitude_m"])
        self.takeoff_speed = float(guidance["takeoff_speed_m_s"])
        self.land_speed = float(guidance["land_speed_m_s"])
        self.offboard_timeout = float(failsafe["offboard_loss_timeout_s"])
        # armed on the ground this long without a take-off: disarm (PX4's COM_DISARM_PRFLT, ArduCopter's
        # DISARM_DELAY, both 10 s); 0: never
        self.auto_disarm_s = float(failsafe.get("disarm_preflight_s", AUTO_DISARM_S))
        self._armed_t = 0.0
        self.rest_height = rest_height_m
        self.notify = notify  # (severity, text) -> STATUSTEXT
        self.last_setpoint_t = -1e9
        self._landed_since: float | None = None
        self._takeoff_target_z = 0.0
        self.state: VehicleState | None = None
        self.landing = False  # descending to touchdown (AUTO.LAND, or the end of an RTL or a mission)
        self.activity: Activity | None = None
        # counts the accepted mode requests and holds (set_mode, hold): what a mode's owner saw last tells it
        # whether anyone asked for something else since (a pilot's LOITER: gcs/manual_control.py)
        self.mode_requests = 0
        # a return never climbs above this height above home (0: no limit): the geofence's GF_MAX_VER_DIST less
        # a margin (mission/fence.py), as PX4's RTL keeps inside the geofence's height
        self.return_ceiling_m = 0.0
        self.mode_entries: dict[FlightMode, ModeEntry] = {}
        self.guided = False  # OFFBOARD entered as ArduPilot's GUIDED (see set_mode)
        self.guided_climb = False  # a take-off flown in GUIDED, which stays GUIDED (ArduPilot's habit)
        # does the station being answered speak ArduPilot's modes (its refusals then name them as ArduCopter
        # does)? Asked when a refusal is worded; the Autopilot binds it to the ground-station message in hand
        self.ardupilot_names: Callable[[], bool] = lambda: False
        # GUIDED goto speeds (path, climb, descent; None: the navigator's defaults), by DO_CHANGE_SPEED
        self.guided_speeds: tuple[float | None, float | None, float | None] = (None, None, None)
        # the actuator-health monitor's verdict (None: no monitor); the Autopilot binds its HealthMonitor
        self.health: HealthView | None = None
        self.failsafes = Failsafes(self, failsafe)
        # the state estimator (None: none yet); the Autopilot binds it, again after an EST_TYPE change
        self.estimator: Any = None
        self.estimator_failsafe = EstimatorFailsafe(self)

    # --- queries -----------------------------------------------------------------------

    @property
    def armed(self) -> bool:
        return self.status.armed

    def height(self, state: VehicleState) -> float:
        """Height of the centre of mass above its resting height (m)."""
        return -state.pos_ned[2] - self.rest_height

    def observer_active(self, state: VehicleState) -> bool:
        return self.status.armed and self.status.flying and self.height(state) > OBSERVER_MIN_HEIGHT_M

    def touching_ground(self, state: VehicleState) -> bool:
        """Ground contact: the estimator says so, or the centre of mass is at the landing detector's height."""
        return state.on_ground or self.height(state) < LANDED_HEIGHT_M

    def offboard_stream_alive(self, t: float) -> bool:
        return t - self.last_setpoint_t <= self.offboard_timeout

    def refusal(self, mode: FlightMode) -> str:
        """Why this airframe cannot fly the mode ("" if it can): the airframe's capabilities decide. The modes are
        named as the asking station's autopilot names them (``ardupilot_names``: GUIDED, CIRCLE; else PX4's)."""
        ardupilot = self.ardupilot_names()
        name = mode_name(mode, ardupilot)
        if mode not in IMPLEMENTED:
            return f"mode {name} is not implemented"
        caps = self.capabilities
        circle = mode_name(FlightMode.ORBIT, ardupilot)
        if mode in HOVER_MODES and not caps.hover:
            return f"{name} refused: {caps.no_hover_reason}; it circles (DO_ORBIT, {circle})"
        if mode == FlightMode.AUTO_MISSION and not caps.hover:
            return f"{name} refused: {caps.no_hover_reason}; missions fly waypoints"
        if mode in CIRCLE_ONLY_MODES and not caps.circle_motion and mode not in self.mode_entries:
            return f"{name} refused: circle motion is for airframes that cannot hover; use DO_ORBIT"
        return ""

    def selectable(self, mode: FlightMode) -> bool:
        return not self.refusal(mode)

    # --- requests ----------------------------------------------------------------------

    def arm(self, t: float, force: bool = False) -> tuple[int, str]:
        """force (PX4's 21196, ArduPilot's 2989 in param2): the pre-arm checks (failsafes, actuator health, the
        estimator's readiness) skipped, as both autopilots do; a state estimate and being on the ground are still
        needed (armed, not flying is on the ground here: the motors stay stopped until a take-off)."""
        s = self.state
        if self.status.armed:
            return ACCEPTED, "already armed"
        if s is None:
            return TEMPORARILY_REJECTED, "arming refused: no state estimate yet"
        if self.height(s) > LANDED_HEIGHT_M and not s.on_ground:  # the gear's contact switch outranks
            return DENIED, "arming refused: not on the ground"    # a GPS height metres off at start-up
        if not force:
            why = self.failsafes.arming_refusal(s)
            if why:
                return DENIED, why
            why = self.estimator_failsafe.arming_refusal()
            if why:
                return TEMPORARILY_REJECTED, why  # the estimator gets there by itself: try again
        self.status.armed = True
        self.status.flying = False
        self._armed_t = t
        self.nav.reset(s)
        self.notify(6, "armed (forced: pre-arm checks skipped)" if force else "armed")
        return ACCEPTED, ""

    def disarm(self, t: float, force: bool = False) -> tuple[int, str]:
        if not self.status.armed:
            return ACCEPTED, "already disarmed"
        if self.status.flying and not force:
            return DENIED, "disarm refused: in the air (land first, or force)"
        self.status.armed = False
        self.status.flying = False
        self.notify(6, "disarmed")
        return ACCEPTED, ""

    def emergency_disarm(self, severity: int, text: str) -> None:
        """A failsafe's disarm, in the air or not: motors stop, the vehicle counts as on the ground, the
        activity (mission, RTL, circle) ends. Only a new arm command arms again."""
        st = self.status
        st.armed = False
        st.flying = False
        self.landing = False
        self.guided_climb = False
        self._landed_since = None
        self.activity = None
        self.nav.circle = None
        self.notify(severity, text)

    def gcs_heartbeat(self, t: float) -> None:
        """A ground station's HEARTBEAT (MAV_TYPE_GCS) arrived: the link-loss failsafe's input."""
        self.failsafes.gcs_heartbeat(t)

    def set_mode(self, mode: FlightMode, t: float, guided: bool = False) -> tuple[int, str]:
        result, reason = self._set_mode(mode, t, guided)
        if result == ACCEPTED:
            self.mode_requests += 1
        return result, reason

    def _set_mode(self, mode: FlightMode, t: float, guided: bool = False) -> tuple[int, str]:
        """guided: OFFBOARD as ArduPilot's GUIDED, which MAVProxy's `mode GUIDED` means: no setpoint
        stream needed first, a position target holds until the next one (no stream-loss failsafe),
        and being armed on the ground is no take-off (NAV_TAKEOFF is)."""
        if mode not in IMPLEMENTED:
            return UNSUPPORTED, self.refusal(mode)
        why = self.refusal(mode)
        if why:
            return DENIED, why
        s = self.state
        if s is None:
            return TEMPORARILY_REJECTED, "mode change refused: no state estimate yet"
        # the same mode again is no change, but for a take-off, and for a mission on the ground (landed at its
        # end or disarmed by a failsafe: started afresh, as MAVSDK's start_mission and QGC's MISSION_START mean)
        again = mode == FlightMode.AUTO_TAKEOFF or (mode == FlightMode.AUTO_MISSION and not self.status.flying)
        if mode == self.status.mode and not again:
            if mode == FlightMode.OFFBOARD and guided and not self.guided:
                self.guided = True  # an ArduPilot client asks for GUIDED while a PX4 one holds OFFBOARD
            return ACCEPTED, ""
        self.guided_climb = False
        if mode == FlightMode.OFFBOARD and not guided and not self.offboard_stream_alive(t):
            return DENIED, "offboard refused: stream setpoints first"
        if mode == FlightMode.AUTO_TAKEOFF:
            return self.takeoff(None, t)
        entry = self.mode_entries.get(mode)
        if entry is not None:
            landing_before, self.landing = self.landing, False  # an entry may start a landing itself
            result, reason = entry(s, t)
            if result == ACCEPTED:
                self.status.mode = mode
            else:
                self.landing = landing_before
            return result, reason
        self.activity = None
        if mode == FlightMode.AUTO_LAND and not self.status.flying:
            self.status.mode = mode
            return ACCEPTED, ""
        self.landing = False
        if mode in (FlightMode.AUTO_LOITER, FlightMode.POSCTL):
            self.nav.set_speed_limits(None)
            if self.status.flying:
                self.nav.hold_here(s)
        if mode == FlightMode.AUTO_LAND:
            self.begin_land(s)
        if mode == FlightMode.OFFBOARD:
            self.guided = guided
            self.nav.set_speed_limits(None)
        self.status.mode = mode
        return ACCEPTED, ""

    def hold(self, t: float, state: VehicleState | None = None, keep_goal: bool = False) -> None:
        """Hold where the vehicle is: AUTO.LOITER at the reference position (or at the current goal,
        keep_goal), or, on an airframe that cannot hover, circle motion about it (ORBIT, through its
        registered mode entry)."""
        state = state or self.state
        if state is None:
            return
        self.mode_requests += 1
        self.activity = None
        self.landing = False
        if self.capabilities.hover:
            self.status.mode = FlightMode.AUTO_LOITER
            if not keep_goal:
                self.nav.set_speed_limits(None)
                self.nav.hold_here(state)
            return
        entry = self.mode_entries.get(FlightMode.ORBIT)
        if entry is not None and entry(state, t)[0] == ACCEPTED:
            self.status.mode = FlightMode.ORBIT

    def takeoff(self, altitude_m: float | None, t: float) -> tuple[int, str]:
        s = self.state
        if s is None:
            return TEMPORARILY_REJECTED, "takeoff refused: no state estimate yet"
        if not self.status.armed:
            return TEMPORARILY_REJECTED, "takeoff refused: arm first"
        alt = self.takeoff_alt if altitude_m is None else altitude_m
        if not 0.5 <= alt <= 100.0:
            return DENIED, f"takeoff refused: altitude {alt:.1f} m outside [0.5, 100]"
        in_guided = self.status.mode == FlightMode.OFFBOARD and self.guided
        if self.status.flying and not (self.status.mode == FlightMode.AUTO_TAKEOFF or self.guided_climb):
            return DENIED, "takeoff refused: already flying"
        self.activity = None
        if in_guided:
            # ArduPilot: a take-off in GUIDED is a GUIDED target; the mode stays, and the next position
            # target (during the climb or after it) is flown at once (PX4 clients get AUTO.TAKEOFF)
            self.guided_climb = True
        else:
            self.status.mode = FlightMode.AUTO_TAKEOFF
        self.begin_climb(s, alt)
        return ACCEPTED, ""

    @property
    def taking_off(self) -> bool:
        return self.status.mode == FlightMode.AUTO_TAKEOFF or self.guided_climb

    def guided_target(self) -> None:
        """A position target arrived in GUIDED: it supersedes a take-off still climbing."""
        if self.guided_climb:
            self.guided_climb = False
            self.nav.set_vertical_speed_limit(None)

    def begin_climb(self, s: VehicleState, alt: float) -> None:
        """Climb (lifting off if on the ground) to alt m above home at the current position."""
        if not self.status.flying:
            self.nav.reset(s)
        self.status.flying = True
        self.landing = False
        self._takeoff_target_z = -alt
        x, y, _ = s.pos_ned
        self.nav.set_vertical_speed_limit(self.takeoff_speed)
        self.nav.set_position_goal(PositionGoal((x, y, -alt), None, None, None, None))

    def return_altitude(self, z_ned: float, min_altitude_m: float) -> float:
        """The NED z a return flies at from z_ned: the current height or the RTL minimum, whichever is higher,
        but below the return ceiling (descending to it first where above it)."""
        z = min(z_ned, -min_altitude_m)
        return max(z, -self.return_ceiling_m) if self.return_ceiling_m > 0.0 else z

    def lift_off(self, state: VehicleState) -> None:
        """Armed on the ground: start flying the goals set, the references from where the vehicle is now (not
        where it was armed): an offboard setpoint that asks up, the throttle stick above its centre."""
        self.status.flying = True
        self.nav.set_speed_limits(None)  # a landing's descent limit outlives its touchdown: not this climb's
        self.nav.reset_references(state)

    def land(self, t: float) -> tuple[int, str]:
        return self.set_mode(FlightMode.AUTO_LAND, t)

    def begin_land(self, s: VehicleState, xy: tuple[float, float] | None = None) -> None:
        """Descend onto xy (a mission's landing point), or where the reference is; touchdown is
        detected in update() and disarms."""
        self.landing = True
        x, y = xy if xy is not None else self.nav.pos_ref.pos[:2]
        self.nav.set_vertical_speed_limit(self.land_speed)
        # aim below the ground: the descent continues at land_speed until touchdown is detected
        self.nav.set_position_goal(PositionGoal((x, y, 1.0), None, None, None, None))
        _, _, yaw = self.nav.attitude_goal.euler
        self.nav.set_attitude_goal(AttitudeGoal((0.0, 0.0, yaw)))
        self._landed_since = None

    def _offboard_wants_takeoff(self, state: VehicleState) -> bool:
        """PX4's take-off trigger in offboard (MulticopterPositionControl): a position setpoint above the vehicle,
        or a velocity or an acceleration setpoint upwards. Until then an offboard stream on the ground keeps the
        motors stopped: a level or a zero setpoint does not slide the vehicle over the ground."""
        goal = self.nav.position_goal
        if goal.pos_ned is not None and goal.pos_ned[2] < state.pos_ned[2]:
            return True
        if goal.vel_ned is not None and goal.vel_ned[2] < 0.0:
            return True
        return goal.acc_ned is not None and goal.acc_ned[2] < 0.0

    def _climb_done(self, state: VehicleState) -> bool:
        return abs(state.pos_ned[2] - self._takeoff_target_z) < 0.1 and abs(state.vel_ned[2]) < 0.3

    # --- per tick ------------------------------------------------------------------------

    def update(self, t: float, state: VehicleState) -> None:
        self.state = state
        st = self.status
        if self.activity is not None:  # also disarmed: a mission notices its landing's end
            self.activity.update(t, state)
        self.failsafes.update(t, state)  # may change the mode, or disarm
        self.estimator_failsafe.update(t, state)  # GPS or position estimate lost: hold, land
        if not st.armed:
            return
        if not st.flying and 0.0 < self.auto_disarm_s < t - self._armed_t:
            st.armed = False
            self.notify(6, f"disarmed: no take-off within {self.auto_disarm_s:g} s of arming")
            return
        if st.mode == FlightMode.OFFBOARD and not st.flying and not self.guided and self._offboard_wants_takeoff(state):
            self.lift_off(state)  # armed in offboard on the ground: a setpoint above it flies the take-off
        if st.mode == FlightMode.AUTO_TAKEOFF:
            if self._climb_done(state):
                self.nav.set_vertical_speed_limit(None)
                self.hold(t, state, keep_goal=True)
                self.notify(6, "takeoff complete: holding" if self.capabilities.hover else "takeoff complete: circling")
        elif st.mode == FlightMode.OFFBOARD:
            if self.guided_climb and self._climb_done(state):
                self.guided_climb = False
                self.nav.set_vertical_speed_limit(None)
                self.notify(6, "takeoff complete (GUIDED)")
            if not self.guided and not self.offboard_stream_alive(t):
                st.mode = FlightMode.AUTO_LOITER
                self.activity = None
                self.nav.hold_here(state)
                self.notify(4, "offboard setpoints lost: holding position")
        elif self.landing and st.flying:
            low = self.height(state) < LANDED_HEIGHT_M
            still = abs(state.vel_ned[2]) < LANDED_SPEED_M_S
            if low and still:
                if self._landed_since is None:
                    self._landed_since = t
                elif t - self._landed_since >= LANDED_CONFIRM_S:
                    st.flying = False
                    st.armed = False
                    self.landing = False
                    self.notify(6, "landed: disarmed")
            else:
                self._landed_since = None
