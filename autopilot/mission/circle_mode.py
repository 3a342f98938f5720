"""ArduCopter's CIRCLE (PX4's ORBIT mode) on an airframe that hovers: MAVProxy's `mode CIRCLE`.

As ArduCopter's AC_Circle: the centre is CIRCLE_RADIUS (cm) ahead of the nose, the vehicle goes round
it at the current altitude at CIRCLE_RATE (deg/s, positive clockwise seen from above), its nose on the
centre, until another mode is asked for (rate 0: on the circle, facing the centre, as ArduCopter).
The speed round the circle is capped at the cruise speed (GUID_MAX_SPD; ArduCopter caps it at
WPNAV_SPEED). The airframe that cannot hover flies CIRCLE as its own circle motion instead
(autopilot/guidance/circle_motion.py registers that entry).
"""

from __future__ import annotations

import math

from autopilot.commander import ACCEPTED, DENIED, Commander
from autopilot.guidance.orbit import OrbitPath
from autopilot.mission.hold import HoldOrbit
from autopilot.types import VehicleState
from mavlink_dialect import mavlink as ml

DEFAULT_RADIUS_CM = 1000.0  # ArduCopter's CIRCLE_RADIUS
DEFAULT_RATE_DEG_S = 20.0  # ArduCopter's CIRCLE_RATE
MIN_RADIUS_M = 0.5  # (ArduCopter's radius 0 turns on the spot: not flown here)


class CircleMode:
    def __init__(self, commander: Commander, guidance: dict) -> None:
        self.commander = commander
        self.radius_cm = float(guidance.get("circle_radius_cm", DEFAULT_RADIUS_CM))
        self.rate_deg_s = float(guidance.get("circle_rate_deg_s", DEFAULT_RATE_DEG_S))

    def enter(self, state: VehicleState, t: float) -> tuple[int, str]:
        c = self.commander
        if not c.status.flying:
            return DENIED, "CIRCLE refused: not flying (take off first)"
        radius = max(self.radius_cm / 100.0, MIN_RADIUS_M)
        nav = c.nav
        yaw = nav.attitude_goal.euler[2]
        here = nav.pos_ref.pos
        centre = (here[0] + radius * math.cos(yaw), here[1] + radius * math.sin(yaw))
        speed = math.copysign(min(radius * math.radians(abs(self.rate_deg_s)), nav.pos_ref.default_v_max),
                              self.rate_deg_s)
        orbit = OrbitPath(centre, here[2], radius, speed, ml.ORBIT_YAW_BEHAVIOUR_HOLD_FRONT_TO_CIRCLE_CENTER,
                          math.inf, here, yaw)
        c.landing = False
        nav.set_speed_limits(None)
        c.activity = HoldOrbit(c, orbit, t)
        return ACCEPTED, ""
