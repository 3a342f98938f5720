"""ArduPilot's GUIDED habits, as MAVProxy, DroneKit and ArduPilot's autotest use them.

GUIDED is OFFBOARD entered with ArduPilot's mode number (autopilot/modes.py, Commander.set_mode):
no setpoint stream needed, a position target holds until the next one, and a take-off stays in
GUIDED (Commander.takeoff). Here, the messages and commands that go with it:

* SET_POSITION_TARGET_GLOBAL_INT: latitude / longitude (degE7) and altitude AMSL or above home,
  velocity, yaw, as SET_POSITION_TARGET_LOCAL_NED (the same masks, limits and refusals; terrain
  frames refused: no terrain data). PX4's offboard accepts it as well.
* The guided waypoint: MISSION_ITEM_INT / MISSION_ITEM with current = 2 (MAVProxy's `guided`, a
  map click, DroneKit's simple_goto) is not a mission upload but "fly there": in GUIDED it becomes a
  position target and is answered MISSION_ACK ACCEPTED; outside GUIDED MISSION_ACK MAV_MISSION_ERROR
  (ArduPilot's answer) and a STATUSTEXT.
* MAV_CMD_CONDITION_YAW: param1 angle (deg), param2 rate (deg/s, 0: the reference's limit),
  param3 direction (-1 counter-clockwise, 1 clockwise, 0: the shorter way), param4 1 = relative to
  the current yaw goal. Accepted while flying on an airframe whose yaw is commandable.
* MAV_CMD_DO_CHANGE_SPEED in GUIDED: speed type 0/1 (path), 2 (climb), 3 (descent), speed m/s
  (-1 unchanged, -2 default); the leg being flown continues at the new speed. Also taken in a
  mission and in a hold's reposition leg (see do_change_speed).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from autopilot.commander import ACCEPTED, DENIED
from autopilot.gcs.commands import Params, command
from autopilot.gcs.handlers import accept_position_target, handles
from autopilot.gcs.setpoints import position_goal_from_global
from autopilot.guidance.goals import AttitudeGoal, PositionGoal
from autopilot.mathutil import wrap_pi
from autopilot.mission.items import from_message
from autopilot.mission.legs import Speeds, fly_to
from autopilot.mission.plan import MAX_MISSION_SPEED_M_S, ChangeSpeed, ItemRejected, Waypoint, parse_item
from autopilot.modes import FlightMode
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot

GUIDED_WAYPOINT = 2  # MISSION_ITEM.current: a guided-mode target, not a mission item


def in_guided(ap: Autopilot) -> bool:
    return ap.commander.status.mode == FlightMode.OFFBOARD and ap.commander.guided


@handles("SET_POSITION_TARGET_GLOBAL_INT")
def set_position_target_global(ap: Autopilot, msg: Any) -> None:
    accept_position_target(ap, msg, lambda: position_goal_from_global(msg, ap.home))


def guided_waypoint(ap: Autopilot, msg: Any) -> None:
    """MISSION_ITEM(_INT) with current = 2: fly there (GUIDED only), answered by MISSION_ACK."""

    def ack(result: int, reason: str = "") -> None:
        if reason:
            ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, reason)
        ap.gcs.send(ml.MAVLink_mission_ack_message(msg.get_srcSystem(), msg.get_srcComponent(), result,
                                                   ml.MAV_MISSION_TYPE_MISSION))

    caps = ap.airframe.capabilities
    if not caps.hover:
        ack(ml.MAV_MISSION_ERROR, f"guided waypoint refused: {caps.no_hover_reason}")
        return
    if not in_guided(ap):
        ack(ml.MAV_MISSION_ERROR, "guided waypoint refused: not in GUIDED")
        return
    item = from_message(msg)
    if item.command != ml.MAV_CMD_NAV_WAYPOINT:
        ack(ml.MAV_MISSION_UNSUPPORTED, "guided waypoint refused: only NAV_WAYPOINT")
        return
    try:
        step = parse_item(item, ap.mission.limits)
    except (ItemRejected, ValueError) as e:
        ack(getattr(e, "code", ml.MAV_MISSION_ERROR), f"guided waypoint refused: {e}")
        return
    assert isinstance(step, Waypoint)
    ap.offboard_position_goal(PositionGoal(step.pos, None, None, step.yaw, None))
    ack(ml.MAV_MISSION_ACCEPTED)


@command(ml.MAV_CMD_CONDITION_YAW)
def condition_yaw(ap: Autopilot, p: Params) -> tuple[int, str]:
    if not ap.airframe.capabilities.independent_attitude:
        return DENIED, "yaw refused: this airframe's attitude is not commandable"
    if not ap.commander.status.flying:
        return DENIED, "yaw refused: not flying"
    angle, rate, direction, relative = p[0], p[1], p[2], p[3]
    if not (math.isfinite(angle) and math.isfinite(rate) and rate >= 0.0 and direction in (-1.0, 0.0, 1.0)):
        return DENIED, "yaw refused: angle, rate >= 0 and direction -1/0/1 must be finite"
    nav = ap.navigator
    roll, pitch, yaw_goal = nav.attitude_goal.euler
    if relative == 1.0:
        target = yaw_goal + math.radians(angle) * (direction or 1.0)
    else:
        target = math.radians(angle)
        if direction != 0.0:  # the asked way round, however far: unwrap next to the reference
            ref = nav.att_ref[2].p
            delta = (target - ref) % (2.0 * math.pi)
            target = ref + (delta if direction > 0 else delta - 2.0 * math.pi)
    limit = ap.airframe.autopilot.guidance["max_rate_rad_s"]
    nav.att_ref[2].v_max = min(float(limit), math.radians(rate)) if rate > 0.0 else float(limit)
    nav.attitude_goal = AttitudeGoal((roll, pitch, wrap_pi(target) if direction == 0.0 else target))
    return ACCEPTED, ""


@command(ml.MAV_CMD_DO_CHANGE_SPEED)
def do_change_speed(ap: Autopilot, p: Params) -> tuple[int, str]:
    """In GUIDED (the goto speeds), in a mission (as its own DO_CHANGE_SPEED item would: until the
    mission's next one) and in a hold flying a reposition (that leg): PX4's navigator and ArduCopter
    take it in their automatic modes (MAVSDK's set_current_speed, MAVProxy's `speed`)."""
    c = ap.commander
    mode = c.status.mode
    hold_leg = mode == FlightMode.AUTO_LOITER and c.status.flying and c.activity is None
    if not (in_guided(ap) or ap.mission.executor.active or hold_leg):
        return DENIED, "speed change refused: in GUIDED, a mission or a hold only"
    kind, speed = int(p[0]), p[1]
    if kind not in (0, 1, 2, 3):
        return DENIED, f"speed change refused: speed type {kind} unknown"
    if speed == -1.0:
        return ACCEPTED, ""
    if speed == -2.0:
        value: float | None = None
    elif math.isfinite(speed) and 0.0 < speed <= MAX_MISSION_SPEED_M_S:
        value = speed
    else:
        return DENIED, f"speed change refused: {speed:g} m/s outside (0, {MAX_MISSION_SPEED_M_S:g}]"
    axis = "path" if kind in (0, 1) else "climb" if kind == 2 else "descent"
    goal = ap.navigator.position_goal
    if ap.mission.executor.active:
        ap.mission.executor.change_speed(ChangeSpeed(axis, value))
        return ACCEPTED, ""
    if hold_leg:
        if goal.pos_ned is not None and goal.vel_ned is None:
            fly_to(ap.navigator, goal.pos_ned, Speeds()._replace(**{axis: value}), goal.yaw)
        return ACCEPTED, ""
    path, climb, descent = Speeds(*c.guided_speeds)._replace(**{axis: value})  # (the same order: path, climb, descent)
    c.guided_speeds = (path, climb, descent)
    if goal.pos_ned is not None and goal.vel_ned is None and not c.guided_climb:
        ap.offboard_position_goal(goal)  # the leg being flown goes on at the new speed
    return ACCEPTED, ""
