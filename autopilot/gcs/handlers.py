"""Incoming ground-station messages, one handler per message type, registered in one table."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from autopilot.commander import UNSUPPORTED
from autopilot.gcs.command_frames import command_int_xyz
from autopilot.gcs.commands import COMMANDS
from autopilot.gcs.mode_style import ARDUPILOT
from autopilot.gcs.setpoints import SetpointRejected, attitude_goal_from_message, position_goal_from_message
from autopilot.guidance.goals import PositionGoal, propagate_attitude, propagate_position
from autopilot.modes import ARDUPILOT_GUIDED, ARDUPILOT_LOITER, mode_from_set_mode_message
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot

Handler = Callable[["Autopilot", Any], None]
HANDLERS: dict[str, Handler] = {}

# commands whose param1 may be NaN ("default"): MAVSDK's land sends a NaN abort altitude
NAN_PARAM1_OK = {ml.MAV_CMD_NAV_TAKEOFF, ml.MAV_CMD_NAV_LAND, ml.MAV_CMD_NAV_RETURN_TO_LAUNCH,
                 ml.MAV_CMD_DO_REPOSITION, ml.MAV_CMD_DO_ORBIT}
REJECT_NOTICE_INTERVAL_S = 1.0  # a flood of bad setpoints gets one STATUSTEXT per second


def handles(msg_type: str) -> Callable[[Handler], Handler]:
    def deco(fn: Handler) -> Handler:
        HANDLERS[msg_type] = fn
        return fn

    return deco


def for_us(ap: Autopilot, msg: Any) -> bool:
    ts = getattr(msg, "target_system", 0)
    tc = getattr(msg, "target_component", 0)
    return ts in (0, ap.sysid) and tc in (0, ap.compid)


def _run_command(ap: Autopilot, msg: Any, params: tuple[float, ...]) -> None:
    if not for_us(ap, msg):
        return
    handler = COMMANDS.get(msg.command)
    if handler is None:
        result, reason = UNSUPPORTED, ""
    elif not all(p == p for p in params[:1]) and msg.command not in NAN_PARAM1_OK:
        result, reason = 2, "command refused: param1 is NaN"
    else:
        try:
            result, reason = handler(ap, params)  # type: ignore[arg-type]
        except (ValueError, OverflowError) as e:  # bad numbers in params: refuse, never die
            result, reason = 2, f"command refused: {e}"
    ap.counters["commands"] += 1
    if reason and result != 0:  # the reason first: a client that stops at the ACK has it already
        ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, reason)
    ap.gcs.send(ml.MAVLink_command_ack_message(msg.command, result, 0, 0, msg.get_srcSystem(),
                                               msg.get_srcComponent()))


@handles("COMMAND_LONG")
def command_long(ap: Autopilot, msg: Any) -> None:
    p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
    _run_command(ap, msg, tuple(float(x) for x in p))


@handles("COMMAND_INT")
def command_int(ap: Autopilot, msg: Any) -> None:
    # x, y, z become what COMMAND_LONG's param5..7 mean: degrees and m AMSL (see command_frames)
    x, y, z = command_int_xyz(int(msg.frame), int(msg.x), int(msg.y), float(msg.z), ap.home)
    p = (msg.param1, msg.param2, msg.param3, msg.param4, x, y, z)
    _run_command(ap, msg, tuple(float(v) for v in p))


@handles("SET_MODE")
def set_mode(ap: Autopilot, msg: Any) -> None:
    if msg.target_system not in (0, ap.sysid):
        return
    ap.mode_styles.learn(msg, "ardupilot" if int(msg.custom_mode) < 65536 else "px4")
    mode = mode_from_set_mode_message(int(msg.custom_mode))
    if mode is None:
        ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, f"mode refused: unknown custom mode {msg.custom_mode}")
        return
    result, reason = ap.commander.set_mode(mode, ap.t, guided=int(msg.custom_mode) == ARDUPILOT_GUIDED)
    ap.manual.mode_requested(ap, result == 0, int(msg.custom_mode) == ARDUPILOT_LOITER)
    if result != 0:
        ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, reason)


@handles("REQUEST_DATA_STREAM")
def request_data_stream(ap: Autopilot, msg: Any) -> None:
    """ArduPilot's stream request: DroneKit and Mission Planner send it on connecting, MAVProxy every 15 s once it
    has seen the vehicle (PX4 and its stations never do), so the station speaks ArduPilot's from here on
    (mode_style.py): its HEARTBEAT carries ArduCopter's mode numbers and it gets EKF_STATUS_REPORT. DroneKit's
    connect cannot go on before both: it raises on a mode number the ArduCopter table lacks, and ``is_armable``
    waits for the EKF report. The rates asked for are not taken: the streams are one set for every station on
    the link (SET_MESSAGE_INTERVAL changes them for all), at rates that are ArduPilot's default 4 Hz or more."""
    if msg.target_system not in (0, ap.sysid):
        return
    ap.mode_styles.learn(msg, ARDUPILOT)


MAX_SETPOINT_AGE_S = 0.5


def message_age(ap: Autopilot, msg: Any) -> float:
    """How old a stamped setpoint is on our clock (time_boot_ms is the sender's view of it);
    0 for unstamped, future or implausibly old stamps. A streamed trajectory is propagated by
    this age, so the vehicle follows it without the link's latency."""
    age = ap.t - float(msg.time_boot_ms) * 1e-3
    return age if 0.0 < age <= MAX_SETPOINT_AGE_S else 0.0


def _reject(ap: Autopilot, reason: str) -> None:
    ap.counters["setpoints_rejected"] += 1
    if ap.t - ap.last_reject_notice_t >= REJECT_NOTICE_INTERVAL_S:
        ap.last_reject_notice_t = ap.t
        ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, reason)


def accept_position_target(ap: Autopilot, msg: Any, parse: Callable[[], PositionGoal]) -> None:
    """A SET_POSITION_TARGET_* for us: refused where the airframe cannot hold a point, or when parse()
    finds it malformed (counted, with a STATUSTEXT); else the offboard goal, propagated by its age."""
    if not for_us(ap, msg):
        return
    caps = ap.airframe.capabilities
    if not caps.hover:
        _reject(ap, f"setpoint refused: {caps.no_hover_reason}")
        return
    try:
        goal = parse()
    except SetpointRejected as e:
        _reject(ap, str(e))
        return
    ap.offboard_position_goal(propagate_position(goal, message_age(ap, msg)))


@handles("SET_POSITION_TARGET_LOCAL_NED")
def set_position_target(ap: Autopilot, msg: Any) -> None:
    accept_position_target(ap, msg, lambda: position_goal_from_message(msg, ap.state))


@handles("SET_ATTITUDE_TARGET")
def set_attitude_target(ap: Autopilot, msg: Any) -> None:
    if not for_us(ap, msg):
        return
    if not ap.airframe.capabilities.independent_attitude:
        _reject(ap, "attitude refused: this airframe's attitude is not commandable")
        return
    try:
        goal = attitude_goal_from_message(msg, ap.navigator.max_tilt)
    except SetpointRejected as e:
        _reject(ap, str(e))
        return
    ap.offboard_attitude_goal(propagate_attitude(goal, message_age(ap, msg)))


@handles("TRI_SIM_FAULT")
def sim_fault(ap: Autopilot, msg: Any) -> None:
    """Fault injection is the simulator's: forward it over the sim link, as a router would. The health
    monitor sees the notice too, but only a clearing one acts (its estimators restart); an injected
    fault must be found from the feedback, as on a real vehicle (autopilot/health/monitor.py)."""
    ap.forward_to_sim(msg)
    ap.health.on_fault_notice(int(msg.fault), int(msg.index), float(msg.value), bool(msg.enable))


@handles("HEARTBEAT")
def heartbeat(ap: Autopilot, msg: Any) -> None:
    """A ground station is a HEARTBEAT of type MAV_TYPE_GCS, from any peer (QGroundControl, MAVProxy,
    MAVSDK all send one at 1 Hz): it feeds the link-loss failsafe (COM_DL_LOSS_T, NAV_DLL_ACT). Other
    vehicles' and companions' heartbeats are counted only."""
    ap.counters["heartbeats"] += 1
    if msg.type == ml.MAV_TYPE_GCS:
        ap.counters["gcs_heartbeats"] += 1
        ap.commander.gcs_heartbeat(ap.t)
