"""Sticks from a ground station, flown as the position-hold modes fly them.

Two inputs, as the two autopilots take them:

* PX4's MANUAL_CONTROL (QGroundControl's joystick and virtual joystick, MAVSDK's manual_control plugin):
  x forward, y right, r yaw right in [-1000, 1000], z throttle read as PX4 reads it, 0-1000 with 500 the
  centre (MAVLink allows down to -1000: below 0 is throttle at its bottom);
  INT16_MAX marks an axis the sender does not use (read as centred). Lost after COM_RC_LOSS_T.
* ArduPilot's RC_CHANNELS_OVERRIDE (MAVProxy's `rc 3 1700`, DroneKit's ``vehicle.channels.overrides``):
  ArduCopter's default RCMAP, channel 1 roll, 2 pitch (a low pulse is nose down: forward), 3 throttle,
  4 yaw, 1000-2000 µs about 1500. A channel at 0 is released (centred here: there is no radio behind
  it), at UINT16_MAX left as it was. Lost after RC_OVERRIDE_TIME (ArduPilot's 3 s: MAVProxy repeats
  its overrides once a second).

Where they fly: POSCTL (PX4's position mode; ArduCopter's POSHOLD), and LOITER when the station that
sends them speaks ArduPilot's modes (ArduCopter's LOITER is a pilot's mode; PX4's Hold ignores sticks,
as PX4 does without COM_RC_OVERRIDE, which is not implemented). Elsewhere (missions, GUIDED, offboard,
RTL, landing) they are ignored, as both autopilots do outside their manual modes.

How (PX4's position mode, linear beyond the MPC_HOLD_DZ deadzone): the horizontal sticks are a velocity
along and across the heading, full deflection MPC_VEL_MANUAL; the throttle above its centre a climb up to
MPC_Z_VEL_MAX_UP, below it a descent up to MPC_Z_VEL_MAX_DN; the yaw stick a yaw rate up to MPC_MAN_Y_MAX.
Sticks back in the centre: hold where the reference comes to a stop (its speed braked at its
acceleration limit, not pulled back to where the sticks were let go). Armed on the ground, the throttle
above its centre takes off (PX4's position mode and ArduCopter's LOITER both do); near the ground
(below LAND_BELOW_M) a descent becomes the landing, touchdown disarms, and the throttle up again during
it climbs away.

Loss (the choice here, written down): a MANUAL_CONTROL stream that stops while it flies POSCTL switches to
Hold (AUTO.LOITER), announced, where PX4 would hold and then return (NAV_RCL_ACT); an RC override that
times out centres the sticks (the vehicle holds), as ArduPilot returns a timed-out channel to a radio
that here is not there. An airframe that cannot hover takes no sticks: POSCTL and LOITER are refused
there (it circles), and PX4's orbit-mode stick adjustments are not implemented.

Bad input is refused with a STATUSTEXT (one a second at most) and changes nothing: a MANUAL_CONTROL
with an axis outside its range (the whole message), an override pulse outside 800-2200 µs (that channel;
the message's other channels are taken, as MAVProxy repeats its whole override every second).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NamedTuple

from autopilot.gcs.handlers import for_us, handles
from autopilot.gcs.mode_style import ARDUPILOT
from autopilot.gcs.tick_hooks import tick_hook
from autopilot.guidance.goals import PositionGoal
from autopilot.modes import FlightMode
from autopilot.types import Vec3
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot

INT16_MAX = 32767  # MANUAL_CONTROL: this axis is not used by the sender
UINT16_MAX = 65535  # RC_CHANNELS_OVERRIDE: leave this channel as it is
RC_RELEASE = 0  # RC_CHANNELS_OVERRIDE: give this channel back (to a radio: none here)
PWM_MIN, PWM_MAX, PWM_MID = 1000, 2000, 1500
PWM_ACCEPTED = (800, 2200)  # beyond this a pulse is no stick (a radio's end points are within it)
LAND_BELOW_M = 0.5  # height above the ground below which a descent on the sticks becomes the landing
NOTICE_INTERVAL_S = 1.0
MANUAL_CONTROL, RC_OVERRIDE = "MANUAL_CONTROL", "RC_CHANNELS_OVERRIDE"


class Sticks(NamedTuple):
    forward: float  # each in [-1, 1]; 0 centred
    right: float
    up: float
    yaw: float


CENTRED = Sticks(0.0, 0.0, 0.0, 0.0)


class StickRefused(ValueError):
    pass


def sticks_from_manual_control(msg: Any) -> Sticks:
    """PX4's MANUAL_CONTROL axes as sticks (INT16_MAX: not used, centred); StickRefused out of range."""
    def axis(name: str, lo: int, hi: int) -> int | None:
        v = int(getattr(msg, name))
        if v == INT16_MAX:
            return None
        if not lo <= v <= hi:
            raise StickRefused(f"manual control refused: {name} {v} outside [{lo}, {hi}]")
        return v

    x, y, r = axis("x", -1000, 1000), axis("y", -1000, 1000), axis("r", -1000, 1000)
    z = axis("z", -1000, 1000)  # MAVLink's range; PX4 reads the throttle as 0..1000 about 500, below 0 as 0
    return Sticks(0.0 if x is None else x / 1000.0, 0.0 if y is None else y / 1000.0,
                  0.0 if z is None else (max(z, 0) - 500) / 500.0, 0.0 if r is None else r / 1000.0)


def override_pulses(msg: Any, before: list[int | None]) -> tuple[list[int | None], list[str], int]:
    """Channels 1-4 after an RC_CHANNELS_OVERRIDE (None: released), why any channel was refused (a pulse that
    is none: that channel keeps its value, the others are taken), and how many channels were taken."""
    out, refused, taken = list(before), [], 0
    for i in range(4):
        v = int(getattr(msg, f"chan{i + 1}_raw"))
        if v == UINT16_MAX:
            continue
        if v == RC_RELEASE or PWM_ACCEPTED[0] <= v <= PWM_ACCEPTED[1]:
            out[i] = None if v == RC_RELEASE else v
            taken += 1
        else:
            refused.append(f"channel {i + 1} at {v} us outside [{PWM_ACCEPTED[0]}, {PWM_ACCEPTED[1]}]")
    return out, refused, taken


def sticks_from_pulses(pulses: list[int | None]) -> Sticks:
    def unit(v: int | None) -> float:
        if v is None:
            return 0.0
        return (min(max(v, PWM_MIN), PWM_MAX) - PWM_MID) / (PWM_MAX - PWM_MID)

    roll, pitch, throttle, yaw = (unit(v) for v in pulses)
    return Sticks(-pitch, roll, throttle, yaw)  # ArduCopter: channel 2 low is nose down, forward


def shaped(v: float, deadzone: float) -> float:
    """Zero within the deadzone, then linear to full deflection (no jump at its edge)."""
    a = abs(v)
    if a <= deadzone:
        return 0.0
    return math.copysign(min(1.0, (a - deadzone) / (1.0 - deadzone)), v)


class ManualControl:
    """The latest sticks, where they came from, and the limits they are flown with."""

    def __init__(self, max_speed_m_s: float, climb_m_s: float, descent_m_s: float) -> None:
        self.vel_manual = max_speed_m_s  # MPC_VEL_MANUAL
        self.vel_up = climb_m_s  # MPC_Z_VEL_MAX_UP
        self.vel_down = descent_m_s  # MPC_Z_VEL_MAX_DN
        self.yaw_rate_deg_s = 45.0  # MPC_MAN_Y_MAX (PX4's 150: these airframes' attitude references are slower)
        self.deadzone = 0.1  # MPC_HOLD_DZ
        self.loss_s = {MANUAL_CONTROL: 0.5, RC_OVERRIDE: 3.0}  # COM_RC_LOSS_T, RC_OVERRIDE_TIME
        self.sticks = CENTRED
        self.source: str | None = None  # which input the sticks came from last (None: never any)
        self.heard_t = -math.inf
        self.from_ardupilot_station = False
        self.pulses: list[int | None] = [None] * 4
        self.target: list[float] | None = None  # the position the sticks fly (None: they fly nothing now)
        self.last_vel = [0.0, 0.0, 0.0]  # the sticks' velocity of the last tick (NED, m/s)
        self.lost_announced = False
        self.last_notice_t = -math.inf
        self.refused = 0

    def fresh(self, t: float) -> bool:
        return self.source is not None and t - self.heard_t <= self.loss_s[self.source]

    def heard(self, ap: Autopilot, msg: Any, source: str, sticks: Sticks) -> None:
        self.sticks, self.source, self.heard_t = sticks, source, ap.t
        self.from_ardupilot_station = ap.mode_styles.style(msg) == ARDUPILOT
        self.lost_announced = False

    def refuse(self, ap: Autopilot, reason: str) -> None:
        self.refused += 1
        if ap.t - self.last_notice_t >= NOTICE_INTERVAL_S:
            self.last_notice_t = ap.t
            ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, reason)


@handles("MANUAL_CONTROL")
def manual_control(ap: Autopilot, msg: Any) -> None:
    if int(msg.target) not in (0, ap.sysid):
        return
    try:
        sticks = sticks_from_manual_control(msg)
    except StickRefused as e:
        ap.manual.refuse(ap, str(e))
        return
    ap.manual.heard(ap, msg, MANUAL_CONTROL, sticks)


@handles("RC_CHANNELS_OVERRIDE")
def rc_channels_override(ap: Autopilot, msg: Any) -> None:
    if not for_us(ap, msg):
        return
    m = ap.manual
    pulses, refused, taken = override_pulses(msg, m.pulses)
    if refused:
        m.refuse(ap, "RC override refused: " + "; ".join(refused))
    if not taken:
        return  # nothing taken (all refused, or all "leave as it is"): the sticks and their age stay
    m.pulses = pulses
    if all(p is None for p in pulses):  # every stick given back: no override any more
        m.sticks, m.source = CENTRED, None
        return
    m.heard(ap, msg, RC_OVERRIDE, sticks_from_pulses(pulses))


def _flies_sticks(ap: Autopilot) -> bool:
    mode = ap.commander.status.mode
    m = ap.manual
    return mode == FlightMode.POSCTL or (mode == FlightMode.AUTO_LOITER and m.from_ardupilot_station)


def _stopping_point(ap: Autopilot, axis: int) -> float:
    """Where the position reference stops on this axis when braked at its acceleration limit from its speed now."""
    ax = ap.navigator.pos_ref.axes[axis]
    return ax.p + ax.v * abs(ax.v) / (2.0 * ax.a_max)


def _hold_target(ap: Autopilot) -> Vec3:
    """The target with every axis the sticks were moving along put where that axis comes to a stop."""
    m = ap.manual
    target = list(m.target) if m.target is not None else [_stopping_point(ap, i) for i in range(3)]
    for i in range(3):
        if m.last_vel[i] != 0.0:
            target[i] = _stopping_point(ap, i)
    return (target[0], target[1], target[2])


def _on_loss(ap: Autopilot) -> None:
    """Announced once, where the sticks were flying the vehicle: nothing else changes where they were not."""
    m = ap.manual
    if m.lost_announced or m.source is None:
        return
    m.lost_announced = True
    c = ap.commander
    if not (c.status.armed and _flies_sticks(ap) and ap.airframe.capabilities.hover):
        return
    if m.source == MANUAL_CONTROL and c.status.mode == FlightMode.POSCTL and c.status.flying:
        c.hold(ap.t, ap.state)  # Hold, at the reference (PX4 would return after its delay: NAV_RCL_ACT)
        ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, "manual control lost: holding position (Hold)")
    else:
        ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, "RC override timed out: sticks centred"
                          if m.source == RC_OVERRIDE else "manual control lost: sticks centred")


@tick_hook
def fly_sticks(ap: Autopilot) -> None:
    """Once per tick: the sticks as the navigator's goal where the mode flies them (see the module's text)."""
    m = ap.manual
    fresh = m.fresh(ap.t)
    if not fresh:
        _on_loss(ap)
    c = ap.commander
    st = c.status
    if not (fresh and st.armed and _flies_sticks(ap) and ap.airframe.capabilities.hover):
        if m.target is not None and st.flying and not c.landing and _flies_sticks(ap):
            ap.navigator.set_position_goal(PositionGoal(_hold_target(ap), None, None, None, None))
        m.target = None
        return
    dz = m.deadzone
    s = m.sticks
    fwd, right, up, yaw = shaped(s.forward, dz), shaped(s.right, dz), shaped(s.up, dz), shaped(s.yaw, dz)
    state = ap.state
    nav = ap.navigator
    if not st.flying:
        if up <= 0.0:
            return  # armed on the ground, throttle not above its centre: motors stay stopped
        c.lift_off(state)
    if c.landing:
        if up <= 0.0:
            return  # the landing the sticks asked for goes on
        c.landing = False  # throttle up during it: climb away
        nav.set_vertical_speed_limit(None)
    if up < 0.0 and c.height(state) < LAND_BELOW_M:
        c.begin_land(state)
        m.target = None
        return
    heading = nav.attitude_goal.euler[2]
    ch, sh = math.cos(heading), math.sin(heading)
    v_fwd, v_right = fwd * m.vel_manual, right * m.vel_manual
    v_down = -up * (m.vel_up if up > 0.0 else m.vel_down)
    vel = [v_fwd * ch - v_right * sh, v_fwd * sh + v_right * ch, v_down]
    # per axis, as PX4's position mode: a deflected stick is a velocity (the target rides one tick ahead of
    # the reference, the velocity fed forward: no lag builds up to be caught up by overshooting the speed), a
    # centred one holds where that axis came to a stop (it does not drift as a velocity of zero would)
    if m.target is None:
        m.target = [_stopping_point(ap, i) for i in range(3)]
        m.last_vel = [0.0, 0.0, 0.0]
    target = m.target
    axes = nav.pos_ref.axes
    for i in range(3):
        if vel[i] != 0.0:
            target[i] = axes[i].p + vel[i] * ap.dt
        elif m.last_vel[i] != 0.0:
            target[i] = _stopping_point(ap, i)
    m.last_vel = vel
    moving = any(v != 0.0 for v in vel)
    nav.set_position_goal(PositionGoal((target[0], target[1], target[2]), (vel[0], vel[1], vel[2]) if moving else None,
                                       None, None, math.radians(yaw * m.yaw_rate_deg_s)))
