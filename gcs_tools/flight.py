"""Flight steps shared by tri-gcs, the demo and the SIL tests: take off, go to, land."""

from __future__ import annotations

import math
from collections.abc import Callable

from gcs_tools.client import PX4_HOLD, PX4_OFFBOARD, PX4_ORBIT, GcsError, GroundStation
from mavlink_dialect import mavlink as ml

Vec3 = tuple[float, float, float]


def angle_error(a: float, b: float) -> float:
    return (a - b + math.pi) % (2 * math.pi) - math.pi


def ensure_airborne(gs: GroundStation, altitude_m: float = 2.5) -> None:
    """Arm and take off if the vehicle is on the ground; wait for the take-off to finish."""
    gs.wait_heartbeat()
    gs.wait_until(lambda: "LOCAL_POSITION_NED" in gs.latest and "EXTENDED_SYS_STATE" in gs.latest, 10.0,
                  "telemetry")
    if gs.landed_state in (ml.MAV_LANDED_STATE_IN_AIR, ml.MAV_LANDED_STATE_TAKEOFF):
        return
    if not gs.armed:
        gs.arm()
    gs.takeoff(altitude_m)
    # the take-off ends in hold (AUTO.LOITER), or in circle motion (ORBIT) where the vehicle cannot hover
    gs.wait_until(lambda: gs.px4_mode in (PX4_HOLD, PX4_ORBIT) and gs.landed_state == ml.MAV_LANDED_STATE_IN_AIR,
                  30.0, "take-off to finish")


def errors(gs: GroundStation, pos: Vec3, euler: Vec3 | None) -> tuple[float, float]:
    p = gs.position()
    e_pos = math.sqrt(sum((a - b) ** 2 for a, b in zip(p, pos, strict=True)))
    if euler is None:
        return e_pos, 0.0
    att = gs.attitude()
    e_att = max(abs(angle_error(a, b)) for a, b in zip(att, euler, strict=True))
    return e_pos, e_att


def goto(gs: GroundStation, pos: Vec3, euler: Vec3 | None = None, pos_tol_m: float = 0.05,
         att_tol_rad: float = 0.02, settle_s: float = 1.0, timeout_s: float = 40.0,
         each: Callable[[], None] | None = None) -> tuple[float, float]:
    """Fly offboard to pos (NED, m) holding euler (rad); returns the errors once settled."""
    stream = gs.offboard_stream(lambda t: (pos, euler))

    def tick() -> None:
        stream()
        if each is not None:
            each()

    if gs.px4_mode != PX4_OFFBOARD:
        stream()
        gs.wait_sim_time(0.2, tick)
        stream.send()  # one just before the switch, and the stream kept up while the ACK is awaited
        gs.set_mode(*PX4_OFFBOARD, each=tick)
    inside_since: list[float] = []

    def settled() -> bool:
        e_pos, e_att = errors(gs, pos, euler)
        if e_pos < pos_tol_m and e_att < att_tol_rad:
            if not inside_since:
                inside_since.append(gs.t)
            return gs.t - inside_since[0] >= settle_s
        inside_since.clear()
        return False

    gs.wait_until(settled, timeout_s, f"position {pos} attitude {euler}", tick)
    return errors(gs, pos, euler)


def land(gs: GroundStation, timeout_s: float = 60.0) -> None:
    gs.land()
    gs.wait_until(lambda: not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, timeout_s,
                  "landing and disarm")


__all__ = ["GcsError", "angle_error", "ensure_airborne", "errors", "goto", "land"]
