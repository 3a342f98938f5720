"""OutputMap.channels folds the wire convention's maps into one constant per channel (it runs every tick):
held equal to the convention's own functions (airframes/output_convention.py), on every airframe, for
setpoints inside, at and beyond every limit."""

from __future__ import annotations

import math

import pytest
from airframe_sets import ALL_AIRFRAMES
from hypothesis import given, settings
from hypothesis import strategies as st

from airframes import load_airframe
from airframes.output_convention import (
    motor_command_from_speed,
    motor_command_from_torque,
    servo_command_from_angle,
)
from autopilot.output_map import OutputMap
from autopilot.types import ActuatorSetpoint


def by_the_convention(om: OutputMap, sp: ActuatorSetpoint) -> list[float]:
    out = [0.0] * 16
    for ch, rotor in om.motor_channels:
        if om.torque_driven:
            out[ch] = motor_command_from_torque(sp.torque[rotor], om.motor)
        else:
            out[ch] = motor_command_from_speed(om.rotor_speed(rotor, sp.thrust[rotor]), om.motor)
    for ch, rotor, j in om.tilt_channels:
        out[ch] = servo_command_from_angle(sp.tilts[rotor][j], om.servo)
    return out


@pytest.mark.parametrize("name", ALL_AIRFRAMES)
@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_channels_equal_the_convention(name, data):
    af = load_airframe(name)
    om = OutputMap(af)
    n = len(af.rotors)
    f_top = 1.5 * af.max_pair_thrust_N  # beyond the motor's speed limit too
    thrust = data.draw(st.lists(st.floats(-1.0, f_top), min_size=n, max_size=n))
    u_top = 1.5 * af.motor.max_torque_nm if af.motor.torque_driven else 0.0
    torque = data.draw(st.lists(st.floats(-u_top, u_top), min_size=n, max_size=n)) if af.motor.torque_driven else []
    tilts = tuple(tuple(data.draw(st.floats(-2.5, 2.5)) for _ in r.tilt_joints) for r in af.rotors)
    sp = ActuatorSetpoint(tuple(thrust), tilts, tuple(torque))
    got, want = om.channels(sp), by_the_convention(om, sp)
    assert all(-1.0 <= u <= 1.0 for u in got)
    assert got == pytest.approx(want, abs=1e-12, rel=1e-12)


@pytest.mark.parametrize("name", ALL_AIRFRAMES)
def test_limits_exactly(name):
    """Full thrust (or torque) is exactly 1, none exactly 0, the servo's ends exactly -1 and +1."""
    af = load_airframe(name)
    om = OutputMap(af)
    n = len(af.rotors)
    if af.motor.torque_driven:
        sp = ActuatorSetpoint((0.0,) * n, tuple(() for _ in af.rotors), (af.motor.max_torque_nm,) * n)
        assert [om.channels(sp)[ch] for ch, _ in om.motor_channels] == [1.0] * n
    else:
        top = tuple(len(r.propellers) * af.motor.thrust_coefficient * af.motor.max_speed_rad_s ** 2
                    for r in af.rotors)
        for thrust, want in ((top, 1.0), ((0.0,) * n, 0.0), ((math.nan,) * n, 0.0)):
            sp = ActuatorSetpoint(thrust, tuple((0.0,) * len(r.tilt_joints) for r in af.rotors))
            assert [om.channels(sp)[ch] for ch, _ in om.motor_channels] == pytest.approx([want] * n, abs=1e-12)
    if af.servo is not None:
        for angle, want in ((af.servo.min_rad, -1.0), (af.servo.max_rad, 1.0)):
            sp = ActuatorSetpoint((0.0,) * n, tuple((angle,) * len(r.tilt_joints) for r in af.rotors))
            assert [om.channels(sp)[ch] for ch, _, _ in om.tilt_channels] == pytest.approx(
                [want] * len(om.tilt_channels), abs=1e-12)
