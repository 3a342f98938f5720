"""Flight modes and their wire encodings.

HEARTBEAT.custom_mode uses PX4's encoding (main << 16 | sub << 24) because MAVSDK applies it
to every non-ArduPilot autopilot. ArduPilot copter numbers are accepted as aliases because
MAVProxy sends those to a generic tricopter (`mode GUIDED` -> DO_SET_MODE(1, 4)).

Where the two tables collide in DO_SET_MODE (param2 = 3: PX4 POSCTL / ArduPilot AUTO;
param2 = 6: PX4 OFFBOARD / ArduPilot RTL; param2 = 7: PX4 STABILIZED / ArduPilot CIRCLE), the
client's own style decides (autopilot/gcs/mode_style.py): a client that has used a number only
ArduPilot has (GUIDED = 4 with sub-mode 0, LOITER 5, LAND 9, POSHOLD 16, BRAKE 17, or SET_MODE
below 65536) is read as ArduPilot, one that has used a PX4-only one (main 4 with a sub-mode, main
mode 1/2/5/8, SET_MODE >= 65536) as PX4; a client not yet known gets PX4's meaning (MAVSDK's
offboard and hold must work from its first command). So MAVProxy's `mode GUIDED` then `mode RTL`
returns home, and MAVSDK's offboard is OFFBOARD.
"""

from __future__ import annotations

from enum import Enum


class FlightMode(Enum):
    # value: (PX4 main mode, PX4 sub mode, name shown to people)
    POSCTL = (3, 0, "POSCTL")
    OFFBOARD = (6, 0, "OFFBOARD")
    AUTO_TAKEOFF = (4, 2, "AUTO.TAKEOFF")
    AUTO_LOITER = (4, 3, "AUTO.LOITER")
    AUTO_MISSION = (4, 4, "AUTO.MISSION")
    AUTO_RTL = (4, 5, "AUTO.RTL")
    AUTO_LAND = (4, 6, "AUTO.LAND")
    ORBIT = (3, 1, "ORBIT")  # PX4's POSCTL sub mode ORBIT; here: circle motion of an airframe that cannot hover

    @property
    def custom_mode(self) -> int:
        main, sub, _ = self.value
        return (main << 16) | (sub << 24)

    @property
    def label(self) -> str:
        return self.value[2]


PX4_MODES = {(m.value[0], m.value[1]): m for m in FlightMode}

ARDUPILOT_GUIDED = 4  # GUIDED: OFFBOARD with ArduPilot's meaning, no stream needed (Commander.set_mode)
ARDUPILOT_LOITER = 5  # LOITER: a pilot's mode, it takes sticks (gcs/manual_control.py); BRAKE (17) does not

ARDUPILOT_COPTER_ALIASES = {
    3: FlightMode.AUTO_MISSION,  # AUTO
    4: FlightMode.OFFBOARD,  # GUIDED
    5: FlightMode.AUTO_LOITER,  # LOITER
    6: FlightMode.AUTO_RTL,  # RTL
    7: FlightMode.ORBIT,  # CIRCLE
    9: FlightMode.AUTO_LAND,  # LAND
    16: FlightMode.POSCTL,  # POSHOLD
    17: FlightMode.AUTO_LOITER,  # BRAKE
}

# The ArduCopter number a HEARTBEAT shows an ArduPilot-speaking ground station for each mode:
# GUIDED for OFFBOARD and for a take-off (ArduCopter takes off inside GUIDED or AUTO), LOITER for
# hold, POSHOLD for position control, CIRCLE for the circle motion of an airframe that cannot hover.
ARDUPILOT_NUMBER = {
    FlightMode.OFFBOARD: 4,
    FlightMode.AUTO_TAKEOFF: 4,
    FlightMode.AUTO_LOITER: 5,
    FlightMode.POSCTL: 16,
    FlightMode.AUTO_MISSION: 3,
    FlightMode.AUTO_RTL: 6,
    FlightMode.AUTO_LAND: 9,
    FlightMode.ORBIT: 7,
}

# ArduCopter's name of each number above: what a refusal calls the mode for an ArduPilot-speaking station
ARDUPILOT_NAME = {3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL", 7: "CIRCLE", 9: "LAND", 16: "POSHOLD"}


def mode_name(mode: FlightMode, ardupilot: bool = False) -> str:
    """The mode as the station's own autopilot calls it: PX4's label, or ArduCopter's name (GUIDED, CIRCLE)."""
    number = ARDUPILOT_NUMBER.get(mode)
    if ardupilot and number is not None and mode != FlightMode.AUTO_TAKEOFF:  # no take-off mode in ArduCopter
        return ARDUPILOT_NAME.get(number, mode.label)
    return mode.label


# Modes this build can fly; the others are known names refused with a reason.
IMPLEMENTED = {
    FlightMode.POSCTL,
    FlightMode.OFFBOARD,
    FlightMode.AUTO_TAKEOFF,
    FlightMode.AUTO_LOITER,
    FlightMode.AUTO_LAND,
    FlightMode.AUTO_MISSION,
    FlightMode.AUTO_RTL,
    FlightMode.ORBIT,
}

# What holding means, per airframe: a vehicle that can hover holds position; one that cannot
# (paper 002's) circles instead, as a fixed-wing aircraft's loiter does.
HOVER_MODES = {FlightMode.POSCTL, FlightMode.OFFBOARD, FlightMode.AUTO_LOITER}
CIRCLE_ONLY_MODES = {FlightMode.ORBIT}


AMBIGUOUS_MAIN = {3, 6, 7}  # DO_SET_MODE main numbers that mean a mode in both tables


def do_set_mode_style(param2: float, param3: float) -> str | None:
    """'ardupilot' or 'px4' when DO_SET_MODE's numbers exist in one table only, else None."""
    main, sub = int(param2), int(param3)
    if sub == 0 and main in ARDUPILOT_COPTER_ALIASES and main not in AMBIGUOUS_MAIN:
        return "ardupilot"
    if (main, sub) in PX4_MODES and not (sub == 0 and main in AMBIGUOUS_MAIN):
        return "px4"
    return None  # (PX4's MANUAL 1, ALTCTL 2, STABILIZED 8 are ArduCopter's ACRO, ALT_HOLD, DRIFT: no style; and
    # a number neither table flies teaches nothing: a refused ALT_HOLD from MAVProxy made it a PX4 station)


def mode_from_do_set_mode(param2: float, param3: float, style: str = "px4") -> FlightMode | None:
    """The mode DO_SET_MODE asks for, the client's style deciding the numbers both tables have."""
    main, sub = int(param2), int(param3)
    if style == "ardupilot" and sub == 0 and main in ARDUPILOT_COPTER_ALIASES:
        return ARDUPILOT_COPTER_ALIASES[main]
    if (main, sub) in PX4_MODES:
        return PX4_MODES[(main, sub)]
    if sub == 0 and main in ARDUPILOT_COPTER_ALIASES:
        return ARDUPILOT_COPTER_ALIASES[main]
    return None


def mode_from_set_mode_message(custom_mode: int) -> FlightMode | None:
    if custom_mode < 65536:
        return ARDUPILOT_COPTER_ALIASES.get(custom_mode)
    main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
    return PX4_MODES.get((main, sub))
