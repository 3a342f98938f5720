"""Validation of uploaded items into typed mission steps in local NED.

Each supported MAV_CMD has one parser, registered in PARSERS. An item that is not
supported, or whose frame or parameters are not, raises ItemRejected with the
MAV_MISSION_RESULT code the upload's MISSION_ACK carries and a reason for the STATUSTEXT:
nothing is ever skipped silently.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

from autopilot.geo import Home, global_to_local
from autopilot.mathutil import wrap_pi
from autopilot.mission.items import GLOBAL_FRAMES, LOCAL_FRAMES, RELATIVE_ALT_FRAMES, WireItem, command_name
from autopilot.types import Vec3
from mavlink_dialect import mavlink as ml

MAX_DISTANCE_M = 10_000.0
MAX_ALTITUDE_M = 500.0
MIN_ALTITUDE_M = 0.3
MAX_TAKEOFF_ALT_M = 100.0
MIN_TAKEOFF_ALT_M = 0.5
MAX_MISSION_SPEED_M_S = 5.0
MIN_ORBIT_RADIUS_M = 0.5
MAX_ORBIT_RADIUS_M = 1000.0
DEFAULT_ORBIT_RADIUS_M = 2.0
DEFAULT_ORBIT_SPEED_M_S = 1.0
ARDUPILOT_HOME_RADIUS_M = 100.0  # an item 0 waypoint at absolute altitude this near home: ArduPilot's home item


class ItemRejected(ValueError):
    def __init__(self, code: int, reason: str) -> None:
        super().__init__(reason)
        self.code = code


class PlanLimits(NamedTuple):
    home: Home
    max_tilt_rad: float
    max_accel_m_s2: float
    acceptance_radius_m: float
    no_hover_reason: str = ""  # set: the airframe cannot hover (items that hold a position are refused)
    independent_attitude: bool = True  # false: attitude items are refused


# items that hold the vehicle at a point, and those that set its attitude: refused, with the
# airframe's reason, where the airframe cannot do that
HOVER_ITEMS = {ml.MAV_CMD_NAV_WAYPOINT, ml.MAV_CMD_NAV_LOITER_TIME, ml.MAV_CMD_DO_REPOSITION}
ATTITUDE_ITEMS = {ml.MAV_CMD_TRI_DO_SET_ATTITUDE}


XY = tuple[float, float]


class Waypoint(NamedTuple):
    pos: Vec3
    hold_s: float
    radius_m: float
    yaw: float | None  # None: keep the yaw goal


class Takeoff(NamedTuple):
    z: float  # NED z of the climb's end (negative altitude above home)
    yaw: float | None


class Land(NamedTuple):
    xy: XY | None  # None: where the vehicle is
    yaw: float | None


class LoiterTime(NamedTuple):
    pos: Vec3 | None  # None: here
    z: float | None  # with pos None: None keeps the altitude
    seconds: float
    radius_m: float


class ReturnHome(NamedTuple):
    """A leg with no parameters of its own: fly home (RTL reads its altitude from the guidance)."""


class ChangeSpeed(NamedTuple):
    axis: str  # "path", "climb" or "descent"
    speed: float | None  # None: back to the default; NaN: unchanged (speed -1 on the wire)


class OrbitStep(NamedTuple):
    centre: XY | None  # None: where the vehicle is
    z: float | None  # None: the current altitude
    radius_m: float
    speed_m_s: float  # signed: positive is clockwise seen from above
    yaw_behaviour: int
    angle_rad: float  # total angle to fly; inf: forever


class SetAttitude(NamedTuple):
    roll: float
    pitch: float
    yaw: float | None


class HomeItem(NamedTuple):
    """Item 0 as ArduPilot and its ground stations write it (MAVProxy's wp load and wp save, Mission Planner):
    the home location, a NAV_WAYPOINT at absolute altitude, never flown (ArduPilot starts at item 1). Kept in
    the stored mission, so that a download gives the upload back; the executor passes over it."""


Step = Waypoint | Takeoff | Land | LoiterTime | ReturnHome | ChangeSpeed | OrbitStep | SetAttitude | HomeItem
NAV_STEPS = (Waypoint, Takeoff, Land, LoiterTime, ReturnHome, OrbitStep)
Parser = Callable[[WireItem, PlanLimits], Step]
PARSERS: dict[int, Parser] = {}


def parser(cmd: int) -> Callable[[Parser], Parser]:
    def deco(fn: Parser) -> Parser:
        PARSERS[cmd] = fn
        return fn

    return deco


def is_ardupilot_home(item: WireItem, limits: PlanLimits) -> bool:
    """Item 0, a NAV_WAYPOINT at absolute altitude within ARDUPILOT_HOME_RADIUS_M of home: ArduPilot's home
    item. (A PX4 ground station's first item is the first one to fly: QGC and MAVSDK write it at a height
    above home; flown here, MAVProxy's home item sent the vehicle to the ground at home, or, written at
    another site's altitude, hundreds of metres up.)"""
    if item.seq != 0 or item.command != ml.MAV_CMD_NAV_WAYPOINT:
        return False
    if item.frame not in (ml.MAV_FRAME_GLOBAL, ml.MAV_FRAME_GLOBAL_INT):
        return False
    if not (_finite(item.x) and _finite(item.y) and -90.0 <= item.x <= 90.0 and -180.0 <= item.y <= 180.0):
        return False
    north, east, _ = global_to_local(limits.home, item.x, item.y, limits.home[2])
    return math.hypot(north, east) <= ARDUPILOT_HOME_RADIUS_M


def parse_upload_item(item: WireItem, limits: PlanLimits) -> Step:
    """An item of a mission upload: ArduPilot's home item, or parse_item's step."""
    if is_ardupilot_home(item, limits):
        return HomeItem()
    return parse_item(item, limits)


def parse_item(item: WireItem, limits: PlanLimits) -> Step:
    fn = PARSERS.get(item.command)
    if fn is None:
        raise ItemRejected(ml.MAV_MISSION_UNSUPPORTED,
                           f"item {item.seq}: {command_name(item.command)} not supported")
    if limits.no_hover_reason and item.command in HOVER_ITEMS:
        raise ItemRejected(ml.MAV_MISSION_UNSUPPORTED,
                           f"item {item.seq} {command_name(item.command)}: {limits.no_hover_reason}")
    if not limits.independent_attitude and item.command in ATTITUDE_ITEMS:
        raise ItemRejected(ml.MAV_MISSION_UNSUPPORTED,
                           f"item {item.seq} {command_name(item.command)}: attitude not independent here")
    return fn(item, limits)


# --- helpers -----------------------------------------------------------------------------

def _bad(item: WireItem, code: int, what: str) -> ItemRejected:
    return ItemRejected(code, f"item {item.seq} {command_name(item.command)}: {what}")


def _finite(v: float) -> bool:
    return math.isfinite(v)


def _yaw(item: WireItem, deg: float, code: int) -> float | None:
    if math.isnan(deg):
        return None
    if not _finite(deg):
        raise _bad(item, code, "yaw not finite")
    return wrap_pi(math.radians(deg))


def _check_frame(item: WireItem) -> None:
    if item.frame not in GLOBAL_FRAMES and item.frame not in LOCAL_FRAMES:
        raise ItemRejected(ml.MAV_MISSION_UNSUPPORTED_FRAME,
                           f"item {item.seq} {command_name(item.command)}: frame {item.frame} unsupported")


def _altitude_to_z(item: WireItem, limits: PlanLimits) -> float | None:
    """NED z of the item's altitude; None when z is NaN (keep the current altitude)."""
    if math.isnan(item.z):
        return None
    if not _finite(item.z):
        raise _bad(item, ml.MAV_MISSION_INVALID_PARAM7, "altitude not finite")
    if item.frame in LOCAL_FRAMES:
        return item.z
    if item.frame in RELATIVE_ALT_FRAMES:
        return -item.z
    return limits.home[2] - item.z  # AMSL


def _xy(item: WireItem, limits: PlanLimits) -> XY | None:
    """North/east of the item; None for 'where the vehicle is' (NaN, or 0/0 in a global frame)."""
    x, y = item.x, item.y
    if math.isnan(x) or math.isnan(y):
        return None
    if not (_finite(x) and _finite(y)):
        raise _bad(item, ml.MAV_MISSION_INVALID_PARAM5_X, "position not finite")
    if item.frame in LOCAL_FRAMES:
        north, east = x, y
    else:
        if x == 0.0 and y == 0.0:
            return None
        if not (-90.0 <= x <= 90.0 and -180.0 <= y <= 180.0):
            raise _bad(item, ml.MAV_MISSION_INVALID_PARAM5_X, "lat/lon out of range")
        north, east, _ = global_to_local(limits.home, x, y, limits.home[2])
    if math.hypot(north, east) > MAX_DISTANCE_M:
        raise _bad(item, ml.MAV_MISSION_INVALID_PARAM5_X, f"farther than {MAX_DISTANCE_M / 1000:.0f} km")
    return (north, east)


def _check_z(item: WireItem, z: float, lowest: float = MIN_ALTITUDE_M) -> float:
    if not lowest <= -z <= MAX_ALTITUDE_M:
        raise _bad(item, ml.MAV_MISSION_INVALID_PARAM7,
                   f"altitude {-z:g} m out of range")
    return z


def _position(item: WireItem, limits: PlanLimits) -> Vec3:
    xy = _xy(item, limits)
    z = _altitude_to_z(item, limits)
    if xy is None or z is None:
        raise _bad(item, ml.MAV_MISSION_INVALID_PARAM5_X, "needs position and altitude")
    return (xy[0], xy[1], _check_z(item, z))


def _nonneg(item: WireItem, v: float, code: int, what: str, default: float) -> float:
    if math.isnan(v):
        return default
    if not _finite(v) or v < 0.0:
        raise _bad(item, code, f"{what} {v:g} < 0")
    return v


# --- one parser per command --------------------------------------------------------------

@parser(ml.MAV_CMD_NAV_WAYPOINT)
def waypoint(item: WireItem, limits: PlanLimits) -> Step:
    _check_frame(item)
    hold, radius = item.params[0], item.params[1]
    hold = _nonneg(item, hold, ml.MAV_MISSION_INVALID_PARAM1, "hold time", 0.0)
    radius = _nonneg(item, radius, ml.MAV_MISSION_INVALID_PARAM2, "acceptance radius", 0.0)
    return Waypoint(_position(item, limits), hold, radius if radius > 0.0 else limits.acceptance_radius_m,
                    _yaw(item, item.params[3], ml.MAV_MISSION_INVALID_PARAM4))


@parser(ml.MAV_CMD_NAV_TAKEOFF)
def takeoff(item: WireItem, limits: PlanLimits) -> Step:
    _check_frame(item)
    z = _altitude_to_z(item, limits)
    if z is None:
        raise _bad(item, ml.MAV_MISSION_INVALID_PARAM7, "needs an altitude")
    if not MIN_TAKEOFF_ALT_M <= -z <= MAX_TAKEOFF_ALT_M:
        raise _bad(item, ml.MAV_MISSION_INVALID_PARAM7,
                   f"altitude {-z:g} m out of range")
    return Takeoff(z, _yaw(item, item.params[3], ml.MAV_MISSION_INVALID_PARAM4))


@parser(ml.MAV_CMD_NAV_LAND)
def land(item: WireItem, limits: PlanLimits) -> Step:
    _check_frame(item)
    return Land(_xy(item, limits), _yaw(item, item.params[3], ml.MAV_MISSION_INVALID_PARAM4))


@parser(ml.MAV_CMD_NAV_LOITER_TIME)
def loiter_time(item: WireItem, limits: PlanLimits) -> Step:
    _check_frame(item)
    seconds = item.params[0]
    if not _finite(seconds) or seconds < 0.0:
        raise _bad(item, ml.MAV_MISSION_INVALID_PARAM1, f"time {seconds:g} < 0")
    xy = _xy(item, limits)
    z = _altitude_to_z(item, limits)
    if z is not None:
        _check_z(item, z)
    pos = None if xy is None or z is None else (xy[0], xy[1], z)
    if pos is None and xy is not None:
        raise _bad(item, ml.MAV_MISSION_INVALID_PARAM7, "a position needs an altitude")
    return LoiterTime(pos, z, seconds, limits.acceptance_radius_m)


@parser(ml.MAV_CMD_NAV_RETURN_TO_LAUNCH)
def return_to_launch(item: WireItem, limits: PlanLimits) -> Step:
    return ReturnHome()


CHANGE_SPEED_AXES = {0: "path", 1: "path", 2: "climb", 3: "descent"}


@parser(ml.MAV_CMD_DO_CHANGE_SPEED)
def change_speed(item: WireItem, limits: PlanLimits) -> Step:
    kind, speed = item.params[0], item.params[1]
    if kind not in CHANGE_SPEED_AXES:
        raise _bad(item, ml.MAV_MISSION_INVALID_PARAM1, f"speed type {kind:g} unknown")
    axis = CHANGE_SPEED_AXES[int(kind)]
    if speed == -2.0:
        return ChangeSpeed(axis, None)
    if speed == -1.0:
        return ChangeSpeed(axis, math.nan)  # no change
    if not _finite(speed) or not 0.0 < speed <= MAX_MISSION_SPEED_M_S:
        raise _bad(item, ml.MAV_MISSION_INVALID_PARAM2, f"speed {speed:g} m/s out of range")
    return ChangeSpeed(axis, speed)


@parser(ml.MAV_CMD_DO_ORBIT)
def orbit(item: WireItem, limits: PlanLimits) -> Step:
    _check_frame(item)
    step = orbit_from_params(item.params, limits, lambda code, what: _bad(item, code, what))
    z = _altitude_to_z(item, limits)
    if z is not None:
        _check_z(item, z)
    return step._replace(centre=_xy(item, limits), z=z)


def orbit_from_params(p: tuple[float, ...], limits: PlanLimits,
                      bad: Callable[[int, str], Exception]) -> OrbitStep:
    """DO_ORBIT's param1..4 (shared by the mission item and the command); centre left unset."""
    radius, speed, yaw_behaviour, angle = p[0], p[1], p[2], p[3]
    radius = DEFAULT_ORBIT_RADIUS_M if math.isnan(radius) else radius
    if not _finite(radius) or not MIN_ORBIT_RADIUS_M <= abs(radius) <= MAX_ORBIT_RADIUS_M:
        raise bad(ml.MAV_MISSION_INVALID_PARAM1,
                  f"radius {radius:g} m out of range")
    speed = DEFAULT_ORBIT_SPEED_M_S if math.isnan(speed) else speed
    if not _finite(speed) or not 0.0 < abs(speed) <= MAX_MISSION_SPEED_M_S:
        raise bad(ml.MAV_MISSION_INVALID_PARAM2, f"speed {speed:g} m/s out of range")
    if speed * speed / abs(radius) > 0.5 * limits.max_accel_m_s2:
        raise bad(ml.MAV_MISSION_INVALID_PARAM2, f"speed {abs(speed):g} too fast for radius {abs(radius):g}")
    yb = ml.ORBIT_YAW_BEHAVIOUR_HOLD_FRONT_TO_CIRCLE_CENTER if math.isnan(yaw_behaviour) else yaw_behaviour
    if yb not in range(ml.ORBIT_YAW_BEHAVIOUR_ENUM_END):
        raise bad(ml.MAV_MISSION_INVALID_PARAM3, f"yaw behaviour {yaw_behaviour:g} unknown")
    if math.isnan(angle):
        angle = 2.0 * math.pi
    elif angle == 0.0:
        angle = math.inf
    elif not _finite(angle) or angle < 0.0:
        raise bad(ml.MAV_MISSION_INVALID_PARAM4, f"angle {angle:g} rad < 0")
    direction = math.copysign(1.0, radius) * math.copysign(1.0, speed)
    return OrbitStep(None, None, abs(radius), direction * abs(speed), int(yb), angle)


@parser(ml.MAV_CMD_TRI_DO_SET_ATTITUDE)
def set_attitude(item: WireItem, limits: PlanLimits) -> Step:
    return attitude_from_params(item.params, limits, lambda code, what: _bad(item, code, what))


def attitude_from_params(p: tuple[float, ...], limits: PlanLimits,
                         bad: Callable[[int, str], Exception]) -> SetAttitude:
    lim = math.degrees(limits.max_tilt_rad)
    for i, (v, what) in enumerate(((p[0], "roll"), (p[1], "pitch"))):
        if not _finite(v) or abs(v) > lim:
            raise bad(ml.MAV_MISSION_INVALID_PARAM1 + i, f"{what} {v:g} > {lim:.0f} deg")
    yaw = None
    if not math.isnan(p[2]):
        if not _finite(p[2]):
            raise bad(ml.MAV_MISSION_INVALID_PARAM3, "yaw not finite")
        yaw = wrap_pi(math.radians(p[2]))
    return SetAttitude(math.radians(p[0]), math.radians(p[1]), yaw)
