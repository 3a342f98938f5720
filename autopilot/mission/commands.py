"""Mission, RTL, reposition, orbit and attitude commands, into the command table (gcs/commands.py).

Positions arrive as COMMAND_LONG reads them: param5/6 latitude/longitude in degrees, param7
altitude AMSL, NaN for "keep". The COMMAND_INT handler turns its frames into that form.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from autopilot.commander import ACCEPTED, DENIED
from autopilot.gcs.commands import Params, command
from autopilot.geo import global_to_local
from autopilot.guidance.goals import AttitudeGoal
from autopilot.guidance.orbit import OrbitPath
from autopilot.mathutil import wrap_pi
from autopilot.mission.hold import reposition, start_orbit
from autopilot.mission.plan import (
    MAX_ALTITUDE_M,
    MAX_DISTANCE_M,
    MAX_MISSION_SPEED_M_S,
    MIN_ALTITUDE_M,
    ItemRejected,
    attitude_from_params,
    orbit_from_params,
)
from autopilot.modes import FlightMode
from autopilot.types import Vec3
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot


def _refusal(what: str) -> Callable[[int, str], Exception]:
    def bad(code: int, reason: str) -> Exception:
        return ItemRejected(code, f"{what} refused: {reason}")

    return bad


def _target(ap: Autopilot, p: Params, what: str) -> Vec3 | str:
    """The local NED point of param5..7 (NaN keeps that part of the reference), or a refusal."""
    ref = ap.navigator.pos_ref.pos
    lat, lon, alt = p[4], p[5], p[6]
    north, east, down = ref
    if not (math.isnan(lat) or math.isnan(lon)):
        if not (math.isfinite(lat) and math.isfinite(lon) and -90 <= lat <= 90 and -180 <= lon <= 180):
            return f"{what} refused: lat/lon invalid"
        north, east, _ = global_to_local(ap.home, lat, lon, ap.home[2])
    if not math.isnan(alt):
        if not math.isfinite(alt):
            return f"{what} refused: altitude not finite"
        down = ap.home[2] - alt
    if math.hypot(north, east) > MAX_DISTANCE_M:
        return f"{what} refused: farther than {MAX_DISTANCE_M / 1000:.0f} km"
    if not MIN_ALTITUDE_M <= -down <= MAX_ALTITUDE_M:
        return f"{what} refused: altitude {-down:g} m out of range"
    return (north, east, down)


@command(ml.MAV_CMD_NAV_RETURN_TO_LAUNCH)
def return_to_launch(ap: Autopilot, p: Params) -> tuple[int, str]:
    return ap.commander.set_mode(FlightMode.AUTO_RTL, ap.t)


@command(ml.MAV_CMD_DO_REPOSITION)
def do_reposition(ap: Autopilot, p: Params) -> tuple[int, str]:
    if not ap.airframe.capabilities.hover:
        return DENIED, f"reposition refused: {ap.airframe.capabilities.no_hover_reason}"
    speed = p[0]
    if math.isnan(speed) or speed <= 0.0:
        speed_or_default = None  # -1 (and 0, NaN): the default speed
    elif speed <= MAX_MISSION_SPEED_M_S:
        speed_or_default = speed
    else:
        return DENIED, f"reposition refused: speed {speed:g} m/s too high"
    target = _target(ap, p, "reposition")
    if isinstance(target, str):
        return DENIED, target
    why = ap.fence.target_refusal("reposition", target)
    if why:
        return DENIED, why
    yaw = None if not math.isfinite(p[3]) else wrap_pi(p[3])  # rad (common.xml; MAVSDK's goto_location sends rad)
    return reposition(ap.commander, ap.t, target, speed_or_default, yaw)


@command(ml.MAV_CMD_DO_ORBIT)
def do_orbit(ap: Autopilot, p: Params) -> tuple[int, str]:
    if ap.circles is not None:
        return _circle_motion_orbit(ap, p)
    try:
        step = orbit_from_params(p, ap.mission.limits, _refusal("orbit"))
    except ItemRejected as e:
        return DENIED, str(e)
    target = _target(ap, p, "orbit")
    if isinstance(target, str):
        return DENIED, target
    orbit = OrbitPath((target[0], target[1]), target[2], step.radius_m, step.speed_m_s, step.yaw_behaviour,
                      step.angle_rad, ap.navigator.pos_ref.pos, ap.navigator.attitude_goal.euler[2])
    return start_orbit(ap.commander, ap.t, orbit)


def _circle_motion_orbit(ap: Autopilot, p: Params) -> tuple[int, str]:
    """DO_ORBIT on an airframe that flies circle motion (autopilot/guidance/circle_motion.py)."""
    circles = ap.circles
    assert circles is not None
    radius = circles.direction * circles.default_radius if math.isnan(p[0]) else p[0]
    yaw_behaviour = ml.ORBIT_YAW_BEHAVIOUR_HOLD_FRONT_TO_CIRCLE_CENTER if math.isnan(p[2]) else int(p[2])
    angle = 2.0 * math.pi if math.isnan(p[3]) else (math.inf if p[3] == 0.0 else p[3])
    if not (math.isfinite(radius) and angle > 0.0):
        return DENIED, "orbit refused: radius and angle must be finite, the angle > 0"
    centre = None
    if not (math.isnan(p[4]) or math.isnan(p[5])):
        if not (math.isfinite(p[4]) and math.isfinite(p[5]) and -90 <= p[4] <= 90 and -180 <= p[5] <= 180):
            return DENIED, "orbit refused: lat/lon invalid"
        north, east, _ = global_to_local(ap.home, p[4], p[5], ap.home[2])
        if math.hypot(north, east) > MAX_DISTANCE_M:
            return DENIED, f"orbit refused: farther than {MAX_DISTANCE_M / 1000:.0f} km"
        centre = (north, east)
    z = None
    if not math.isnan(p[6]):
        if not (math.isfinite(p[6]) and MIN_ALTITUDE_M <= p[6] - ap.home[2] <= MAX_ALTITUDE_M):
            return DENIED, f"orbit refused: altitude {p[6]:g} m out of range"
        z = ap.home[2] - p[6]
    return circles.orbit(ap.t, ap.state, centre, z, radius, p[1], yaw_behaviour, angle)


@command(ml.MAV_CMD_TRI_DO_SET_ATTITUDE)
def tri_set_attitude(ap: Autopilot, p: Params) -> tuple[int, str]:
    if not ap.airframe.capabilities.independent_attitude:
        return DENIED, "attitude refused: this airframe's attitude is not commandable"
    if not ap.commander.status.flying:
        return DENIED, "attitude refused: not flying"
    try:
        step = attitude_from_params(p, ap.mission.limits, _refusal("attitude"))
    except ItemRejected as e:
        return DENIED, str(e)
    yaw = ap.navigator.attitude_goal.euler[2] if step.yaw is None else step.yaw
    ap.navigator.set_attitude_goal(AttitudeGoal((step.roll, step.pitch, yaw)))
    return ACCEPTED, ""


@command(ml.MAV_CMD_MISSION_START)
def mission_start(ap: Autopilot, p: Params) -> tuple[int, str]:
    """param1: first item (0 when not finite); param2 (last item) is not supported beyond the end."""
    service = ap.mission
    if not service.store.items:
        return DENIED, "mission refused: no mission uploaded"
    first = int(p[0]) if math.isfinite(p[0]) else 0
    if not service.store.set_current(first):
        return DENIED, f"mission refused: no item {first}"
    if ap.commander.status.mode == FlightMode.AUTO_MISSION and ap.commander.status.flying:
        service.executor.jump()
        return ACCEPTED, ""
    return ap.commander.set_mode(FlightMode.AUTO_MISSION, ap.t)  # (on the ground: started afresh)


@command(ml.MAV_CMD_DO_SET_MISSION_CURRENT)
def do_set_mission_current(ap: Autopilot, p: Params) -> tuple[int, str]:
    """param1: item (-1: keep); param2 = 1: reset the mission's progress as well."""
    store = ap.mission.store
    seq = store.current if p[0] == -1.0 else int(p[0])
    if not store.set_current(seq):
        return DENIED, f"set current refused: no mission item {p[0]:.0f}"
    if p[1] == 1.0:
        store.started = False
    ap.mission.executor.jump()
    ap.mission.force_current = True
    return ACCEPTED, ""
