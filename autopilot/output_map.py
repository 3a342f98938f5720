"""Actuator setpoints (N, rad, N m) -> the 16 normalised HIL_ACTUATOR_CONTROLS channels.

The channel convention is the airframe format's (airframes/output_convention.py): speed motors
command rotor speed, so thrust F of an arm with n propellers becomes w = sqrt(F / (n k_f)); torque
motors command their torque, -1..1 of max_torque (paper 002).
"""

from __future__ import annotations

import math

from airframes import Airframe
from airframes.output_convention import servo_command_from_angle
from autopilot.types import ActuatorSetpoint

DISARMED_CHANNELS: tuple[float, ...] = (0.0,) * 16


class OutputMap:
    def __init__(self, airframe: Airframe) -> None:
        self.motor = airframe.motor
        self.servo = airframe.servo
        self.torque_driven = airframe.motor.torque_driven
        self.n_props = [len(r.propellers) for r in airframe.rotors]
        joint_names = [[j.name for j in r.tilt_joints] for r in airframe.rotors]
        self.motor_channels: list[tuple[int, int]] = []  # (channel, rotor)
        self.tilt_channels: list[tuple[int, int, int]] = []  # (channel, rotor, joint index)
        for o in airframe.outputs:
            if o.kind == "motor":
                self.motor_channels.append((o.channel, o.rotor))
            else:
                self.tilt_channels.append((o.channel, o.rotor, joint_names[o.rotor].index(o.kind)))
        self.active_mask = sum(1 << o.channel for o in airframe.outputs)
        # the convention's maps folded into one constant each (channels() runs every tick):
        # speed motor u = sqrt(F / (n k_f)) / w_max = sqrt(F k), servo u = a angle + b
        w_max = airframe.motor.max_speed_rad_s
        self._speed_k = [(ch, rotor, 1.0 / (self.n_props[rotor] * self.motor.thrust_coefficient * w_max * w_max))
                         for ch, rotor in self.motor_channels]
        self._torque_k = [(ch, rotor, 1.0 / airframe.motor.max_torque_nm) for ch, rotor in self.motor_channels] \
            if self.torque_driven else []
        servo = airframe.servo
        self._servo_ab = (2.0 / (servo.max_rad - servo.min_rad), -2.0 * servo.min_rad / (servo.max_rad - servo.min_rad)
                          - 1.0) if servo is not None else (0.0, 0.0)

    def rotor_speed(self, rotor: int, thrust: float) -> float:
        return math.sqrt(max(thrust, 0.0) / (self.n_props[rotor] * self.motor.thrust_coefficient))

    def channels(self, sp: ActuatorSetpoint) -> list[float]:
        """The convention's motor_command_from_speed / _from_torque and servo_command_from_angle, with
        their constants folded (tests/test_output_map.py holds the two equal)."""
        out = [0.0] * 16
        if self.torque_driven:
            torque = sp.torque
            for ch, rotor, k in self._torque_k:
                u = torque[rotor] * k
                out[ch] = -1.0 if u < -1.0 else 1.0 if u > 1.0 else u
        else:
            thrust = sp.thrust
            for ch, rotor, k in self._speed_k:
                f = thrust[rotor]
                u = math.sqrt(f * k) if f > 0.0 else 0.0
                out[ch] = 1.0 if u > 1.0 else u
        if self.servo is not None:
            a, b = self._servo_ab
            tilts = sp.tilts
            for ch, rotor, j in self.tilt_channels:
                u = a * tilts[rotor][j] + b
                out[ch] = -1.0 if u < -1.0 else 1.0 if u > 1.0 else u
        return out

    @property
    def channels_neutral(self) -> list[float]:
        """Channels for zero thrust (or torque) and zero tilt."""
        out = [0.0] * 16
        if self.servo is not None:
            for ch, _, _ in self.tilt_channels:
                out[ch] = servo_command_from_angle(0.0, self.servo)
        return out
