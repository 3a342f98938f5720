"""The simulator's outgoing MAVLink messages, built from a VehicleRecord and the sensors.

One control period's batch, in this order (the autopilot relies on it):

1. TRI_LOCAL_TRUTH        every period: the whole truth (position, velocity, attitude, rates, contact)
2. TRI_ACTUATOR_STATE     every period
3. HIL_STATE_QUATERNION   every ``SLOW_DIVIDER``-th period (period 0 included): the standard truth message,
                          for tools that read it; the autopilot's truth estimator reads TRI_LOCAL_TRUTH
                          (one frame a period fewer on the lockstep's critical path: README, Performance)
4. TRI_SIM_STATUS         every ``SLOW_DIVIDER``-th period
5. HIL_GPS                at the GPS model's rate (10 Hz), else every ``SLOW_DIVIDER``-th period
6. HIL_SENSOR             every period, last: the tick the autopilot answers

All carry the same time_usec (sim time, µs, 0 at start). Units are MAVLink's: see each
builder. Per-arm arrays have three entries; arms beyond three are not reported, missing
arms and joints are NaN.

Each builder has a ``*_fields`` twin giving its message type and the type's constructor arguments: the
lockstep loop packs those (FramePacker.pack_fields) instead of making a message object every period only
to pack it; the builders, for everyone else, make the message of the same arguments.
"""

from __future__ import annotations

import math
from typing import Any

from mavlink_dialect import mavlink
from simulator.environment import Accel6
from simulator.sensors import GpsFix, ImuBaroMag, Sensors, ned_to_geodetic
from simulator.vehicle import VehicleRecord

Fields = tuple[Any, tuple[Any, ...]]  # a message type and its constructor's arguments, in their order

SLOW_DIVIDER = 25  # 250 Hz / 25 = 10 Hz GPS and status
HIL_SENSOR_FIELDS_UPDATED = 0x1FFF  # accel, gyro, mag (x,y,z each), abs/diff pressure, pressure alt, temp
MILLI_G = 9.80665e-3
NAN = float("nan")

# TRI_SIM_STATUS.faults_active: bit n = TRI_FAULT_TYPE n
FAULT_BITS = {
    "disturbance": 1 << mavlink.TRI_FAULT_DISTURBANCE_PROFILE,
    "motor_efficiency": 1 << mavlink.TRI_FAULT_MOTOR_EFFICIENCY,
    "servo_stuck": 1 << mavlink.TRI_FAULT_SERVO_STUCK,
    "wind": 1 << mavlink.TRI_FAULT_WIND,
    "gps_loss": 1 << mavlink.TRI_FAULT_GPS_LOSS,
    "mag_disturbance": 1 << mavlink.TRI_FAULT_MAG_DISTURBANCE,
    "baro_step": 1 << mavlink.TRI_FAULT_BARO_STEP,
}


def _arr3(values: tuple[float, ...]) -> list[float]:
    if len(values) == 3:  # every packaged airframe: three arms
        return list(values)
    out = list(values[:3])
    return out + [NAN] * (3 - len(out))


def _int(x: float, lo: int, hi: int) -> int:
    """Round into an integer field's range; NaN gives 0 (a broken state must not stop the link)."""
    if x != x:
        return 0
    return lo if x <= lo else hi if x >= hi else round(x)


def _i16(x: float) -> int:
    return _int(x, -32768, 32767)


def _u16(x: float) -> int:
    return _int(x, 0, 65535)


def _i32(x: float) -> int:
    return _int(x, -(2**31), 2**31 - 1)


def _message(fields: Fields) -> Any:
    cls, args = fields
    return cls(*args)


def local_truth_fields(t_us: int, r: VehicleRecord) -> Fields:
    """TRI_LOCAL_TRUTH: NED position (m) and velocity (m/s) from the origin, on_ground 0/1, the
    attitude quaternion (w, x, y, z), the body rates (rad/s, FRD)."""
    return mavlink.MAVLink_tri_local_truth_message, (t_us, *r.p_ned, *r.v_ned, int(r.on_ground), list(r.q),
                                                     *r.omega_frd)


def local_truth(t_us: int, r: VehicleRecord) -> Any:
    return _message(local_truth_fields(t_us, r))


def state_quaternion_fields(t_us: int, r: VehicleRecord, sensors: Sensors, wind_ned: tuple[float, ...]) -> Fields:
    """HIL_STATE_QUATERNION (truth): q (w,x,y,z) body FRD -> NED; body rates rad/s; lat/lon
    degE7; alt mm AMSL; vx/vy/vz NED cm/s; air speeds cm/s (|v - wind|); xacc/yacc/zacc the
    specific force in body FRD in mG (what an ideal accelerometer reads: (0, 0, -1000) at rest)."""
    lat, lon, alt = ned_to_geodetic(sensors.home, *r.p_ned)
    vx, vy, vz = r.v_ned
    air = math.sqrt((vx - wind_ned[0]) ** 2 + (vy - wind_ned[1]) ** 2 + (vz - wind_ned[2]) ** 2) * 100.0
    ax, ay, az = r.specific_force_frd
    return mavlink.MAVLink_hil_state_quaternion_message, (
        t_us,
        list(r.q),
        *r.omega_frd,
        _i32(lat * 1e7),
        _i32(lon * 1e7),
        _i32(alt * 1000.0),
        _i16(vx * 100.0),
        _i16(vy * 100.0),
        _i16(vz * 100.0),
        _u16(air),
        _u16(air),
        _i16(ax / MILLI_G),
        _i16(ay / MILLI_G),
        _i16(az / MILLI_G),
    )


def state_quaternion(t_us: int, r: VehicleRecord, sensors: Sensors, wind_ned: tuple[float, ...]) -> Any:
    return _message(state_quaternion_fields(t_us, r, sensors, wind_ned))


def actuator_state_fields(t_us: int, r: VehicleRecord) -> Fields:
    """TRI_ACTUATOR_STATE: rotor speeds rad/s (signed for torque-driven rotors), arm thrusts N
    (n_prop k_f w^2, commanded from the commanded speed; NaN commands where the motor takes a
    torque), tilt_a/tilt_b = first/second joint of each arm in rad; motor_torque_cmd N m (NaN for
    speed-controlled motors)."""
    return mavlink.MAVLink_tri_actuator_state_message, (
        t_us,
        _arr3(r.rotor_speed_cmd),
        _arr3(r.rotor_speed),
        _arr3(r.thrust_cmd),
        _arr3(r.thrust),
        _arr3(r.tilt_a_cmd),
        _arr3(r.tilt_a),
        _arr3(r.tilt_b_cmd),
        _arr3(r.tilt_b),
        _arr3(r.motor_torque_cmd),
    )


def actuator_state(t_us: int, r: VehicleRecord) -> Any:
    return _message(actuator_state_fields(t_us, r))


def sim_status_fields(t_us: int, faults: dict[str, bool], disturbance_active: bool, d: Accel6,
                      real_time_factor: float) -> Fields:
    """TRI_SIM_STATUS: faults bitmask, applied disturbance (m/s^2 on u v w, rad/s^2 on p q r)."""
    bits = 0
    for name, on in faults.items():
        if on:
            bits |= FAULT_BITS[name]
    return mavlink.MAVLink_tri_sim_status_message, (t_us, bits, int(disturbance_active), list(d),
                                                     float(real_time_factor))


def sim_status(t_us: int, faults: dict[str, bool], disturbance_active: bool, d: Accel6, real_time_factor: float) -> Any:
    return _message(sim_status_fields(t_us, faults, disturbance_active, d, real_time_factor))


def hil_gps_fields(t_us: int, fix: GpsFix) -> Fields:
    """HIL_GPS: the fix's own fix type, eph/epv (cm) and satellites; degE7, alt mm AMSL, velocities
    cm/s, cog cdeg, yaw 0 (no heading). Without a fix (NaN position) the integers are 0."""
    vn, ve, vd = fix.v_ned
    ground = math.hypot(vn, ve)
    cog = round(math.degrees(math.atan2(ve, vn)) * 100.0) % 36000 if ground > 0.1 else 65535  # NaN: not > 0.1
    return mavlink.MAVLink_hil_gps_message, (
        t_us,
        fix.fix_type,
        _i32(fix.lat_deg * 1e7),
        _i32(fix.lon_deg * 1e7),
        _i32(fix.alt_m * 1000.0),
        fix.eph_cm,
        fix.epv_cm,
        _u16(ground * 100.0),
        _i16(vn * 100.0),
        _i16(ve * 100.0),
        _i16(vd * 100.0),
        cog,
        fix.satellites,
        0,
        0,
    )


def hil_gps(t_us: int, fix: GpsFix) -> Any:
    return _message(hil_gps_fields(t_us, fix))


def hil_sensor_fields(t_us: int, s: ImuBaroMag) -> Fields:
    """HIL_SENSOR: specific force m/s^2 and rates rad/s in body FRD, field gauss, pressure hPa,
    diff_pressure 0 (no airspeed sensor), pressure_alt m AMSL, temperature degC."""
    return mavlink.MAVLink_hil_sensor_message, (
        t_us,
        *s.accel_frd,
        *s.gyro_frd,
        *s.mag_frd,
        s.abs_pressure_hpa,
        0.0,
        s.pressure_alt_m,
        s.temperature_c,
        HIL_SENSOR_FIELDS_UPDATED,
        0,
    )


def hil_sensor(t_us: int, s: ImuBaroMag) -> Any:
    return _message(hil_sensor_fields(t_us, s))
