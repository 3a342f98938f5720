"""What hold mode (AUTO.LOITER) can do besides standing still: go to a point, or orbit one.

These back DO_REPOSITION and DO_ORBIT, as in PX4, where both are flown in hold: any other
mode change ends them, and an orbit that has done its turns stops and holds there.
"""

from __future__ import annotations

from autopilot.commander import ACCEPTED, DENIED, Commander
from autopilot.guidance.orbit import OrbitPath
from autopilot.mission.legs import Speeds, fly_to, follow_orbit
from autopilot.modes import FlightMode
from autopilot.types import Vec3, VehicleState


def enter_hold(commander: Commander, t: float, what: str) -> tuple[int, str]:
    if not commander.status.flying:
        return DENIED, f"{what} refused: not flying"
    result, reason = commander.set_mode(FlightMode.AUTO_LOITER, t)
    if result == ACCEPTED:
        commander.activity = None  # an orbit in progress ends
    return result, reason


def reposition(commander: Commander, t: float, target: Vec3, speed: float | None, yaw: float | None
               ) -> tuple[int, str]:
    result, reason = enter_hold(commander, t, "reposition")
    if result == ACCEPTED:
        fly_to(commander.nav, target, Speeds(path=speed), yaw)
    return result, reason


class HoldOrbit:
    def __init__(self, commander: Commander, orbit: OrbitPath, t: float) -> None:
        self.commander = commander
        self.orbit = orbit
        self._last_t = t

    def update(self, t: float, state: VehicleState) -> None:
        dt = max(0.0, t - self._last_t)
        self._last_t = t
        follow_orbit(self.commander.nav, self.orbit, dt)
        if self.orbit.done:
            self.commander.nav.hold_here(state)
            self.commander.activity = None
            self.commander.notify(6, "orbit complete: holding")


def start_orbit(commander: Commander, t: float, orbit: OrbitPath) -> tuple[int, str]:
    result, reason = enter_hold(commander, t, "orbit")
    if result == ACCEPTED:
        commander.activity = HoldOrbit(commander, orbit, t)
    return result, reason
