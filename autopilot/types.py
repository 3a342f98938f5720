"""Typed, immutable records passed between the stages of the loop.

Frames: positions and velocities in local NED (m, m/s) around home, body axes FRD,
attitude as the body->NED quaternion (w, x, y, z) and ZYX Euler angles (roll, pitch, yaw).
"""

from __future__ import annotations

from typing import NamedTuple

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


class VehicleState(NamedTuple):
    t: float  # autopilot clock, s (sim time in lockstep)
    pos_ned: Vec3
    vel_ned: Vec3
    quat: Quat  # body FRD -> NED
    euler: Vec3  # roll, pitch, yaw (rad)
    omega_frd: Vec3  # body rates (rad/s)
    on_ground: bool


class TrajectorySetpoint(NamedTuple):
    """What the controller tracks: smooth position and Euler-angle references with derivatives."""

    pos_ned: Vec3
    vel_ned: Vec3
    acc_ned: Vec3
    euler: Vec3
    euler_rate: Vec3
    euler_acc: Vec3


class Wrench(NamedTuple):
    """Body FRD force (N) and moment (N m) about the centre of mass: the virtual control U."""

    x: float
    y: float
    z: float
    l: float
    m: float
    n: float


ZERO_WRENCH = Wrench(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


class ActuatorSetpoint(NamedTuple):
    """Physical actuator targets: thrust of each arm (N) and the angle of each tilt joint (rad).

    `tilts[i]` holds the joint angles of arm i in the airframe's joint order.
    """

    thrust: tuple[float, ...]
    tilts: tuple[tuple[float, ...], ...]


class AllocationResult(NamedTuple):
    setpoint: ActuatorSetpoint
    requested: Wrench
    achieved: Wrench
    saturated_mask: int  # bit per output channel at a limit
    feasible: bool  # achieved == requested
    iterations: int
