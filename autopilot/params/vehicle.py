"""Parameters of guidance, commander failsafes and the loop itself (not pluggable stages).

Guidance values go into the navigator's reference models and the commander as soon as they
are set; a reference already moving keeps its state and follows the new limits from the next
tick. Names follow PX4 where the meaning is the same (MIS_TAKEOFF_ALT, MPC_TKO_SPEED, ...).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from autopilot.mission.fence import ceiling_below
from autopilot.params.spec import Apply, ParamSpec
from autopilot.params.stages import spec

if TYPE_CHECKING:
    from autopilot.app import Autopilot


def _each(axes: Callable[[], Any], attr: str) -> Apply:
    def apply(v: float) -> None:
        for ax in axes():
            setattr(ax, attr, v)

    return apply


def guidance_params(ap: Autopilot) -> list[ParamSpec]:
    g = {k: float(v) for k, v in ap.airframe.autopilot.guidance.items()}

    def pos_axes() -> Any:
        return ap.navigator.pos_ref.axes

    def att_axes() -> Any:
        return ap.navigator.att_ref

    def max_speed(v: float) -> None:
        ref = ap.navigator.pos_ref
        old, ref.default_v_max = ref.default_v_max, v
        for ax in ref.axes:
            if ax.v_max == old:  # an axis under a temporary limit (take-off, landing) keeps it
                ax.v_max = v

    def commander(attr: str) -> Apply:
        def apply(v: float) -> None:
            setattr(ap.commander, attr, v)

        return apply

    def navigator(attr: str) -> Apply:
        def apply(v: float) -> None:
            setattr(ap.navigator, attr, v)

        return apply

    def src(key: str) -> str:
        return f"guidance.{key}"

    def rtl_altitude(v: float) -> None:  # missions' and commands' RTL, and circle motion's
        ap.mission.rtl_min_altitude_m = v
        ap.mission.executor.rtl_min_altitude = v
        if ap.circles is not None:
            ap.circles.rtl_min_altitude = v

    def circle(attr: str) -> Apply:
        def apply(v: float) -> None:
            setattr(ap.mission.circle_mode, attr, v)

        return apply

    # ArduCopter's CIRCLE where the airframe hovers (where it cannot, CIRCLE is its circle motion: DO_ORBIT's)
    circle_mode = [] if ap.circles is not None else [
        spec("CIRCLE_RADIUS", ap.mission.circle_mode.radius_cm, 50.0, 200000.0,
             "CIRCLE mode: radius, the centre this far ahead of the nose (ArduCopter's, in cm)",
             circle("radius_cm"), unit="cm", source="guidance.circle_radius_cm"),
        spec("CIRCLE_RATE", ap.mission.circle_mode.rate_deg_s, -90.0, 90.0,
             "CIRCLE mode: turn rate, positive clockwise seen from above (speed capped at GUID_MAX_SPD)",
             circle("rate_deg_s"), unit="deg/s", source="guidance.circle_rate_deg_s"),
    ]
    jerk = []
    if "max_jerk_m_s3" in g:  # optional: no jerk limit unless the airframe sets one
        jerk = [spec("GUID_MAX_JERK", g["max_jerk_m_s3"], 0.5, 1000.0, "Jerk limit of the position reference",
                     _each(pos_axes, "j_max"), unit="m/s^3", source=src("max_jerk_m_s3"))]
    return circle_mode + jerk + [
        spec("GUID_POS_BW", g["position_bandwidth_rad_s"], 0.1, 20.0,
             "Position reference model bandwidth (triple pole) that smooths step setpoints",
             _each(pos_axes, "w"), unit="rad/s", source=src("position_bandwidth_rad_s")),
        spec("GUID_ATT_BW", g["attitude_bandwidth_rad_s"], 0.1, 30.0, "Attitude reference model bandwidth",
             _each(att_axes, "w"), unit="rad/s", source=src("attitude_bandwidth_rad_s")),
        spec("GUID_MAX_SPD", g["max_speed_m_s"], 0.1, 20.0, "Cruise speed limit of the position reference",
             max_speed, unit="m/s", source=src("max_speed_m_s")),
        spec("GUID_MAX_ACC", g["max_accel_m_s2"], 0.1, 20.0, "Acceleration limit of the position reference",
             _each(pos_axes, "a_max"), unit="m/s^2", source=src("max_accel_m_s2")),
        spec("GUID_MAX_RATE", g["max_rate_rad_s"], 0.05, 5.0, "Euler-rate limit of the attitude reference",
             _each(att_axes, "v_max"), unit="rad/s", source=src("max_rate_rad_s")),
        spec("GUID_MAX_ANGACC", g["max_ang_accel_rad_s2"], 0.1, 30.0,
             "Euler-acceleration limit of the attitude reference", _each(att_axes, "a_max"), unit="rad/s^2",
             source=src("max_ang_accel_rad_s2")),
        spec("GUID_MAX_TILT", g["max_tilt_setpoint_rad"], 0.0, 1.2,
             "Largest roll / pitch an attitude setpoint may ask for", navigator("max_tilt"), unit="rad",
             source=src("max_tilt_setpoint_rad")),
        spec("MIS_TAKEOFF_ALT", g["takeoff_altitude_m"], 0.5, 100.0,
             "Take-off altitude when NAV_TAKEOFF gives none (NaN param7)", commander("takeoff_alt"), unit="m",
             source=src("takeoff_altitude_m")),
        spec("MPC_TKO_SPEED", g["takeoff_speed_m_s"], 0.1, 5.0, "Climb speed of a take-off",
             commander("takeoff_speed"), unit="m/s", source=src("takeoff_speed_m_s")),
        spec("RTL_RETURN_ALT", ap.mission.rtl_min_altitude_m, 0.5, 100.0,
             "Return altitude above home: RTL climbs to it first (returns at the current altitude where higher)",
             rtl_altitude, unit="m", source=src("rtl_min_altitude_m")),
        spec("MPC_LAND_SPEED", g["land_speed_m_s"], 0.1, 3.0, "Descent speed of a landing",
             commander("land_speed"), unit="m/s", source=src("land_speed_m_s")),
    ]


def failsafe_params(ap: Autopilot) -> list[ParamSpec]:
    """Offboard loss (COM_OF_LOSS_T), crash and flip detection (FS_CRASH_*, PX4's FD_FAIL_*), ground-station
    link loss (PX4's COM_DL_LOSS_T, NAV_DLL_ACT); the behaviour is described in autopilot/failsafes.py."""
    f = ap.airframe.autopilot.failsafe
    live = ap.commander.failsafes.settings  # the defaults: the airframe file's values (or the code's)

    def timeout(v: float) -> None:
        ap.commander.offboard_timeout = v

    def auto_disarm(v: float) -> None:
        ap.commander.auto_disarm_s = v

    def setting(attr: str, convert: Callable[[float], Any] = float) -> Apply:
        def apply(v: float) -> None:
            setattr(ap.commander.failsafes.settings, attr, convert(v))

        return apply

    def src(key: str) -> str:
        return f"failsafe.{key}"

    def deg(rad: float) -> float:
        return round(math.degrees(rad), 6)  # 30, not 30.000000000000004

    return [
        spec("COM_OF_LOSS_T", float(f["offboard_loss_timeout_s"]), 0.05, 60.0,
             "Offboard setpoint stream silent this long (vehicle time): hold position", timeout, unit="s",
             source=src("offboard_loss_timeout_s")),
        spec("COM_DISARM_PRFLT", ap.commander.auto_disarm_s, -1.0, 300.0,
             "Armed on the ground this long without a take-off (vehicle time): disarm; 0 or less (PX4's -1) never",
             auto_disarm, unit="s", source=src("disarm_preflight_s")),
        spec("FS_CRASH_CHECK", float(live.crash_check), 0.0, 1.0,
             "Crash and flip detection: 1 disarms on a crash (lost control, stuck at the ground, flipped), 0 off",
             setting("crash_check", bool), integer=True, source=src("crash_check")),
        spec("FS_CRASH_ANG", deg(live.crash_angle_rad), 5.0, 180.0,
             "Crash: thrust axis this far from the commanded one (the vertical where attitude has no setpoint)",
             setting("crash_angle_rad", math.radians), unit="deg", source=src("crash_angle_deg")),
        spec("FS_CRASH_SPD", live.crash_speed_m_s, 0.05, 20.0,
             "Crash: the vehicle counts as not moving below this speed", setting("crash_speed_m_s"), unit="m/s",
             source=src("crash_speed_m_s")),
        spec("FS_CRASH_POS", live.crash_position_m, 0.1, 100.0,
             "Crash: this far from the position reference (below it, at the ground) to count as stuck",
             setting("crash_position_m"), unit="m", source=src("crash_position_error_m")),
        spec("FS_CRASH_T", live.crash_time_s, 0.1, 30.0, "Crash: the conditions must hold this long",
             setting("crash_time_s"), unit="s", source=src("crash_time_s")),
        spec("FD_FAIL_R", deg(live.flip_roll_rad), 20.0, 180.0, "Flip at the ground: |roll| beyond this",
             setting("flip_roll_rad", math.radians), unit="deg", source=src("flip_roll_deg")),
        spec("FD_FAIL_P", deg(live.flip_pitch_rad), 20.0, 180.0, "Flip at the ground: |pitch| beyond this",
             setting("flip_pitch_rad", math.radians), unit="deg", source=src("flip_pitch_deg")),
        spec("FD_FAIL_R_TTRI", live.flip_roll_time_s, 0.02, 5.0, "Flip at the ground: roll beyond FD_FAIL_R this long",
             setting("flip_roll_time_s"), unit="s", source=src("flip_roll_time_s")),
        spec("FD_FAIL_P_TTRI", live.flip_pitch_time_s, 0.02, 5.0,
             "Flip at the ground: pitch beyond FD_FAIL_P this long", setting("flip_pitch_time_s"), unit="s",
             source=src("flip_pitch_time_s")),
        spec("COM_DL_LOSS_T", live.gcs_loss_timeout_s, 1.0, 300.0,
             "No ground-station HEARTBEAT for this long (vehicle time, after one was heard): NAV_DLL_ACT",
             setting("gcs_loss_timeout_s"), unit="s", source=src("gcs_loss_timeout_s")),
        spec("NAV_DLL_ACT", float(live.gcs_loss_action), 0.0, 3.0,
             "Ground-station link loss action: 0 none, 1 hold (circle where it cannot hover), 2 return, 3 land",
             setting("gcs_loss_action", int), integer=True, source=src("gcs_loss_action")),
    ]


def system_params(ap: Autopilot) -> list[ParamSpec]:
    return [spec("SYS_LOOP_HZ", ap.loop_rate_hz, 50.0, 2000.0,
                 "Control loop (and lockstep) rate; read-only: set it in the airframe file or with --loop-rate",
                 None, unit="Hz", source="loop_rate_hz")]


def manual_control_params(ap: Autopilot) -> list[ParamSpec]:
    """The sticks' limits, deadzone and loss times (autopilot/gcs/manual_control.py), by PX4's names but for
    ArduPilot's RC_OVERRIDE_TIME."""
    m = ap.manual

    def setter(attr: str) -> Apply:
        def apply(v: float) -> None:
            setattr(m, attr, v)

        return apply

    def loss(source: str) -> Apply:
        def apply(v: float) -> None:
            m.loss_s[source] = v

        return apply

    return [
        spec("MPC_VEL_MANUAL", m.vel_manual, 0.1, 20.0, "Sticks: horizontal speed at full deflection",
             setter("vel_manual"), unit="m/s"),  # (defaults: the airframe's cruise, take-off and landing speeds)
        spec("MPC_Z_VEL_MAX_UP", m.vel_up, 0.1, 8.0, "Sticks: climb speed at full throttle",
             setter("vel_up"), unit="m/s"),
        spec("MPC_Z_VEL_MAX_DN", m.vel_down, 0.1, 4.0, "Sticks: descent speed at zero throttle",
             setter("vel_down"), unit="m/s"),
        spec("MPC_MAN_Y_MAX", m.yaw_rate_deg_s, 1.0, 400.0, "Sticks: yaw rate at full deflection",
             setter("yaw_rate_deg_s"), unit="deg/s"),
        spec("MPC_HOLD_DZ", m.deadzone, 0.0, 0.5, "Sticks: deadzone about the centre (fraction of the travel)",
             setter("deadzone")),
        spec("COM_RC_LOSS_T", m.loss_s["MANUAL_CONTROL"], 0.1, 35.0,
             "MANUAL_CONTROL silent this long (vehicle time): lost (POSCTL holds)", loss("MANUAL_CONTROL"), unit="s"),
        spec("RC_OVERRIDE_TIME", m.loss_s["RC_CHANNELS_OVERRIDE"], 0.1, 120.0,
             "RC_CHANNELS_OVERRIDE silent this long (vehicle time): sticks centred", loss("RC_CHANNELS_OVERRIDE"),
             unit="s"),
    ]


def geofence_params(ap: Autopilot) -> list[ParamSpec]:
    """PX4's geofence action and its cylinder about home (autopilot/mission/fence.py)."""
    f = ap.fence

    def setter(attr: str, convert: Callable[[float], Any] = float) -> Apply:
        def apply(v: float) -> None:
            setattr(f, attr, convert(v))

        return apply

    def height_limit(v: float) -> None:
        f.max_ver_dist_m = v
        ap.commander.return_ceiling_m = ceiling_below(v)

    return [
        spec("GF_ACTION", float(f.action), 0.0, 5.0,
             "Geofence breach: 0 none, 1 warning, 2 hold (circle where it cannot hover), 3 return, 4 terminate, 5 land",
             setter("action", int), integer=True),
        spec("GF_MAX_HOR_DIST", f.max_hor_dist_m, 0.0, 10000.0, "Geofence: farthest from home (0: no limit)",
             setter("max_hor_dist_m"), unit="m"),
        spec("GF_MAX_VER_DIST", f.max_ver_dist_m, 0.0, 10000.0,
             "Geofence: highest above home (0: no limit); a return flies below it", height_limit, unit="m"),
    ]
