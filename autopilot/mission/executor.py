"""AUTO.MISSION: fly the stored mission step by step on the Navigator.

A waypoint is reached within its acceptance radius (and yaw, when it sets one) and after
its hold time; DO steps take effect at once; each finished item is reported with
MISSION_ITEM_REACHED and the mission moves on. The attitude of the last SET_ATTITUDE step
is held on the following legs. After the last item the vehicle holds (AUTO.LOITER), unless
that item landed it.

Starting, as PX4's navigator does (MissionBase::checkClimbRequired): where the first position
item is more than CLIMB_FIRST_M above the vehicle, the mission climbs to its altitude on the
spot first and flies to it level. On the ground that climb is the take-off (to the item's
altitude, at least MIS_TAKEOFF_ALT): MAVSDK's and QGC's "arm, start mission" with waypoints
only. Arm and switch in either order; the item stays current during the climb. A station
speaking ArduPilot's modes gets ArduCopter's answer instead: AUTO on the ground needs a
take-off item first (ArduCopter refuses "Missing Takeoff Cmd").
"""

from __future__ import annotations

import math
from collections.abc import Callable

from autopilot.commander import ACCEPTED, DENIED, Commander
from autopilot.guidance.goals import AttitudeGoal
from autopilot.guidance.orbit import OrbitPath
from autopilot.mathutil import wrap_pi
from autopilot.mission.legs import Speeds, fly_to, follow_orbit, horizontal_distance
from autopilot.mission.plan import (
    NAV_STEPS,
    ChangeSpeed,
    HomeItem,
    Land,
    LoiterTime,
    OrbitStep,
    ReturnHome,
    SetAttitude,
    Step,
    Takeoff,
    Waypoint,
)
from autopilot.mission.rtl import Destination, ReturnToLaunch, home_destination
from autopilot.mission.store import MissionStore
from autopilot.modes import FlightMode
from autopilot.types import Vec3, VehicleState

YAW_TOLERANCE_RAD = 0.1
TAKEOFF_TOLERANCE_M = 0.1
CLIMB_FIRST_M = 0.8  # PX4's NAV_MC_ALT_RAD: a first item higher than this above the vehicle is climbed to first
MAX_STEPS_PER_TICK = 32  # DO items chain within one tick; a loop of them cannot stall the loop

Notify = Callable[[int, str], None]


class MissionExecutor:
    def __init__(self, store: MissionStore, commander: Commander, notify: Notify,
                 reached: Callable[[int], None], rtl_min_altitude_m: float) -> None:
        self.store = store
        self.commander = commander
        self.nav = commander.nav
        self.notify = notify
        self.reached = reached
        self.rtl_min_altitude = rtl_min_altitude_m
        self.speeds = Speeds()
        self.running: int | None = None  # seq whose step has been started
        self._last_t = 0.0
        self._arrived_t: float | None = None
        self._target: Vec3 = (0.0, 0.0, 0.0)
        self._yaw: float | None = None
        self._phase = ""
        self._orbit: OrbitPath | None = None
        self._rtl: ReturnToLaunch | None = None
        self._warned_ground = False
        self._climb_z: float | None = None  # the climb before the first item: to this NED z, here
        self._climb_started = False
        self._px4 = True  # the mission was started by a station speaking PX4's modes
        # why a point is not to be flown to ("" if it is): the geofence's (mission/fence.py), as PX4 checks a
        # mission against it before flying it
        self.position_refusal: Callable[[Vec3], str] = lambda _pos: ""
        # where a mission's RETURN_TO_LAUNCH lands: home, or the nearest rally point (mission/rally.py)
        self.rtl_destination: Callable[[VehicleState], Destination] = home_destination

    @property
    def active(self) -> bool:
        return self.commander.activity is self and self.commander.status.mode == FlightMode.AUTO_MISSION

    # --- mode entry and external changes ------------------------------------------------------

    def enter(self, state: VehicleState, t: float) -> tuple[int, str]:
        if not self.store.steps:
            return DENIED, "mission refused: no mission uploaded"
        if self.store.complete:
            self.store.restart()
        self._px4 = not self.commander.ardupilot_names()  # the style of the station that started it
        why = self._outside_fence(state)
        if why:
            return DENIED, why
        why = self._plan_climb(state)
        if why:
            return DENIED, why
        self.commander.activity = self
        self.running = None
        self.speeds = Speeds()
        self._last_t = t
        self._warned_ground = False
        return ACCEPTED, ""

    def _outside_fence(self, state: VehicleState) -> str:
        """The first item whose point (an orbit's centre and its four compass points) is refused ("" if none)."""
        x, y, z = state.pos_ned
        for seq, step in enumerate(self.store.steps):
            points: list[Vec3] = []
            at = step.pos if isinstance(step, (Waypoint, LoiterTime)) else None
            if at is not None:
                points = [at]
            elif isinstance(step, Takeoff):
                points = [(x, y, step.z)]
            elif isinstance(step, OrbitStep):
                cx, cy = step.centre if step.centre is not None else (x, y)
                cz = z if step.z is None else step.z
                r = step.radius_m
                points = [(cx, cy, cz), (cx + r, cy, cz), (cx - r, cy, cz), (cx, cy + r, cz), (cx, cy - r, cz)]
            for p in points:
                why = self.position_refusal(p)
                if why:
                    return f"mission refused: item {seq} is outside the geofence ({why})"
        return ""

    def _plan_climb(self, state: VehicleState) -> str:
        """The climb before the first item to fly (see the module's docstring); why not, on the ground."""
        self._climb_z = None
        self._climb_started = False
        steps = self.store.steps
        first = next((i for i in range(self.store.current, len(steps)) if isinstance(steps[i], NAV_STEPS)), None)
        first_z = None if first is None else _altitude_of(steps[first])
        if not self.commander.status.flying:
            if first is None or not isinstance(steps[first], Takeoff):
                if first_z is None or not self._px4:
                    return "mission refused: on ground, needs takeoff first"
                self._climb_z = min(first_z, -self.commander.takeoff_alt)  # at least the take-off altitude
        elif self._px4 and first_z is not None and first_z < state.pos_ned[2] - CLIMB_FIRST_M:
            self._climb_z = first_z
        return ""

    def jump(self) -> None:
        """The current item was set from outside: start it afresh (on the ground, with its climb)."""
        self.running = None
        state = self.commander.state
        if state is not None and not self.commander.status.flying:
            self._plan_climb(state)

    def on_new_mission(self, t: float) -> None:
        self.running = None
        if self.active:
            self.commander.hold(t)
            self.notify(4, "mission changed: holding")

    # --- per tick -----------------------------------------------------------------------------

    def update(self, t: float, state: VehicleState) -> None:
        dt = max(0.0, t - self._last_t)
        self._last_t = t
        store = self.store
        if not self.active or store.complete or not store.steps:
            return
        st = self.commander.status
        if not st.armed:
            if self.running == store.current and self._landing_started():
                self._finish(t)  # touched down and disarmed: the LAND / RTL item is done
            self._climb_started = False  # (disarmed during the climb: it starts again from the ground)
            return
        if self._climb_z is not None and not self._climb_first(state):
            return
        if not st.flying and not isinstance(store.steps[store.current], Takeoff | ChangeSpeed | SetAttitude | HomeItem):
            if not self._warned_ground:
                self._warned_ground = True
                self.notify(4, f"mission: on ground, item {store.current} is no takeoff")
            return
        for _ in range(MAX_STEPS_PER_TICK):
            if self.running != store.current:
                self._start(store.steps[store.current], state)
                self.running = store.current
            if not self._run(store.steps[store.current], t, dt, state):
                return
            if self._finish(t):
                return

    def _climb_first(self, state: VehicleState) -> bool:
        """The climb before the first item, on the spot (a take-off from the ground); True when done."""
        z = self._climb_z
        assert z is not None
        if not self._climb_started:
            self._climb_started = True
            self.notify(6, f"mission: climbing to {-z:.1f} m above home first")
            if self.commander.status.flying:
                ref = self.nav.pos_ref.pos
                self._go((ref[0], ref[1], z), None)
            else:
                self.commander.begin_climb(state, -z)
            return False
        if abs(state.pos_ned[2] - z) < TAKEOFF_TOLERANCE_M and abs(state.vel_ned[2]) < 0.3:
            self._climb_z = None
            self.nav.set_speed_limits(None)
            return True
        return False

    def _finish(self, t: float) -> bool:
        """Report the current item reached and move on; True when the mission is complete."""
        store = self.store
        seq = store.current
        last_step = store.steps[seq]
        if not isinstance(last_step, HomeItem):  # passed over, not reached (ArduPilot reports from item 1)
            self.reached(seq)
        store.advance()
        if not store.complete:
            return False
        self.running = None
        if isinstance(last_step, Land | ReturnHome):
            self.notify(6, "mission complete")
        else:
            self.commander.hold(t)
            self.notify(6, "mission complete: holding")
        return True

    def _landing_started(self) -> bool:
        if self._rtl is not None:
            return self._rtl.landing
        return self._phase == "landing"

    # --- steps --------------------------------------------------------------------------------

    def _start(self, step: Step, state: VehicleState) -> None:
        self._arrived_t = None
        self._phase = ""
        self._orbit = None
        self._rtl = None
        self._yaw = None
        ref = self.nav.pos_ref.pos
        if isinstance(step, Waypoint):
            self._go(step.pos, step.yaw)
        elif isinstance(step, Takeoff):
            self._target = (ref[0], ref[1], step.z)
            if self.commander.status.flying:
                self._go(self._target, step.yaw)
            else:
                self.commander.begin_climb(state, -step.z)
                self._set_yaw(step.yaw)
        elif isinstance(step, LoiterTime):
            z = ref[2] if step.z is None else step.z
            self._go(step.pos if step.pos is not None else (ref[0], ref[1], z), None)
        elif isinstance(step, Land):
            self._set_yaw(step.yaw)
            if step.xy is not None and horizontal_distance(ref, (step.xy[0], step.xy[1], 0.0)) > 0.05:
                self._phase = "goto"
                self._go((step.xy[0], step.xy[1], ref[2]), step.yaw)
            else:
                self._begin_landing(state)
        elif isinstance(step, ReturnHome):
            self._rtl = ReturnToLaunch(self.commander, self.rtl_min_altitude, self.notify, self.rtl_destination(state))
            self._rtl.start(state)
        elif isinstance(step, OrbitStep):
            centre = step.centre if step.centre is not None else (ref[0], ref[1])
            z = ref[2] if step.z is None else step.z
            self._orbit = OrbitPath(centre, z, step.radius_m, step.speed_m_s, step.yaw_behaviour, step.angle_rad,
                                    ref, self.nav.attitude_goal.euler[2])
        elif isinstance(step, ChangeSpeed):
            self._change_speed(step)
        elif isinstance(step, SetAttitude):
            yaw = self.nav.attitude_goal.euler[2] if step.yaw is None else step.yaw
            self.nav.set_attitude_goal(AttitudeGoal((step.roll, step.pitch, yaw)))

    def _run(self, step: Step, t: float, dt: float, state: VehicleState) -> bool:
        """Advance the step; True when it is done."""
        if isinstance(step, Waypoint):
            return self._arrive(t, state, step.radius_m, step.hold_s)
        if isinstance(step, LoiterTime):
            return self._arrive(t, state, step.radius_m, step.seconds)
        if isinstance(step, Takeoff):
            done = (abs(state.pos_ned[2] - step.z) < TAKEOFF_TOLERANCE_M and abs(state.vel_ned[2]) < 0.3
                    and self._yaw_ok(state))
            if done:
                self.nav.set_speed_limits(None)
            return done
        if isinstance(step, Land):
            if self._phase == "goto" and self._arrive(t, state, 0.2, 0.0):
                self._begin_landing(state, step.xy)  # onto the item's point, not where arrival was declared
            return False  # done when the commander has disarmed after touchdown (see update)
        if isinstance(step, ReturnHome):
            assert self._rtl is not None
            self._rtl.update(t, state)
            return False
        if isinstance(step, OrbitStep):
            assert self._orbit is not None
            follow_orbit(self.nav, self._orbit, dt)
            return self._orbit.done
        return True  # DO steps act at their start

    def _go(self, target: Vec3, yaw: float | None) -> None:
        self._target = target
        self._yaw = yaw
        fly_to(self.nav, target, self.speeds, yaw)

    def _set_yaw(self, yaw: float | None) -> None:
        self._yaw = yaw
        if yaw is not None:
            r, p, _ = self.nav.attitude_goal.euler
            self.nav.set_attitude_goal(AttitudeGoal((r, p, yaw)))

    def _yaw_ok(self, state: VehicleState) -> bool:
        return self._yaw is None or abs(wrap_pi(state.euler[2] - self._yaw)) < YAW_TOLERANCE_RAD

    def _arrive(self, t: float, state: VehicleState, radius: float, hold_s: float) -> bool:
        if self._arrived_t is None:
            if math.dist(state.pos_ned, self._target) > radius or not self._yaw_ok(state):
                return False
            self._arrived_t = t
        return t - self._arrived_t >= hold_s

    def _begin_landing(self, state: VehicleState, xy: tuple[float, float] | None = None) -> None:
        self._phase = "landing"
        self.commander.begin_land(state, xy)

    def change_speed(self, step: ChangeSpeed) -> None:
        """A DO_CHANGE_SPEED command during the mission: as the item would be, and the leg being flown goes
        on at the new speed."""
        self._change_speed(step)
        leg = self.running == self.store.current and self._climb_z is None and self._arrived_t is None
        if leg and isinstance(self.store.steps[self.store.current], Waypoint | LoiterTime):
            self._go(self._target, self._yaw)

    def _change_speed(self, step: ChangeSpeed) -> None:
        if step.speed is not None and math.isnan(step.speed):
            return
        if step.axis == "path":
            self.speeds = self.speeds._replace(path=step.speed)
        elif step.axis == "climb":
            self.speeds = self.speeds._replace(climb=step.speed)
        else:
            self.speeds = self.speeds._replace(descent=step.speed)


def _altitude_of(step: Step) -> float | None:
    """The NED z a position item flies at (None: the item keeps the altitude it finds, or lands)."""
    if isinstance(step, Waypoint | LoiterTime) and step.pos is not None:
        return step.pos[2]
    if isinstance(step, LoiterTime | OrbitStep):
        return step.z
    return None
