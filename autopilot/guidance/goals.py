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
