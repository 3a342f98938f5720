"""Failsafes the commander runs every tick: crash and flip detection, the uncontrollable vehicle,
ground-station link loss. Everything is on the autopilot clock (sim time in lockstep).

Crash check (ArduPilot's Copter crash_check is the anchor; FS_CRASH_CHECK enables all of it).
Armed and flying, at the ground (the centre of mass within AT_GROUND_M of its resting height), the
speed below FS_CRASH_SPD, for FS_CRASH_T seconds without a break, and

* **lost control**: the thrust axis (body z) is more than FS_CRASH_ANG from the one commanded.
  ArduPilot's angle error is this same thrust-vector angle, so a heading error never counts
  (paper 002's body spins about the vertical: its yaw has no setpoint). What "commanded" means
  comes from the airframe's capabilities: with independent attitude (papers 000, 001) it is the
  attitude reference the controller tracks (a held 0.3 rad roll is no error); otherwise (paper
  002: roll and pitch are zero dynamics with no setpoint) it is the vertical. An airframe that
  can hover must also be more than FS_CRASH_POS from its position reference: an over-actuated
  vehicle that gives up attitude to hold its position (a weak motor) is flying, not crashed.
  ArduPilot also asks for a lean of 15 degrees and a filtered acceleration below 3 m/s^2; here
  the speed limit alone says "not moving", and no lean is required: the error is to our own
  references, not to a pilot's sticks.
* **stuck at the ground**: its reference more than FS_CRASH_POS above it, outside a landing. The
  simulator rests a vehicle that hits the ground levelled, so this is what a crash in the air
  looks like afterwards (issue 9: a dead motor left the vehicle on the ground, armed, IN_AIR,
  holding 3 m). It also catches a take-off that never leaves the ground.

Unlike ArduPilot, nothing here disarms in the air. A copter that cannot hold its attitude cannot
fly; an over-actuated one can: paper 000's vehicle without the NDOB under eq. 40 (scenario
exp2-no-ndob) flies for seconds 52 degrees off its attitude and over a metre off its position,
nearly still, and an in-air crash check disarmed it there. A vehicle that cannot be controlled in
the air is the health monitor's verdict (below); a vehicle stuck in the air (a tree) is not
detected.

Flip check (PX4's failure-detector parameters FD_FAIL_R / FD_FAIL_P and their trigger times):
armed, flying or not, within AT_GROUND_M of the ground, |roll| beyond FD_FAIL_R for
FD_FAIL_R_TTRI or |pitch| beyond FD_FAIL_P for FD_FAIL_P_TTRI. In the air these angles only
warn in PX4 unless flight termination is enabled; here they are not acted on in the air (a
disarmed vehicle falls; one still powered may recover).

Each of these disarms at once (motors stop: the vehicle is ON_GROUND), says why in a STATUSTEXT
of severity EMERGENCY ("crash detected: ..."), and stops the activity (mission, RTL, circle). Only
a new arm command arms again, and arming is refused while the vehicle lies flipped.

Uncontrollable vehicle (the health monitor's verdict, `health.uncontrollable` / `health.reason`,
read through the commander's `health` port; a dead motor on the 9-input airframe): announced
(EMERGENCY, with the reason), then the airframe's AUTO.LAND (a straight descent at MPC_LAND_SPEED,
or paper 002's shrinking circle) with whatever the allocator can still give: no mode can do more
than ask for a slow, level descent, and the allocator's best effort is the physics' limit. While
the verdict stands, ground contact (Commander.touching_ground: the estimator's on_ground, or the
landing detector's height) disarms at once, without the landing detector's 0.5 s, in
any mode; armed on the ground it disarms; arming is refused. A verdict that clears is announced;
the vehicle keeps landing (a ground station may change the mode).

Ground-station link loss (PX4's COM_DL_LOSS_T and NAV_DLL_ACT numbering): a ground station is a
HEARTBEAT of type MAV_TYPE_GCS from any peer. The check starts with the first one (a vehicle that
never heard a ground station, e.g. flown by tri-gcs, which sends none, never fails safe). Silence
for COM_DL_LOSS_T seconds, in any mode: announced (CRITICAL), and if flying the action:
1 hold (AUTO.LOITER; a circle where the airframe cannot hover), 2 return (AUTO.RTL; AUTO.LAND if
refused), 3 land (AUTO.LAND); 0 announces only. An action never undoes a stronger one already
flying (a landing outranks a return, which outranks a hold). Armed on the ground, it disarms (a
take-off nobody watches is no take-off). Disarmed, it only announces. It is taken once per loss:
the first heartbeat after it is announced as "regained" and, as in PX4, the vehicle stays in the
failsafe mode. Heartbeats come at the ground station's wall-clock rate, the vehicle runs on its
own time: the link counts as lost only when COM_DL_LOSS_T has passed on both clocks, so at
--speed max a 1 Hz heartbeat (many vehicle seconds apart) is no loss, and a simulator slower than
real time does not make a silent ground station look alive either: the vehicle clock decides there.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

from autopilot.modes import FlightMode
from autopilot.types import VehicleState

if TYPE_CHECKING:
    from autopilot.commander import Commander

EMERGENCY, CRITICAL, INFO = 0, 2, 6  # MAV_SEVERITY

AT_GROUND_M = 0.5  # centre of mass this close to its resting height: at the ground (lying on a side too)

# NAV_DLL_ACT (PX4's numbers; 5 terminate and 6 disarm are not offered)
DLL_DISABLED, DLL_HOLD, DLL_RTL, DLL_LAND = 0, 1, 2, 3


class HealthView(Protocol):
    """What the failsafes read of the actuator-health monitor (autopilot/health/monitor.py HealthMonitor)."""

    @property
    def uncontrollable(self) -> bool: ...  # no allocation can balance the vehicle

    @property
    def reason(self) -> str: ...


@dataclass
class FailsafeSettings:
    """Live values of the failsafe parameters (autopilot/params/vehicle.py), in SI units."""

    crash_check: bool = True  # FS_CRASH_CHECK
    crash_angle_rad: float = math.radians(30.0)  # FS_CRASH_ANG
    crash_speed_m_s: float = 1.0  # FS_CRASH_SPD
    crash_position_m: float = 1.0  # FS_CRASH_POS
    crash_time_s: float = 2.0  # FS_CRASH_T
    flip_roll_rad: float = math.radians(60.0)  # FD_FAIL_R
    flip_pitch_rad: float = math.radians(60.0)  # FD_FAIL_P
    flip_roll_time_s: float = 0.3  # FD_FAIL_R_TTRI
    flip_pitch_time_s: float = 0.3  # FD_FAIL_P_TTRI
    gcs_loss_timeout_s: float = 10.0  # COM_DL_LOSS_T
    gcs_loss_action: int = DLL_RTL  # NAV_DLL_ACT

    @classmethod
    def from_section(cls, f: Mapping[str, Any]) -> FailsafeSettings:
        """From an airframe's autopilot.failsafe section (keys it lacks keep the defaults above)."""
        d = cls()

        def num(key: str, default: float) -> float:
            return float(f.get(key, default))

        return cls(
            crash_check=bool(num("crash_check", d.crash_check)),
            crash_angle_rad=math.radians(num("crash_angle_deg", math.degrees(d.crash_angle_rad))),
            crash_speed_m_s=num("crash_speed_m_s", d.crash_speed_m_s),
            crash_position_m=num("crash_position_error_m", d.crash_position_m),
            crash_time_s=num("crash_time_s", d.crash_time_s),
            flip_roll_rad=math.radians(num("flip_roll_deg", math.degrees(d.flip_roll_rad))),
            flip_pitch_rad=math.radians(num("flip_pitch_deg", math.degrees(d.flip_pitch_rad))),
            flip_roll_time_s=num("flip_roll_time_s", d.flip_roll_time_s),
            flip_pitch_time_s=num("flip_pitch_time_s", d.flip_pitch_time_s),
            gcs_loss_timeout_s=num("gcs_loss_timeout_s", d.gcs_loss_timeout_s),
            gcs_loss_action=int(num("gcs_loss_action", d.gcs_loss_action)),
        )


class Persistence:
    """How long a condition has held without a break (s); 0 while it does not hold."""

    def __init__(self) -> None:
        self.since: float | None = None

    def update(self, holds: bool, t: float) -> float:
        if not holds:
            self.since = None
            return 0.0
        if self.since is None:
            self.since = t
        return t - self.since

    def reset(self) -> None:
        self.since = None


def returning_to(activity: object) -> str:
    """What a return is doing, for its announcements: "returning home", or to the rally point it chose (the
    ``return_name`` of mission/rtl.py's ReturnToLaunch or of the circle motion's return; mission/rally.py)."""
    name = getattr(activity, "return_name", "home")
    return "returning home" if name == "home" else f"returning to {name}"


def body_z_ned(q: tuple[float, float, float, float]) -> tuple[float, float, float]:
    """The body z axis (down through the rotors' thrust) in NED, of a body->NED quaternion."""
    w, x, y, z = q
    return (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))


def euler_body_z_ned(roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    """The body z axis in NED of ZYX Euler angles (the third column of Rz Ry Rx)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return (sr * sy + cr * sp * cy, cr * sp * sy - sr * cy, cr * cp)


def angle_between(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    """Angle (rad) between two unit vectors."""
    c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    return math.acos(max(-1.0, min(1.0, c)))


VERTICAL = (0.0, 0.0, 1.0)


class Failsafes:
    """The commander's failsafes. The port is the commander itself: its status, navigator references,
    mode requests (hold, set_mode) and emergency_disarm; the health monitor through commander.health."""

    def __init__(self, commander: Commander, section: Mapping[str, Any]) -> None:
        self.c = commander
        self.settings = FailsafeSettings.from_section(section)
        self._lost_control = Persistence()
        self._stuck = Persistence()
        self._flip_roll = Persistence()
        self._flip_pitch = Persistence()
        self.crashes = 0
        self.crash_reason = ""
        self._uncontrollable = False
        self.last_gcs_heartbeat_t: float | None = None  # None: no ground station heard yet
        self.wall_clock: Callable[[], float] = time.monotonic  # the ground station's clock (tests set it)
        self._last_gcs_heartbeat_wall = 0.0
        self.gcs_lost = False

    # --- inputs ----------------------------------------------------------------------------------

    def gcs_heartbeat(self, t: float) -> None:
        """A HEARTBEAT of type MAV_TYPE_GCS arrived (from any peer) at vehicle time t."""
        self.last_gcs_heartbeat_t = t
        self._last_gcs_heartbeat_wall = self.wall_clock()
        if self.gcs_lost:
            self.gcs_lost = False
            st = self.c.status
            self.c.notify(INFO, "ground-station link regained" + (f": {st.mode.label} continues" if st.armed else ""))

    def health_verdict(self) -> tuple[bool, str]:
        """(uncontrollable, reason) from the health port, read defensively (it may not exist)."""
        h = self.c.health
        if h is None or not bool(getattr(h, "uncontrollable", False)):
            return False, ""
        return True, str(getattr(h, "reason", "") or "no allocation can balance the vehicle")

    # --- queries ---------------------------------------------------------------------------------

    def arming_refusal(self, state: VehicleState) -> str:
        """Why arming must be refused now ("" if it may go ahead)."""
        bad, reason = self.health_verdict()
        if bad:
            return f"arming refused: uncontrollable: {reason}"
        s = self.settings
        roll, pitch, _ = state.euler
        if s.crash_check and (abs(roll) > s.flip_roll_rad or abs(pitch) > s.flip_pitch_rad):
            return f"arming refused: tilted (roll {math.degrees(roll):.0f}, pitch {math.degrees(pitch):.0f} deg)"
        return ""

    def tilt_error(self, state: VehicleState) -> float:
        """Angle (rad) between the body z axis and the one commanded (the vertical where the airframe's
        attitude has no setpoint)."""
        if self.c.capabilities.independent_attitude:
            a0, a1, a2 = self.c.nav.att_ref
            wanted = euler_body_z_ned(a0.p, a1.p, a2.p)
        else:
            wanted = VERTICAL
        return angle_between(body_z_ned(state.quat), wanted)

    def reference_z(self) -> float:
        """NED z the vehicle is meant to be at: the circle's altitude while it circles, else the reference."""
        circle = self.c.nav.circle
        return circle.centre_ned[2] if circle is not None else self.c.nav.pos_ref.pos[2]

    # --- per tick --------------------------------------------------------------------------------

    def update(self, t: float, state: VehicleState) -> None:
        self._check_health(t, state)
        self._check_crash(t, state)
        self._check_gcs_link(t)

    def _check_health(self, t: float, state: VehicleState) -> None:
        c, st = self.c, self.c.status
        bad, reason = self.health_verdict()
        if bad and not self._uncontrollable:
            self._uncontrollable = True
            if st.armed and st.flying:
                c.notify(EMERGENCY, f"uncontrollable: {reason}: emergency landing")
                c.set_mode(FlightMode.AUTO_LAND, t)
            elif st.armed:
                c.emergency_disarm(EMERGENCY, f"uncontrollable: {reason}: disarmed")
                return
            else:
                c.notify(CRITICAL, f"uncontrollable: {reason}")
        elif not bad and self._uncontrollable:
            self._uncontrollable = False
            c.notify(INFO, "controllable again" + (f": {st.mode.label} continues" if st.armed else ""))
        if self._uncontrollable and st.armed:
            touching = c.touching_ground(state)
            if touching or not st.flying:
                c.emergency_disarm(EMERGENCY, f"uncontrollable, {'touched down' if touching else 'on the ground'}: "
                                              "disarmed")

    def _check_crash(self, t: float, state: VehicleState) -> None:
        c, st, s = self.c, self.c.status, self.settings
        if not (st.armed and s.crash_check):
            self._reset_crash()
            return
        reason = self._flip_reason(t, state)
        if st.flying:
            reason = reason or self._crash_reason(t, state)
        else:  # armed on the ground, waiting for a take-off: only a flip counts
            self._lost_control.reset()
            self._stuck.reset()
        if reason:
            self.crashes += 1
            self.crash_reason = reason
            self._reset_crash()
            c.emergency_disarm(EMERGENCY, f"crash detected: {reason}: disarmed")

    def _flip_reason(self, t: float, state: VehicleState) -> str:
        s = self.settings
        roll, pitch, _ = state.euler
        low = self.c.height(state) < AT_GROUND_M
        if self._flip_roll.update(low and abs(roll) > s.flip_roll_rad, t) >= s.flip_roll_time_s \
                or self._flip_pitch.update(low and abs(pitch) > s.flip_pitch_rad, t) >= s.flip_pitch_time_s:
            return f"flipped at the ground (roll {math.degrees(roll):.0f}, pitch {math.degrees(pitch):.0f} deg)"
        return ""

    def _crash_reason(self, t: float, state: VehicleState) -> str:
        c, s = self.c, self.settings
        vx, vy, vz = state.vel_ned
        still = vx * vx + vy * vy + vz * vz < s.crash_speed_m_s * s.crash_speed_m_s
        resting = still and c.height(state) < AT_GROUND_M  # in the air nothing here disarms (see the top)
        err = self.tilt_error(state) if resting else 0.0
        off_tilt = err > s.crash_angle_rad
        if off_tilt and c.capabilities.hover:
            off_tilt = math.dist(state.pos_ned, c.nav.pos_ref.pos) > s.crash_position_m
        if self._lost_control.update(resting and off_tilt, t) >= s.crash_time_s:
            return f"thrust axis {math.degrees(err):.0f} deg off its setpoint, not moving"
        below = state.pos_ned[2] - self.reference_z()
        landing = c.landing or c.status.mode == FlightMode.AUTO_LAND
        stuck = resting and not landing and below > s.crash_position_m
        if self._stuck.update(stuck, t) >= s.crash_time_s:
            return f"on the ground, {below:.1f} m below its setpoint"
        return ""

    def _reset_crash(self) -> None:
        for p in (self._lost_control, self._stuck, self._flip_roll, self._flip_pitch):
            p.reset()

    def _check_gcs_link(self, t: float) -> None:
        last = self.last_gcs_heartbeat_t
        timeout = self.settings.gcs_loss_timeout_s
        if last is None or self.gcs_lost or t - last <= timeout:
            return
        if self.wall_clock() - self._last_gcs_heartbeat_wall <= timeout:
            return  # vehicle time runs ahead of the ground station's (--speed N): not silent yet
        self.gcs_lost = True
        c, st = self.c, self.c.status
        lost = f"ground-station link lost ({timeout:g} s without a GCS heartbeat)"
        if st.armed and not st.flying and self.settings.gcs_loss_action != DLL_DISABLED:
            c.emergency_disarm(CRITICAL, f"{lost}: disarmed on the ground")
            return
        c.notify(CRITICAL, f"{lost}: {self._link_loss_action(t)}")

    def _link_loss_action(self, t: float) -> str:
        """Take NAV_DLL_ACT's action in the air; returns what was done, for the announcement."""
        c, st = self.c, self.c.status
        action = self.settings.gcs_loss_action
        if action == DLL_DISABLED or not st.armed:
            return "no action" if st.armed else "no action (disarmed)"
        mode = st.mode
        if c.landing or mode == FlightMode.AUTO_LAND:
            return "landing continues"
        if action == DLL_HOLD:
            if mode in (FlightMode.AUTO_RTL, FlightMode.AUTO_LOITER, FlightMode.ORBIT):
                return f"{mode.label} continues"
            c.hold(t)
            return "holding" if c.capabilities.hover else "circling"
        if action == DLL_RTL:
            if mode == FlightMode.AUTO_RTL:
                return "return continues"
            if c.set_mode(FlightMode.AUTO_RTL, t)[0] == 0:
                return returning_to(c.activity)  # home, or a rally point (mission/rally.py)
        c.set_mode(FlightMode.AUTO_LAND, t)
        return "landing"
