"""Telemetry streams at standard rates, on the autopilot clock; SET_MESSAGE_INTERVAL changes them.

Each stream is a builder registered by message name with a default rate. The builders read
the autopilot's latest snapshot (`Autopilot`), so adding a stream is one function here.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from autopilot import geo
from autopilot.modes import ARDUPILOT_NUMBER
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot

Builder = Callable[["Autopilot"], Any]
STREAMS: dict[str, tuple[float, Builder]] = {}  # name -> (default rate Hz, builder)

NAN3 = [math.nan] * 3

SENSORS_PRESENT = (
    ml.MAV_SYS_STATUS_SENSOR_3D_GYRO | ml.MAV_SYS_STATUS_SENSOR_3D_ACCEL | ml.MAV_SYS_STATUS_SENSOR_3D_MAG
    | ml.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | ml.MAV_SYS_STATUS_SENSOR_GPS
    | ml.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | ml.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | ml.MAV_SYS_STATUS_SENSOR_YAW_POSITION | ml.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | ml.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | ml.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | ml.MAV_SYS_STATUS_AHRS | ml.MAV_SYS_STATUS_PREARM_CHECK
)


def stream(name: str, rate_hz: float) -> Callable[[Builder], Builder]:
    def deco(fn: Builder) -> Builder:
        STREAMS[name] = (rate_hz, fn)
        return fn

    return deco


def local_to_global(home: geo.Home, pos_ned: tuple[float, float, float]) -> tuple[int, int, int]:
    """GLOBAL_POSITION_INT's lat, lon (1e-7 degrees) and alt (mm) of a point NED of home."""
    lat, lon, alt = geo.local_to_global(home, pos_ned)
    return int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000))


@stream("HEARTBEAT", 1.0)
def heartbeat(ap: Autopilot) -> Any:
    st = ap.commander.status
    base = ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | ml.MAV_MODE_FLAG_STABILIZE_ENABLED | ml.MAV_MODE_FLAG_GUIDED_ENABLED
    if st.armed:
        base |= ml.MAV_MODE_FLAG_SAFETY_ARMED
    status = ml.MAV_STATE_ACTIVE if st.armed else ml.MAV_STATE_STANDBY
    return ml.MAVLink_heartbeat_message(
        ml.MAV_TYPE_TRICOPTER, ml.MAV_AUTOPILOT_GENERIC, base, st.mode.custom_mode, status, 3
    )


NO_VARIANTS: dict[Any, Any] = {}


VariantBuilder = Callable[["Autopilot", Any], Any]
ARDUPILOT_VARIANTS: dict[str, VariantBuilder] = {}  # stream -> what a station speaking ArduPilot's gets instead


def ardupilot_variant(name: str) -> Callable[[VariantBuilder], VariantBuilder]:
    """Registers what a ground station that speaks ArduPilot's numbers (mode_style.py) gets in place of stream
    ``name``'s message, under the same sequence number (the others' sequences stay whole); None: the message."""
    def deco(fn: VariantBuilder) -> VariantBuilder:
        ARDUPILOT_VARIANTS[name] = fn
        return fn

    return deco


def peer_variants(ap: Autopilot, name: str, msg: Any) -> dict[Any, Any]:
    """Per ground station variants of a stream message (ARDUPILOT_VARIANTS): MAVProxy and DroneKit get
    ArduPilot's forms, everyone else (MAVSDK, QGroundControl) the message itself."""
    build = ARDUPILOT_VARIANTS.get(name)
    if build is None:
        return NO_VARIANTS
    peers = ap.mode_styles.ardupilot_peers()
    if not peers:
        return NO_VARIANTS
    variant = build(ap, msg)
    if variant is None:
        return NO_VARIANTS
    return dict.fromkeys(peers, variant)


@ardupilot_variant("HEARTBEAT")
def heartbeat_ardupilot(ap: Autopilot, msg: Any) -> Any:
    """The HEARTBEAT with ArduCopter's number of the mode (MAVProxy and DroneKit read the mode's name from it)."""
    number = ARDUPILOT_NUMBER.get(ap.commander.status.mode)
    if number is None:
        return None
    return ml.MAVLink_heartbeat_message(msg.type, msg.autopilot, msg.base_mode, number, msg.system_status,
                                        msg.mavlink_version)


@stream("SYS_STATUS", 1.0)
def sys_status(ap: Autopilot) -> Any:
    # all healthy once the estimator is (PX4 reports its preflight checks so; MAVSDK's is_armable and
    # QGC's "Ready To Fly" read PREARM_CHECK)
    healthy = SENSORS_PRESENT if ap.estimator_healthy else 0
    # the geofence: present when there is one, enabled when it is checked (mission/fence.py); its health bit clear
    # only while outside it, set also when there is none, as ArduPilot reports it (MAVProxy's fence module
    # announces "fence breach" when it is clear)
    fence = ap.fence
    present = SENSORS_PRESENT | ml.MAV_SYS_STATUS_GEOFENCE if fence.present else SENSORS_PRESENT
    enabled = SENSORS_PRESENT | ml.MAV_SYS_STATUS_GEOFENCE if fence.active else SENSORS_PRESENT
    if not fence.outside:
        healthy |= ml.MAV_SYS_STATUS_GEOFENCE
    elif fence.action != 0:
        healthy &= ~ml.MAV_SYS_STATUS_PREARM_CHECK  # arming is refused outside: not ready to fly
    # errors_comm: malformed frames; errors_count1: refused setpoints; errors_count2: frames dropped
    # by MAVLink 2 signing (unsigned or wrongly signed)
    return ml.MAVLink_sys_status_message(
        present, enabled, healthy, int(ap.load_permille), 16800, -1, 100, 0,
        min(ap.gcs.rx_bad, 65535), min(ap.counters["setpoints_rejected"], 65535),
        min(ap.gcs.signing.rejected, 65535), 0, 0,
    )


@stream("EXTENDED_SYS_STATE", 2.0)
def extended_sys_state(ap: Autopilot) -> Any:
    return ml.MAVLink_extended_sys_state_message(ml.MAV_VTOL_STATE_UNDEFINED, ap.landed_state())


@stream("ATTITUDE", 50.0)
def attitude(ap: Autopilot) -> Any:
    s = ap.state
    return ml.MAVLink_attitude_message(ap.time_boot_ms, *s.euler, *s.omega_frd)


@stream("ATTITUDE_QUATERNION", 50.0)
def attitude_quaternion(ap: Autopilot) -> Any:
    s = ap.state
    return ml.MAVLink_attitude_quaternion_message(ap.time_boot_ms, *s.quat, *s.omega_frd)


@stream("LOCAL_POSITION_NED", 50.0)
def local_position_ned(ap: Autopilot) -> Any:
    if not ap.estimator_valid:
        return None  # PX4 sends it only while the position is valid (xy_valid, v_xy_valid): no raw pre-alignment fix
    s = ap.state
    return ml.MAVLink_local_position_ned_message(ap.time_boot_ms, *s.pos_ned, *s.vel_ned)


@stream("GLOBAL_POSITION_INT", 10.0)
def global_position_int(ap: Autopilot) -> Any:
    if not ap.estimator_valid:
        return None  # as LOCAL_POSITION_NED (PX4 publishes a global position only once it is valid)
    s = ap.state
    lat, lon, alt = local_to_global(ap.home, s.pos_ned)
    rel = int(round(-s.pos_ned[2] * 1000))
    v = [int(max(-32767, min(32767, round(c * 100)))) for c in s.vel_ned]
    hdg = int(round(math.degrees(s.euler[2]) % 360.0 * 100)) % 36000
    return ml.MAVLink_global_position_int_message(ap.time_boot_ms, lat, lon, alt, rel, v[0], v[1], v[2], hdg)


@stream("HOME_POSITION", 0.5)
def home_position(ap: Autopilot) -> Any:
    lat, lon, alt = local_to_global(ap.home, (0.0, 0.0, 0.0))
    return ml.MAVLink_home_position_message(lat, lon, alt, 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0,
                                            ap.time_usec)


@stream("SERVO_OUTPUT_RAW", 10.0)
def servo_output_raw(ap: Autopilot) -> Any:
    pwm = []
    for i, u in enumerate(ap.controls):
        kind = ap.channel_kinds.get(i)
        if kind is None:
            pwm.append(0)
        elif kind == "motor" and not ap.output.torque_driven:
            pwm.append(int(1000 + 1000 * u))  # 0..1 -> 1000..2000 us; bidirectional ones centre at 1500
        else:
            pwm.append(int(1500 + 500 * u))
    return ml.MAVLink_servo_output_raw_message(ap.time_usec & 0xFFFFFFFF, 0, *pwm)


def _arr3(values: list[float]) -> list[float]:
    return (list(values) + NAN3)[:3]


def _joint(tilts: tuple[tuple[float, ...], ...], j: int) -> list[float]:
    return _arr3([t[j] if len(t) > j else math.nan for t in tilts])


@stream("TRI_ACTUATOR_STATE", 25.0)
def actuator_state(ap: Autopilot) -> Any:
    fb = ap.actuator_feedback
    cmd = ap.last_allocation.setpoint if ap.last_allocation is not None else None
    armed = ap.commander.armed
    n = len(ap.airframe.rotors)
    thrust_cmd = list(cmd.thrust) if cmd is not None and armed else [0.0] * n
    ta_cmd = _joint(cmd.tilts, 0) if cmd is not None else NAN3
    tb_cmd = _joint(cmd.tilts, 1) if cmd is not None else NAN3
    if ap.output.torque_driven:  # torque motors: no speed command; torques commanded instead
        speed_cmd = NAN3
        torque_cmd = _arr3(list(cmd.torque)) if cmd is not None and armed else [0.0] * 3
    else:
        speed_cmd = [ap.output.rotor_speed(i, f) for i, f in enumerate(thrust_cmd)]
        torque_cmd = NAN3
    if fb is None:
        speed, thrust, ta, tb = NAN3, NAN3, NAN3, NAN3
    else:
        speed, thrust, ta, tb = list(fb.rotor_speed), list(fb.thrust), list(fb.tilt_a), list(fb.tilt_b)
    return ml.MAVLink_tri_actuator_state_message(
        ap.time_usec, _arr3(speed_cmd), speed, _arr3(thrust_cmd), thrust, ta_cmd, ta, tb_cmd, tb, torque_cmd
    )


@stream("TRI_ALLOCATION_STATUS", 25.0)
def allocation_status(ap: Autopilot) -> Any:
    a = ap.last_allocation
    if a is None:
        return None
    return ml.MAVLink_tri_allocation_status_message(
        ap.time_usec, list(a.requested), list(a.achieved), a.saturated_mask, ap.output.active_mask,
        min(a.iterations, 255), int(a.feasible),
    )


@stream("TRI_ACTUATOR_HEALTH", 10.0)
def actuator_health(ap: Autopilot) -> Any:
    mon = ap.health
    eff, angle, stuck, dead = mon.per_channel()
    given_up = int(getattr(ap.allocator, "axes_given_up", 0)) if ap.last_allocation is not None else 0
    return ml.MAVLink_tri_actuator_health_message(
        ap.time_usec, mon.changed_usec, eff, angle, stuck, dead, given_up, mon.assessment.axes_given_up,
        int(mon.uncontrollable))


@stream("TRI_DISTURBANCE_ESTIMATE", 25.0)
def disturbance_estimate(ap: Autopilot) -> Any:
    return ml.MAVLink_tri_disturbance_estimate_message(
        ap.time_usec, list(ap.disturbance), int(ap.observer.enabled)
    )


@stream("TRI_CONTROLLER_STATUS", 25.0)
def controller_status(ap: Autopilot) -> Any:
    s, sp = ap.state, ap.trajectory
    if sp is None:
        return None
    h = getattr(ap.controller, "h", None)
    if h is not None:  # circle motion: the outputs h are the position errors; e in the yaw slot
        return ml.MAVLink_tri_controller_status_message(
            ap.time_usec, list(h), NAN3, [math.nan, math.nan, float(ap.controller.e)], math.nan,
            ap.controller.type_id)
    pe = [s.pos_ned[i] - sp.pos_ned[i] for i in range(3)]
    ve = [s.vel_ned[i] - sp.vel_ned[i] for i in range(3)]
    ae = [s.euler[0] - sp.euler[0], s.euler[1] - sp.euler[1],
          (s.euler[2] - sp.euler[2] + math.pi) % (2 * math.pi) - math.pi]
    margin = float(getattr(ap.controller, "robust_margin", math.nan))  # H-infinity: b(P, K)
    return ml.MAVLink_tri_controller_status_message(
        ap.time_usec, pe, ve, ae, margin, ap.controller.type_id
    )


@stream("TRI_CIRCLE_STATUS", 25.0)
def circle_status(ap: Autopilot) -> Any:
    c = ap.controller
    if not hasattr(c, "theta_d_dot") or ap.trajectory is None:
        return None  # not a circle-motion controller, or not flying
    goal = ap.trajectory.circle
    step = 0 if goal is None else int(c.step)
    return ml.MAVLink_tri_circle_status_message(
        ap.time_usec, list(c.h), float(c.e), float(c.e_dot), float(c.theta_d_dot), float(c.u_v),
        math.nan if goal is None else float(goal.radius_m), step)


NEVER_US = 1 << 62  # a due time no clock reaches


class TelemetryScheduler:
    """Due-time per stream, in autopilot microseconds. Interval 0 / negative rate disables."""

    def __init__(self) -> None:
        self.interval_us: dict[str, int] = {n: int(1e6 / r) for n, (r, _) in STREAMS.items()}
        self.next_us: dict[str, int] = dict.fromkeys(STREAMS, 0)
        self._soonest_us = 0  # no stream is due before this: most periods send nothing

    def set_interval(self, name: str, interval_us: int | None) -> None:
        """None restores the default; 0 or less disables."""
        if interval_us is None:
            interval_us = int(1e6 / STREAMS[name][0])
        self.interval_us[name] = interval_us
        self.next_us[name] = 0
        self._soonest_us = 0

    def due(self, now_us: int) -> list[tuple[str, Builder]]:
        if now_us < self._soonest_us:
            return []
        out = []
        soonest = NEVER_US  # stays so when every stream is disabled
        for name, (_, fn) in STREAMS.items():
            iv = self.interval_us[name]
            if iv <= 0:
                continue
            at = self.next_us[name]
            if now_us >= at:
                nxt = at + iv
                at = self.next_us[name] = nxt if nxt > now_us else now_us + iv
                out.append((name, fn))
            soonest = min(soonest, at)
        self._soonest_us = soonest
        return out
