"""COMMAND_LONG / COMMAND_INT handlers, one function per MAV_CMD, registered in one table.

Each returns (MAV_RESULT, reason). Unknown commands get MAV_RESULT_UNSUPPORTED, never silence.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from autopilot.commander import ACCEPTED, DENIED, FAILED, UNSUPPORTED
from autopilot.gcs.mode_style import ARDUPILOT
from autopilot.gcs.on_request import ON_REQUEST
from autopilot.gcs.telemetry import STREAMS
from autopilot.modes import ARDUPILOT_GUIDED, ARDUPILOT_LOITER, FlightMode, do_set_mode_style, mode_from_do_set_mode
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot

Params = tuple[float, float, float, float, float, float, float]
Handler = Callable[["Autopilot", Params], tuple[int, str]]
COMMANDS: dict[int, Handler] = {}

FORCE_DISARM_MAGIC = 21196  # MAVLink's param2 value that forces a disarm in the air (and PX4's forced arming)
FORCE_ARM_MAGIC = 2989  # ArduPilot's param2 value that forces arming (MAVProxy's `arm throttle force`)


def command(cmd_id: int) -> Callable[[Handler], Handler]:
    def deco(fn: Handler) -> Handler:
        COMMANDS[cmd_id] = fn
        return fn

    return deco


@command(ml.MAV_CMD_COMPONENT_ARM_DISARM)
def arm_disarm(ap: Autopilot, p: Params) -> tuple[int, str]:
    # param2 compared as a float: MAVSDK's plain arm and disarm send it as NaN ("not forced"), which int() refused
    if p[0] == 1.0:
        if ap.terminated and not ap.commander.status.armed:
            return DENIED, "arming refused: the flight was terminated (reboot the autopilot)"
        force = p[1] in (FORCE_DISARM_MAGIC, FORCE_ARM_MAGIC)
        if not force and not ap.commander.status.armed and ap.manual.throttle_up(ap):
            # ArduCopter's "Throttle too high": armed, the vehicle would leave the ground at once
            return DENIED, "arming refused: throttle above its centre (the sticks would take off at once)"
        why = "" if force or ap.commander.status.armed else ap.fence.arming_refusal(ap)
        if why:
            return DENIED, why
        return ap.commander.arm(ap.t, force=force)
    if p[0] == 0.0:
        return ap.commander.disarm(ap.t, force=p[1] == FORCE_DISARM_MAGIC)
    return DENIED, f"arm/disarm refused: param1 must be 0 or 1, got {p[0]}"


def terminate(ap: Autopilot, why: str) -> None:
    """Flight termination, as PX4's: the motors stop wherever the vehicle is, and it stays disarmed until the
    autopilot reboots (MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, autopilot/reboot.py, or a new tri-sil)."""
    ap.terminated = True
    ap.commander.emergency_disarm(ml.MAV_SEVERITY_CRITICAL, f"{why}: flight terminated, motors off (reboot to arm)")


@command(ml.MAV_CMD_DO_FLIGHTTERMINATION)
def do_flight_termination(ap: Autopilot, p: Params) -> tuple[int, str]:
    """param1 above 0.5 terminates (MAVSDK's action.terminate); below it there is nothing to undo."""
    if not p[0] > 0.5:
        return ACCEPTED, ""
    terminate(ap, "MAV_CMD_DO_FLIGHTTERMINATION")
    return ACCEPTED, ""


@command(ml.MAV_CMD_DO_SET_MODE)
def do_set_mode(ap: Autopilot, p: Params) -> tuple[int, str]:
    if not int(p[0]) & ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return DENIED, "mode refused: only custom modes are supported"
    styles = ap.mode_styles
    msg = ap.current_message
    styles.learn(msg, do_set_mode_style(p[1], p[2]))
    style = styles.style(msg)
    mode = mode_from_do_set_mode(p[1], p[2], style)
    if mode is None:
        return DENIED, f"mode refused: unknown mode {p[1]:.0f}/{p[2]:.0f}"
    guided = mode == FlightMode.OFFBOARD and (style == ARDUPILOT or int(p[1]) == ARDUPILOT_GUIDED and int(p[2]) == 0)
    result, reason = ap.commander.set_mode(mode, ap.t, guided=guided)
    ap.manual.mode_requested(ap, result == ACCEPTED, mode == FlightMode.AUTO_LOITER and style == ARDUPILOT
                             and int(p[1]) == ARDUPILOT_LOITER)
    return result, reason


@command(ml.MAV_CMD_NAV_TAKEOFF)
def nav_takeoff(ap: Autopilot, p: Params) -> tuple[int, str]:
    # param7 is the altitude. Home is at home_alt AMSL (0 m by default), so reading param7 as
    # AMSL (PX4/QGC) or relative to home (ArduPilot/MAVProxy) agree at the default home.
    alt = None if math.isnan(p[6]) else p[6] - ap.home[2]
    return ap.commander.takeoff(alt, ap.t)


@command(ml.MAV_CMD_NAV_LAND)
def nav_land(ap: Autopilot, p: Params) -> tuple[int, str]:
    return ap.commander.land(ap.t)


@command(ml.MAV_CMD_SET_MESSAGE_INTERVAL)
def set_message_interval(ap: Autopilot, p: Params) -> tuple[int, str]:
    msg_id = int(p[0])
    name = next((n for n in STREAMS if getattr(ml, f"MAVLINK_MSG_ID_{n}", None) == msg_id), None)
    if name is None:
        return UNSUPPORTED, f"no stream for message id {msg_id}"
    interval = p[1]
    if interval == 0:
        ap.telemetry.set_interval(name, None)
    elif interval < 0:
        ap.telemetry.set_interval(name, 0)
    else:
        ap.telemetry.set_interval(name, max(int(interval), int(1e6 / ap.loop_rate_hz)))
    return ACCEPTED, ""


@command(ml.MAV_CMD_REQUEST_MESSAGE)
def request_message(ap: Autopilot, p: Params) -> tuple[int, str]:
    msg_id = int(p[0])
    answer = ON_REQUEST.get(msg_id)  # request-only messages (AUTOPILOT_VERSION, AVAILABLE_MODES, ...)
    if answer is not None:
        result, reason, msgs = answer(ap, p)
        ap.gcs_outbox.extend(msgs)  # sent after the COMMAND_ACK, as the command protocol says
        return result, reason
    name = next((n for n in STREAMS if getattr(ml, f"MAVLINK_MSG_ID_{n}", None) == msg_id), None)
    if name is None:
        return UNSUPPORTED, f"message id {msg_id} cannot be requested"
    msg = STREAMS[name][1](ap)
    if msg is None:
        return FAILED, f"{name} not available yet"
    ap.gcs_outbox.append(msg)
    return ACCEPTED, ""
