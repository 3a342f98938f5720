"""Return to launch: climb to the RTL altitude, fly back above home (or the nearest rally point: mission/rally.py),
land (and disarm).

The return altitude is the current one or the minimum RTL altitude, whichever is higher, below the
geofence's height limit (Commander.return_altitude).
The attitude goal is kept on the way back (the vehicle may return tilted); the landing
levels it, as AUTO.LAND does.
"""

from __future__ import annotations

from collections.abc import Callable

from autopilot.commander import Commander
from autopilot.failsafes import returning_to
from autopilot.mission.legs import fly_to, horizontal_distance
from autopilot.types import VehicleState

ARRIVED_M = 0.3
SETTLED_SPEED_M_S = 0.3
ALTITUDE_TOLERANCE_M = 0.2


Destination = tuple[tuple[float, float], str]  # where a return lands (north, east) and what it is called
HOME: Destination = ((0.0, 0.0), "home")


def home_destination(state: VehicleState) -> Destination:
    """Where a return goes without rally points (mission/rally.py chooses among them)."""
    return HOME


class ReturnToLaunch:
    def __init__(self, commander: Commander, min_altitude_m: float, notify: Callable[[int, str], None],
                 destination: Destination = HOME) -> None:
        self.commander = commander
        self.nav = commander.nav
        self.min_altitude = min_altitude_m
        self.notify = notify
        self.phase = "climb"
        self.z = -min_altitude_m
        self.point, self.return_name = destination

    @property
    def landing(self) -> bool:
        return self.phase == "land"

    @property
    def done(self) -> bool:
        return self.landing and not self.commander.status.armed

    def start(self, state: VehicleState) -> None:
        self.z = self.commander.return_altitude(state.pos_ned[2], self.min_altitude)
        x, y, _ = self.nav.pos_ref.pos
        self.phase = "climb"
        fly_to(self.nav, (x, y, self.z))
        self.notify(6, f"{returning_to(self)} at {-self.z:.1f} m")

    def update(self, t: float, state: VehicleState) -> None:
        n, e = self.point
        if self.phase == "climb" and abs(state.pos_ned[2] - self.z) < ALTITUDE_TOLERANCE_M:
            self.phase = "return"
            fly_to(self.nav, (n, e, self.z))
        elif self.phase == "return":
            speed = max(abs(v) for v in state.vel_ned)
            if horizontal_distance(state.pos_ned, (n, e, 0.0)) < ARRIVED_M and speed < SETTLED_SPEED_M_S:
                self.phase = "land"
                self.commander.begin_land(state, (n, e))  # on the point itself
