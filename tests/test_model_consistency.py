"""The autopilot's paper-000 model equals the simulator's first-principles physics."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from airframes import load_airframe
from autopilot.allocation.effectiveness import effectiveness_matrix, paper000_wrench, theta_map
from autopilot.output_map import OutputMap
from autopilot.types import ActuatorSetpoint
from simulator.rotor_kinematics import RotorKinematics

AF = load_airframe("tilt_tri_2dof")


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3),
    st.lists(st.floats(-math.pi / 2, math.pi / 2), min_size=6, max_size=6),
)
def test_eq23_and_effectiveness_match_first_principles(throttle, angles):
    kin = RotorKinematics(AF)
    speeds = [u * AF.motor.max_speed_rad_s for u in throttle]
    joints = [(angles[i], angles[3 + i]) for i in range(3)]
    sim_wrench, sim_thrust = kin.wrench(speeds, joints)
    tau = [*sim_thrust, *angles]
    eq23 = paper000_wrench(tau, 0.413)
    b_theta = effectiveness_matrix(AF) @ np.array(theta_map(tuple(sim_thrust), tuple(joints)))
    assert np.allclose(sim_wrench, eq23, atol=1e-9)
    assert np.allclose(sim_wrench, b_theta, atol=1e-9)


def test_output_map_thrust_matches_simulator_thrust():
    """Autopilot thrust -> channel -> simulator speed -> thrust is the identity."""
    from airframes.output_convention import motor_speed_from_command, servo_angle_from_command

    kin = RotorKinematics(AF)
    om = OutputMap(AF)
    for f in (0.0, 0.5, 4.9, 9.99):
        ch = om.channels(ActuatorSetpoint((f, f, f), ((0.1, -0.2),) * 3))
        for out in AF.outputs:
            if out.kind == "motor":
                w = motor_speed_from_command(ch[out.channel], AF.motor)
                assert abs(kin.arm_thrust(out.rotor, w) - f) < 1e-9
            else:
                angle = servo_angle_from_command(ch[out.channel], AF.servo)
                assert abs(angle - (0.1 if out.kind == "alpha" else -0.2)) < 1e-9
