"""What flying means for an airframe with no hover equilibrium (paper 002): circle motion.

The controller flies the circle itself (autopilot/control/output_zeroing.py); guidance only says
which circle, through Navigator.circle, and what happens around it. As a fixed-wing aircraft's
loiter is a circle, every "hold" here is a circle:

* ORBIT (PX4's POSCTL/ORBIT, ArduPilot's CIRCLE): circle about a point at the airframe's default
  radius (guidance.orbit_radius_m), front facing the centre. Entered on request, after a take-off
  (take-off = climb, then into the orbit), and wherever another airframe would hold. It starts
  with SETTLE_S of position hold at the point (the body spins there, at its natural rate) so that
  the circle starts with the spin settled, then the circle about that point. A circle asked for
  meanwhile (DO_ORBIT, AUTO.LAND, AUTO.RTL) is accepted at once and flown when the settle ends, as
  a change of the settle's circle on the tick after it started (the path the controller flies
  from any circle): started from the hold itself, a 4 m orbit swung out 65 m before it closed and
  a landing touched down 2 m off its point (take-off at 3 m, the request 2 s into the settle).
  A DO_ORBIT or AUTO.RTL during the take-off's climb begins that settle at the climb's end (from
  the climb, a 4 m orbit dropped to the ground 14 m away, an RTL crashed); a landing from the climb
  descends at once (it flew within 0.35 m).
* MAV_CMD_DO_ORBIT: starts or changes the circle (centre, altitude, radius); the controller moves
  every change C3. The revolution rate is not the user's: it is the body's spin, set by the
  physics (CircleEquilibrium), so the direction is fixed (a radius of the other sign is refused)
  and a velocity is taken as a wish and answered with the real speed. Yaw behaviour: front to
  centre (0) or uncontrolled (2, the 1st step only); the others cannot be flown (the heading
  follows the spin) and are refused.
* AUTO.LAND: descend on a shrinking circle (radius LAND_RADIUS_M) aimed below the ground; the C3
  transition meets the ground at about 0.25 m/s, far below 1 m/s; landing is detected by the
  commander as for any airframe, which then disarms.
* AUTO.RTL: the circle's centre moves home (or to the nearest rally point: mission/rally.py) at the current
  altitude (at least the RTL altitude), then the landing above.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import lru_cache

from airframes import Airframe
from autopilot.commander import ACCEPTED, DENIED, Commander
from autopilot.failsafes import returning_to
from autopilot.guidance.goals import PositionGoal
from autopilot.modes import FlightMode
from autopilot.types import CircleGoal, Vec3, VehicleState
from mavlink_dialect import mavlink as ml

SETTLE_S = 5.0
DEFAULT_RADIUS_M = 0.5  # paper 002's Table IV
DEFAULT_RTL_ALTITUDE_M = 3.0
LAND_RADIUS_M = 0.2
MIN_RADIUS_M = 0.2
MAX_RADIUS_M = 5.0  # flown from the 0.5 m circle, --speed max: 3-6 m held within ~0.7 m of the radius, the
# vehicle pitched 0.22-0.30 rad to its equilibrium; 8 and 10 m (0.37, 0.40 rad) ended on the ground. (Up to
# this stop fsolve found no equilibrium from 5 m up, so a wider circle was refused as "no steady circle".)
# aim this far below the resting height: the controller's C3 descent is still at about 0.25 m/s when
# it meets the ground (aiming at the ground itself, it would arrive at almost no speed and be taken
# for landed, and disarmed, a few centimetres above it)
LAND_BELOW_REST_M = 1.0
ARRIVED_M = 0.15  # RTL: the vehicle on the home circle within this

Notify = Callable[[int, str], None]
RateOf = Callable[[float], float]  # natural revolution rate (rad/s, signed) of a circle radius


class CircleMotion:
    def __init__(self, commander: Commander, rate_of: RateOf, default_radius_m: float, rtl_min_altitude_m: float,
                 rest_z_m: float, notify: Notify) -> None:
        self.commander = commander
        self.nav = commander.nav
        self.rate_of = lru_cache(maxsize=32)(rate_of)
        self.default_radius = default_radius_m
        self.rtl_min_altitude = rtl_min_altitude_m
        self.rest_z = rest_z_m
        self.notify = notify
        self.phase = "idle"  # settle, circle, return, land
        self.goal: CircleGoal | None = None
        self._settle_until = 0.0
        self._after_settle = "circle"  # the phase the settle ends in (a circle asked for meanwhile: its own)
        self._settle_goal: CircleGoal | None = None  # the circle the settle prepares (its point, default radius)
        self._angle_to_fly = math.inf
        self._angle_flown = 0.0
        self._last_t = 0.0
        self._return_after = 0.0
        # where a return circles down to (north, east) and its name: home, or the nearest rally point (set by
        # mission/rally.py)
        self.rtl_destination: Callable[[VehicleState], tuple[tuple[float, float], str]] = \
            lambda _state: ((0.0, 0.0), "home")
        self.return_name = "home"  # where the last return went (a failsafe's announcement)

    @property
    def direction(self) -> float:
        """+1: the body spins, and so circles, clockwise seen from above; -1 counter-clockwise."""
        return 1.0 if self.rate_of(self.default_radius) >= 0.0 else -1.0

    def _goal(self, centre: Vec3, radius: float, face_centre: bool) -> CircleGoal:
        return CircleGoal(centre, radius, self.rate_of(radius), face_centre)

    # --- mode entries (registered with the commander) -------------------------------------------

    def enter_orbit(self, state: VehicleState, t: float) -> tuple[int, str]:
        """ORBIT (and every hold): hold here while the spin settles, then circle about this point."""
        if not self.commander.status.flying:
            return DENIED, "orbit refused: not flying (take off first)"
        circling = self.phase == "circle" or (self.phase == "settle" and self._after_settle == "circle")
        if circling and self.commander.activity is self:
            return ACCEPTED, ""  # already circling (or about to): keep the circle
        self._begin_settle(t)
        self.commander.activity = self
        return ACCEPTED, ""

    def enter_land(self, state: VehicleState, t: float) -> tuple[int, str]:
        if not self.commander.status.flying:
            return ACCEPTED, ""  # on the ground already: AUTO.LAND is where it is
        self.begin_land(state)
        self.commander.activity = self
        return ACCEPTED, ""

    def enter_rtl(self, state: VehicleState, t: float) -> tuple[int, str]:
        if not self.commander.status.flying:
            return DENIED, "RTL refused: not flying"
        self._settle_if_climbing(t)
        here = self._current_centre(state)
        z = self.commander.return_altitude(here[2], self.rtl_min_altitude)
        (n, e), name = self.rtl_destination(state)
        self.return_name = name
        self._start((n, e, z), self.default_radius, True, "return")
        # the controller moves the centre C3 at a mean 0.3 m/s, 3 s at least: arrive after that (and after
        # the settle, where the circle waits for it)
        self._return_after = self._starts_at(t) + max(3.0, 2.2 * math.dist(here, (n, e, z)) / 0.3)
        self.commander.activity = self
        self.notify(6, f"{returning_to(self)} on a circle at {-z:.1f} m")
        return ACCEPTED, ""

    # --- DO_ORBIT ------------------------------------------------------------------------------

    def orbit(self, t: float, state: VehicleState, centre_ne: tuple[float, float] | None, z: float | None,
              radius: float, velocity: float, yaw_behaviour: int, angle_rad: float) -> tuple[int, str]:
        """DO_ORBIT for circle motion; radius signed (positive clockwise), NaN values already resolved
        by the caller except velocity (NaN: none asked)."""
        if not self.commander.status.flying:
            return DENIED, "orbit refused: not flying (take off first)"
        if yaw_behaviour not in (ml.ORBIT_YAW_BEHAVIOUR_HOLD_FRONT_TO_CIRCLE_CENTER,
                                 ml.ORBIT_YAW_BEHAVIOUR_UNCONTROLLED):
            return DENIED, "orbit refused: heading follows the spin here (yaw 0 or 2 only)"
        if math.copysign(1.0, radius) != self.direction:
            way = "clockwise" if self.direction > 0 else "counter-clockwise"
            return DENIED, f"orbit refused: this airframe circles {way} only (its spin)"
        r = abs(radius)
        if not MIN_RADIUS_M <= r <= MAX_RADIUS_M:
            return DENIED, f"orbit refused: radius {r:g} m outside [{MIN_RADIUS_M}, {MAX_RADIUS_M}]"
        try:
            rate = self.rate_of(r)
        except ValueError:
            return DENIED, f"orbit refused: no steady circle of radius {r:g} m"
        self._settle_if_climbing(t)
        here = self._current_centre(state)
        if self.phase == "land":  # the altitude it is at, not the landing circle's aim below the ground
            here = (here[0], here[1], state.pos_ned[2])
        centre = (here[0] if centre_ne is None else centre_ne[0], here[1] if centre_ne is None else centre_ne[1],
                  here[2] if z is None else z)
        self._angle_to_fly = angle_rad
        self._angle_flown = 0.0
        self._last_t = self._starts_at(t)
        self._start(centre, r, yaw_behaviour == ml.ORBIT_YAW_BEHAVIOUR_HOLD_FRONT_TO_CIRCLE_CENTER, "circle")
        self.commander.activity = self
        # ORBIT from here on, as PX4's DO_ORBIT switches to its orbit mode: a take-off, an RTL or a landing
        # in progress ends (the take-off's end would otherwise begin its own settle over this circle)
        self.commander.status.mode = FlightMode.ORBIT
        self.commander.landing = False
        speed = abs(rate) * r
        if math.isfinite(velocity) and velocity != 0.0 and abs(abs(velocity) - speed) > 0.2 * speed:
            self.notify(6, f"orbit speed is the spin's here: {speed:.2f} m/s")
        return ACCEPTED, ""

    # --- pieces ---------------------------------------------------------------------------------

    def _current_centre(self, state: VehicleState) -> Vec3:
        """Where a new circle is centred by default: the current circle's centre, the point held while
        the spin settles, else the vehicle."""
        if self.nav.circle is not None:
            return self.nav.circle.centre_ned
        if self.phase == "settle" and self.goal is not None:
            return self.goal.centre_ned
        return state.pos_ned

    def _begin_settle(self, t: float) -> None:
        """Hold at the reference (a take-off: at its altitude, not short of it) while the spin settles;
        then the default circle about that point (update)."""
        x, y, z = self.nav.pos_ref.pos
        if self.commander.status.mode == FlightMode.AUTO_TAKEOFF and self.nav.position_goal.pos_ned is not None:
            x, y, z = self.nav.position_goal.pos_ned
        self.nav.circle = None
        self.nav.set_position_goal(PositionGoal((x, y, z), None, None, None, None))
        self.goal = self._settle_goal = self._goal((x, y, z), self.default_radius, True)
        self.phase = "settle"
        self._after_settle = "circle"
        self._settle_until = t + SETTLE_S
        self._angle_to_fly = math.inf

    def _settle_if_climbing(self, t: float) -> None:
        """No circle and no settle yet (the take-off's climb): begin the settle, at the climb's end."""
        if self.nav.circle is None and self.phase != "settle":
            self._begin_settle(t)

    def _start(self, centre: Vec3, radius: float, face_centre: bool, phase: str) -> None:
        """Fly this circle in this phase: now, or when the spin has settled (update)."""
        self.goal = self._goal(centre, radius, face_centre)
        if self.phase == "settle":
            self._after_settle = phase
        else:
            self.nav.circle = self.goal
            self.phase = phase

    def _starts_at(self, t: float) -> float:
        """When a circle asked for at t starts: now, or at the end of the settle."""
        return max(t, self._settle_until) if self.phase == "settle" else t

    def begin_land(self, state: VehicleState) -> None:
        cx, cy, _ = self._current_centre(state)
        # (the settle's circle faces its centre)
        face = self.nav.circle.face_centre if self.nav.circle is not None else self.phase == "settle"
        self._start((cx, cy, self.rest_z + LAND_BELOW_REST_M), LAND_RADIUS_M, face, "land")
        self.commander.landing = True
        self.notify(6, "landing on a shrinking circle")

    # --- per tick (the commander's activity) -----------------------------------------------------

    def update(self, t: float, state: VehicleState) -> None:
        if not self.commander.status.armed:
            self.phase = "idle"
            self.nav.circle = None
            if self.commander.activity is self:
                self.commander.activity = None
            return
        if self.phase == "settle" and t >= self._settle_until and self.goal is not None:
            self.nav.set_vertical_speed_limit(None)  # a take-off's climb rate, if the settle began in its climb
            # the settle's own circle first, the start the controller flies from a hold; one asked for
            # meanwhile (self.goal) follows on the next tick as a change of it (from the hold, it went astray)
            self.nav.circle = self._settle_goal if self._settle_goal is not None else self.goal
            self.phase = self._after_settle
            self._last_t = t
            return
        if self.nav.circle is self._settle_goal and self.goal is not self._settle_goal:
            self.nav.circle = self.goal  # the tick after the settle: the circle asked for during it
            return
        if self.phase == "circle" and math.isfinite(self._angle_to_fly) and self.goal is not None:
            dt = max(0.0, t - self._last_t)
            self._last_t = t
            self._angle_flown += abs(self.goal.rate_rad_s) * dt
            if self._angle_flown >= self._angle_to_fly:
                self._angle_to_fly = math.inf
                self.notify(6, "orbit complete: circling on (no hover here)")
        elif self.phase == "return" and self.goal is not None and t >= self._return_after:
            cx, cy, _ = self.goal.centre_ned
            d = math.hypot(state.pos_ned[0] - cx, state.pos_ned[1] - cy)
            if abs(d - self.goal.radius_m) < ARRIVED_M and abs(state.pos_ned[2] - self.goal.centre_ned[2]) < ARRIVED_M:
                self.begin_land(state)


def make_circle_motion(airframe: Airframe, commander: Commander, notify: Notify) -> CircleMotion | None:
    """The circle-motion service of an airframe that flies it (None for the others), its mode entries
    registered with the commander: ORBIT, and AUTO.LAND / AUTO.RTL, which become circles too."""
    if not airframe.capabilities.circle_motion:
        return None
    from autopilot.control.skew_model import SkewRotorModel, circle_equilibrium  # design time (numpy)

    model = SkewRotorModel(airframe)
    guidance = airframe.autopilot.guidance

    def rate_of(radius: float) -> float:
        return circle_equilibrium(model, radius).rate_rad_s

    service = CircleMotion(commander, rate_of, float(guidance.get("orbit_radius_m", DEFAULT_RADIUS_M)),
                           float(guidance.get("rtl_min_altitude_m", DEFAULT_RTL_ALTITUDE_M)),
                           -airframe.vehicle.gear_height_m, notify)
    service.rate_of(service.default_radius)  # solved now, at start-up, not on the first entry into the circle
    commander.mode_entries[FlightMode.ORBIT] = service.enter_orbit
    commander.mode_entries[FlightMode.AUTO_LAND] = service.enter_land
    commander.mode_entries[FlightMode.AUTO_RTL] = service.enter_rtl
    return service
