"""Sticks from a ground station, flown as the position-hold modes fly them.

Two inputs, as the two autopilots take them:

* PX4's MANUAL_CONTROL (QGroundControl's joystick and virtual joystick, MAVSDK's manual_control plugin):
  x forward, y right, r yaw right in [-1000, 1000], z throttle read as PX4 reads it, 0-1000 with 500 the
  centre (MAVLink allows down to -1000: below 0 is throttle at its bottom); INT16_MAX marks an axis the
  sender does not use (read as centred). Only for this system (``target``; 0 steers nothing, as in PX4).
* ArduPilot's RC_CHANNELS_OVERRIDE (MAVProxy's `rc 3 1700`, DroneKit's ``vehicle.channels.overrides``):
  ArduCopter's default RCMAP, channel 1 roll, 2 pitch (a low pulse is nose down: forward), 3 throttle,
  4 yaw, 1000-2000 µs about 1500. A channel at 0 is released (centred here: there is no radio behind
  it), at UINT16_MAX left as it was. Channels 5 and up (ArduCopter's mode switch) are not read.

Where they fly: POSCTL (PX4's position mode; ArduCopter's POSHOLD), and a pilot's LOITER: ArduCopter's LOITER
(5) from a station that speaks ArduPilot's modes, with no mode request or hold since (Commander.mode_requests)
and no activity of its own. PX4's Hold, BRAKE, a reposition, an orbit and the failsafes' holds take no sticks (PX4's
COM_RC_OVERRIDE is not implemented), nor do missions, GUIDED, offboard, RTL and landings, as in both
autopilots; nor does any mode while the estimator's GPS-loss failsafe flies.

How (PX4's position mode, linear beyond the MPC_HOLD_DZ deadzone), per axis: the horizontal sticks are a
velocity along and across the heading (the attitude reference's), full deflection MPC_VEL_MANUAL; the
throttle above its centre a climb up to MPC_Z_VEL_MAX_UP, below it a descent up to MPC_Z_VEL_MAX_DN; the yaw
stick a yaw rate up to MPC_MAN_Y_MAX (and the attitude reference's own rate limit). The navigator's reference
caps every speed at its own limits (GUID_MAX_SPD). A stick back in the centre brakes that axis (its goal
rides with the reference at a rate of zero: nothing pulls it back to where the stick was let go) and locks
it where it stopped. Armed on the ground, the throttle above its centre takes off, straight up until
LAND_BELOW_M above the ground; arming is refused while the throttle is above its centre (ArduCopter's
"Throttle too high"), unless forced. Below LAND_BELOW_M the throttle down lands (descent at MPC_LAND_SPEED,
touchdown disarms); the throttle centred during that landing stops it and holds, up climbs away.

Loss, on both clocks (vehicle time and the station's: vehicle time runs ahead of a joystick at --speed N):
MANUAL_CONTROL silent for COM_RC_LOSS_T while it flies POSCTL switches to Hold (AUTO.LOITER), announced, where
PX4 would hold and then return (NAV_RCL_ACT); an RC override silent for RC_OVERRIDE_TIME (ArduPilot's 3 s:
MAVProxy repeats its overrides once a second) centres the sticks (the vehicle holds) and forgets its
channels, as ArduPilot drops a timed-out override. A landing under way goes on. POSCTL can be selected
without any sticks (it holds; PX4 refuses it without manual control). An airframe that cannot hover takes no
sticks: POSCTL and LOITER are refused there (it circles), and PX4's orbit-mode stick adjustments are not
implemented.

Bad input is refused with a STATUSTEXT (one a second at most) and changes nothing: a MANUAL_CONTROL
with an axis outside its range (the whole message), an override pulse outside 800-2200 µs (that channel;
the message's other channels are taken, as MAVProxy repeats its whole override every second).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NamedTuple

from autopilot.gcs.handlers import handles
from autopilot.gcs.tick_hooks import tick_hook
from autopilot.guidance.goals import AttitudeGoal, PositionGoal
from autopilot.modes import FlightMode
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot

INT16_MAX = 32767  # MANUAL_CONTROL: this axis is not used by the sender
UINT16_MAX = 65535  # RC_CHANNELS_OVERRIDE: leave this channel as it is
RC_RELEASE = 0  # RC_CHANNELS_OVERRIDE: give this channel back (to a radio: none here)
PWM_MIN, PWM_MAX, PWM_MID = 1000, 2000, 1500
PWM_ACCEPTED = (800, 2200)  # beyond this a pulse is no stick (a radio's end points are within it)
STOPPED_M_S = 0.05  # an axis braking to a stop locks its position below this speed
STOPPED_RAD_S = 0.02  # and the yaw below this rate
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


def aux_pulses(msg: Any, before: list[int | None]) -> list[int | None]:
    """Channels 5-8 after an RC_CHANNELS_OVERRIDE: nothing flies them (no mode channel, no auxiliary
    functions), RC_CHANNELS reports them back (DroneKit's override example sets channels 5 and 6). A pulse
    outside PWM_ACCEPTED is not taken; UINT16_MAX keeps the channel; 0 gives it back."""
    out = list(before)
    for i in range(4):
        v = int(getattr(msg, f"chan{i + 5}_raw"))
        if v == RC_RELEASE:
            out[i] = None
        elif PWM_ACCEPTED[0] <= v <= PWM_ACCEPTED[1]:
            out[i] = v
    return out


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
    """The latest sticks, where they came from, the limits they are flown with, and what they fly now."""

    def __init__(self, max_speed_m_s: float, climb_m_s: float, descent_m_s: float) -> None:
        self.vel_manual = max_speed_m_s  # MPC_VEL_MANUAL
        self.vel_up = climb_m_s  # MPC_Z_VEL_MAX_UP
        self.vel_down = descent_m_s  # MPC_Z_VEL_MAX_DN
        self.yaw_rate_deg_s = 45.0  # MPC_MAN_Y_MAX (PX4's 150: these airframes' attitude references are slower)
        self.deadzone = 0.1  # MPC_HOLD_DZ
        self.loss_s = {MANUAL_CONTROL: 0.5, RC_OVERRIDE: 3.0}  # COM_RC_LOSS_T, RC_OVERRIDE_TIME
        self.sticks = CENTRED
        self.source: str | None = None  # which input the sticks came from last (None: none now)
        self.heard_t = -math.inf  # vehicle time of the last one
        self.heard_wall = -math.inf  # and the station's clock (Failsafes.wall_clock)
        self.pulses: list[int | None] = [None] * 4
        self.aux_pulses: list[int | None] = [None] * 4  # override channels 5-8: flown by nothing, reported back
        self.aux_heard_t = -math.inf  # when an override last set one of them (an override of 5-8 alone keeps
        self.aux_heard_wall = -math.inf  # no stick fresh, and was not reported at all)
        # the commander's mode request count just after ArduCopter's LOITER (5) was accepted from a station
        # speaking ArduPilot's modes (-1: none): while no other mode request or hold came since, it is a pilot's
        # LOITER, which takes sticks (PX4's Hold, BRAKE, a reposition, an orbit, a failsafe's hold do not)
        self.loiter_request = -1
        # what the sticks fly, per axis (north, east, down, yaw): the target, and whether the axis is still
        # braking to a stop (its target rides with the reference) or locked where it stopped
        self.active = False
        self.target = [0.0, 0.0, 0.0, 0.0]
        self.braking = [False, False, False, False]
        self.lost_announced = False
        self.last_notice_t = -math.inf
        self.refused = 0

    def fresh(self, t: float, wall: float) -> bool:
        """Heard within its loss time on either clock: vehicle time runs ahead of a joystick's (--speed N)."""
        if self.source is None:
            return False
        limit = self.loss_s[self.source]
        return t - self.heard_t <= limit or wall - self.heard_wall <= limit

    def aux_fresh(self, t: float, wall: float) -> bool:
        """An override set channels 5-8 within RC_OVERRIDE_TIME on either clock (ArduPilot drops it after)."""
        if all(p is None for p in self.aux_pulses):
            return False
        limit = self.loss_s[RC_OVERRIDE]
        return t - self.aux_heard_t <= limit or wall - self.aux_heard_wall <= limit

    def heard(self, ap: Autopilot, source: str, sticks: Sticks) -> None:
        if source == MANUAL_CONTROL:
            self.pulses = [None] * 4  # an override that comes back later starts from the centre
            self.aux_pulses = [None] * 4  # (and its channels 5-8 with it: the joystick is the input now)
        self.sticks, self.source = sticks, source
        self.heard_t, self.heard_wall = ap.t, ap.commander.failsafes.wall_clock()
        self.lost_announced = False

    def refuse(self, ap: Autopilot, reason: str) -> None:
        self.refused += 1
        if ap.t - self.last_notice_t >= NOTICE_INTERVAL_S:
            self.last_notice_t = ap.t
            ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, reason)

    def mode_requested(self, ap: Autopilot, accepted: bool, arducopter_loiter: bool) -> None:
        """A station's mode request (DO_SET_MODE, SET_MODE) was answered: a pilot's LOITER or not."""
        if accepted and arducopter_loiter:
            self.loiter_request = ap.commander.mode_requests

    def pilot_loiter(self, ap: Autopilot) -> bool:
        c = ap.commander
        return c.status.mode == FlightMode.AUTO_LOITER and c.mode_requests == self.loiter_request

    def throttle_up(self, ap: Autopilot) -> bool:
        """The sticks are live in a mode that flies them, the throttle above its centre (arming is refused)."""
        return (self.fresh(ap.t, ap.commander.failsafes.wall_clock()) and flies_sticks(ap)
                and shaped(self.sticks.up, self.deadzone) > 0.0)


@handles("MANUAL_CONTROL")
def manual_control(ap: Autopilot, msg: Any) -> None:
    if int(msg.target) != ap.sysid:  # as PX4: a joystick steers the system it names, never every one
        return
    try:
        sticks = sticks_from_manual_control(msg)
    except StickRefused as e:
        ap.manual.refuse(ap, str(e))
        return
    ap.manual.heard(ap, MANUAL_CONTROL, sticks)


@handles("RC_CHANNELS_OVERRIDE")
def rc_channels_override(ap: Autopilot, msg: Any) -> None:
    if int(msg.target_system) != ap.sysid or int(msg.target_component) not in (0, ap.compid):
        return
    m = ap.manual
    aux = aux_pulses(msg, m.aux_pulses)
    if any(int(getattr(msg, f"chan{i + 5}_raw")) != UINT16_MAX for i in range(4)):
        m.aux_heard_t, m.aux_heard_wall = ap.t, ap.commander.failsafes.wall_clock()
    m.aux_pulses = aux
    pulses, refused, taken = override_pulses(msg, m.pulses)
    if refused:
        m.refuse(ap, "RC override refused: " + "; ".join(refused))
    if not taken:
        return  # nothing taken (all refused, or all "leave as it is"): the sticks and their age stay
    m.pulses = pulses
    if all(p is None for p in pulses):  # every stick given back: no override any more (centred: they hold)
        m.sticks, m.source = CENTRED, None
        return
    m.heard(ap, RC_OVERRIDE, sticks_from_pulses(pulses))


def flies_sticks(ap: Autopilot) -> bool:
    """The mode takes sticks: POSCTL, or a pilot's LOITER with no activity of its own (a reposition, an orbit),
    on an airframe that hovers, on a GPS fix (the estimator's failsafe flies a GPS loss)."""
    c = ap.commander
    mode = c.status.mode
    if not ap.airframe.capabilities.hover or c.estimator_failsafe.gps_lost:
        return False
    if mode == FlightMode.POSCTL:
        return True
    return ap.manual.pilot_loiter(ap) and c.activity is None


def _on_loss(ap: Autopilot) -> None:
    """Once, where the sticks were flying the vehicle in the air: a landing goes on; POSCTL on MANUAL_CONTROL
    switches to Hold; an override's sticks centre (and its channels go back to the centre)."""
    m = ap.manual
    m.lost_announced = True
    if m.source == RC_OVERRIDE:
        m.pulses = [None] * 4  # ArduPilot drops a timed-out override: a later partial one starts from the centre
        m.aux_pulses = [None] * 4
    c = ap.commander
    if not (c.status.armed and c.status.flying):
        return
    if c.landing:
        ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, "manual control lost: landing continues")
    elif m.source == MANUAL_CONTROL and c.status.mode == FlightMode.POSCTL:
        c.hold(ap.t, ap.state)  # Hold, at the reference (PX4 would return after its delay: NAV_RCL_ACT)
        ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, "manual control lost: holding position (Hold)")
    else:
        ap.gcs.statustext(ml.MAV_SEVERITY_WARNING, "RC override timed out: sticks centred"
                          if m.source == RC_OVERRIDE else "manual control lost: sticks centred")


@tick_hook
def fly_sticks(ap: Autopilot) -> None:
    """Once per tick: the sticks as the navigator's goals where the mode flies them (see the module's text)."""
    m = ap.manual
    c = ap.commander
    st = c.status
    if st.mode != FlightMode.AUTO_LOITER:
        m.loiter_request = -1  # left LOITER (a failsafe may set a mode directly): a later hold is no pilot's
    if m.source is None and not m.active:
        return  # no sticks, nothing flown by them: the common case, a few attribute reads a tick
    if not flies_sticks(ap):
        m.active = False
        return
    fresh = m.fresh(ap.t, c.failsafes.wall_clock())
    if not fresh and m.source is not None and not m.lost_announced:
        _on_loss(ap)
        if not flies_sticks(ap):
            m.active = False
            return
    if not st.armed:
        m.active = False
        return
    s = m.sticks if fresh else CENTRED
    dz = m.deadzone
    fwd, right, up, yaw = shaped(s.forward, dz), shaped(s.right, dz), shaped(s.up, dz), shaped(s.yaw, dz)
    state = ap.state
    nav = ap.navigator
    if not st.flying:
        if up <= 0.0:
            return  # armed on the ground, throttle not above its centre: motors stay stopped
        c.lift_off(state)
        m.active = False
    if c.landing:
        if up < 0.0:
            return  # the landing the throttle asked for goes on
        c.landing = False  # throttle centred (hold) or up (climb away): no landing any more
        nav.set_vertical_speed_limit(None)
        m.active = False
    near_ground = c.height(state) < LAND_BELOW_M
    if near_ground:
        if up < 0.0:
            c.begin_land(state)
            m.active = False
            return
        fwd = right = 0.0  # straight up until clear of the ground, as PX4's take-off in position mode
    _fly(ap, fwd, right, up, yaw)


def _fly(ap: Autopilot, fwd: float, right: float, up: float, yaw: float) -> None:
    """Per axis, as PX4's position mode: a deflected stick is a rate (the target rides one tick ahead of the
    reference, the rate fed forward: no lag builds up to be caught up by overshooting it); a centred one brakes
    (the target rides with the reference, the rate goal zero: nothing pulls it back) and locks where it stopped
    (no drift, as a velocity of zero alone would have)."""
    m = ap.manual
    nav = ap.navigator
    refs = [*nav.pos_ref.axes, nav.att_ref[2]]
    if not m.active:
        m.target = [ax.p for ax in refs]
        m.braking = [True, True, True, True]
        m.active = True
    heading = refs[3].p
    ch, sh = math.cos(heading), math.sin(heading)
    v_fwd, v_right = fwd * m.vel_manual, right * m.vel_manual
    yaw_rate_max = min(math.radians(m.yaw_rate_deg_s), refs[3].v_max)  # the attitude reference's own limit
    rates = [v_fwd * ch - v_right * sh, v_fwd * sh + v_right * ch,
             -up * (m.vel_up if up > 0.0 else m.vel_down), yaw * yaw_rate_max]
    target, braking = m.target, m.braking
    for i in range(4):
        ax = refs[i]
        if rates[i] != 0.0:
            target[i] = ax.p + rates[i] * ap.dt
            braking[i] = True
        elif braking[i]:
            target[i] = ax.p
            braking[i] = abs(ax.v) > (STOPPED_RAD_S if i == 3 else STOPPED_M_S)
    moving = any(rates[i] != 0.0 or braking[i] for i in range(3))
    nav.set_position_goal(PositionGoal((target[0], target[1], target[2]),
                                       (rates[0], rates[1], rates[2]) if moving else None, None, None, None))
    roll, pitch, _ = nav.attitude_goal.euler
    turning = rates[3] != 0.0 or braking[3]
    nav.set_attitude_goal(AttitudeGoal((roll, pitch, target[3]), (0.0, 0.0, rates[3]) if turning else None))
