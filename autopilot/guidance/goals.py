"""What the vehicle is asked to do, in one frame (local NED), after validation.

Incoming MAVLink setpoints are turned into these records by `autopilot/gcs/setpoints.py`;
only finite, in-range values ever get here.
"""

from __future__ import annotations

from typing import NamedTuple

from autopilot.types import Vec3


class PositionGoal(NamedTuple):
    pos_ned: Vec3 | None  # None: not commanded (velocity or acceleration control)
    vel_ned: Vec3 | None
    acc_ned: Vec3 | None
    yaw: float | None
    yaw_rate: float | None


class AttitudeGoal(NamedTuple):
    euler: Vec3  # roll, pitch, yaw (rad)
    euler_rate: Vec3 | None = None  # feed-forward (rad/s) of a streamed attitude trajectory


MAX_PROPAGATION_S = 1.0  # a streamed target is dead-reckoned at most this long past its message


def propagate_position(goal: PositionGoal, dt: float) -> PositionGoal:
    """The target dt later, by its own velocity and acceleration (a streamed trajectory)."""
    if goal.pos_ned is None or (goal.vel_ned is None and goal.acc_ned is None) or dt <= 0.0:
        return goal
    v = goal.vel_ned or (0.0, 0.0, 0.0)
    a = goal.acc_ned or (0.0, 0.0, 0.0)
    p = goal.pos_ned
    h = 0.5 * dt * dt
    pos = (p[0] + v[0] * dt + a[0] * h, p[1] + v[1] * dt + a[1] * h, p[2] + v[2] * dt + a[2] * h)
    vel = None if goal.vel_ned is None else (v[0] + a[0] * dt, v[1] + a[1] * dt, v[2] + a[2] * dt)
    return goal._replace(pos_ned=pos, vel_ned=vel)


def propagate_attitude(goal: AttitudeGoal, dt: float) -> AttitudeGoal:
    if goal.euler_rate is None or dt <= 0.0:
        return goal
    e, w = goal.euler, goal.euler_rate
    return goal._replace(euler=(e[0] + w[0] * dt, e[1] + w[1] * dt, e[2] + w[2] * dt))
