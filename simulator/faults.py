"""TRI_SIM_FAULT applied to the vehicle (see TRI_FAULT_TYPE in the dialect for the meaning).

Faults are queued when they arrive and applied at the next control-period boundary, so a
fault lands at a well-defined sim time whatever the wall-clock timing of the link.
"""

from __future__ import annotations

import math

from mavlink_dialect import mavlink
from simulator.vehicle import Vehicle


def apply_fault(vehicle: Vehicle, fault: int, index: int, value: float, enable: bool) -> str | None:
    """Apply one fault; returns None on success, else why it was ignored (nothing changed)."""
    if fault == mavlink.TRI_FAULT_CLEAR_ALL:
        vehicle.clear_faults()
    elif fault == mavlink.TRI_FAULT_DISTURBANCE_PROFILE:
        # value: the sim time (s) taken as t = 0 of the profile, so a scenario can replay the
        # paper's time axis; 0 (the default) keeps the sim clock
        if not math.isfinite(value) or value < 0.0:
            return f"disturbance profile: time origin {value} must be a finite sim time >= 0"
        vehicle.disturbance.switched_on = bool(enable)
        if enable:
            vehicle.disturbance.time_origin_s = value
    elif fault == mavlink.TRI_FAULT_MOTOR_EFFICIENCY:
        if not 0 <= index < vehicle.n_arms:
            return f"motor efficiency: no rotor {index} (0..{vehicle.n_arms - 1})"
        if enable and not math.isfinite(value):
            return f"motor efficiency: value {value} is not finite"
        vehicle.set_motor_efficiency(index, min(max(value, 0.0), 1.0) if enable else 1.0)
    elif fault == mavlink.TRI_FAULT_SERVO_STUCK:
        if index not in vehicle.servo_slot_of_channel:
            return f"servo stuck: output channel {index} drives no servo"
        vehicle.set_servo_stuck(index, bool(enable))
    elif fault == mavlink.TRI_FAULT_WIND:
        if enable and not math.isfinite(value):
            return f"wind: value {value} is not finite"
        # "from north": the air moves towards the south, -x in NED
        vehicle.wind.set_wind((-value, 0.0, 0.0) if enable else (0.0, 0.0, 0.0))
    elif fault == mavlink.TRI_FAULT_GPS_LOSS:
        vehicle.sensors.set_gps_available(not enable)
    elif fault == mavlink.TRI_FAULT_MAG_DISTURBANCE:
        if enable and not (math.isfinite(value) and 0 <= index <= 2):
            return f"mag disturbance: value {value} must be finite and index {index} an axis 0..2"
        field = [0.0, 0.0, 0.0]
        if enable:
            field[index] = value
        vehicle.sensors.set_mag_disturbance((field[0], field[1], field[2]))
    elif fault == mavlink.TRI_FAULT_BARO_STEP:
        if enable and not math.isfinite(value):
            return f"baro step: value {value} is not finite"
        vehicle.sensors.set_baro_offset(value if enable else 0.0)
    else:
        return f"unknown fault type {fault}"
    return None
