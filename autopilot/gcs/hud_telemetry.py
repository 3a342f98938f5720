"""VFR_HUD: the head-up display's numbers, as PX4 and ArduPilot both stream them (4 Hz): what MAVProxy's
console (AS, GS, Hdg, Alt, Climb, Thr), QGroundControl's instrument values, Mission Planner's HUD and
DroneKit's ``groundspeed`` / ``airspeed`` read. None was sent: DroneKit's ``vehicle.groundspeed`` stayed None.

* airspeed: there is no airspeed sensor, so the speed through still air is not known; as ArduPilot's
  copter estimate without a sensor, the ground speed (the simulator's wind is a fault injection, not
  something the vehicle measures);
* groundspeed: the horizontal speed of the estimate; climb: its upward speed;
* heading: the estimate's yaw in whole degrees 0..359; alt: above mean sea level (home's AMSL + height);
* throttle: the collective a pilot reads, in percent (0 disarmed): the mean command of the motor channels
  (each a fraction of its speed or thrust range); for torque-driven rotors (paper 002's, whose commands are
  torques, braking ones included) the mean measured rotor speed over the airframe's max_speed_rad_s.

Before the estimate is valid there is no position or velocity to show: nothing is sent (as
LOCAL_POSITION_NED).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from autopilot.gcs.telemetry import stream
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot


def throttle_percent(ap: Autopilot) -> int:
    if not ap.commander.status.armed:
        return 0
    if ap.output.torque_driven:
        fb = ap.actuator_feedback
        w_max = ap.airframe.motor.max_speed_rad_s
        speeds = [abs(w) for w in fb.rotor_speed if math.isfinite(w)] if fb is not None else []
        if not speeds or not w_max > 0.0:
            return 0
        fraction = sum(speeds) / len(speeds) / w_max
    else:
        motors = [abs(u) for i, u in enumerate(ap.controls) if ap.channel_kinds.get(i) == "motor"]
        if not motors:
            return 0
        fraction = sum(motors) / len(motors)
    return int(round(100.0 * min(fraction, 1.0)))


@stream("VFR_HUD", 4.0)
def vfr_hud(ap: Autopilot) -> Any:
    if not ap.estimator_valid:
        return None
    s = ap.state
    vn, ve, vd = s.vel_ned
    ground = math.hypot(vn, ve)
    heading = int(round(math.degrees(s.euler[2]))) % 360
    alt = ap.home[2] - s.pos_ned[2]
    return ml.MAVLink_vfr_hud_message(ground, ground, heading, throttle_percent(ap), alt, -vd)
