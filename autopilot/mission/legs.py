"""Straight legs and orbits on the Navigator, shared by the mission, RTL and hold-mode commands.

A leg caps each axis of the reference model at the path speed times that axis's share of
the leg, so the vehicle flies a straight line at the asked speed and the reference model
keeps every transition smooth.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from autopilot.guidance.goals import AttitudeGoal, PositionGoal
from autopilot.guidance.navigator import Navigator
from autopilot.guidance.orbit import OrbitPath
from autopilot.types import Vec3

MIN_AXIS_SPEED_M_S = 0.05  # an axis the leg barely moves on still converges


class Speeds(NamedTuple):
    path: float | None = None  # m/s along the leg; None: the navigator's default
    climb: float | None = None
    descent: float | None = None


DEFAULT_SPEEDS = Speeds()


def fly_to(nav: Navigator, target: Vec3, speeds: Speeds = DEFAULT_SPEEDS, yaw: float | None = None) -> None:
    start = nav.pos_ref.pos
    d = [t - s for t, s in zip(target, start, strict=True)]
    length = math.sqrt(sum(c * c for c in d))
    v = nav.pos_ref.default_v_max if speeds.path is None else speeds.path
    shares = [abs(c) / length for c in d] if length > 1e-6 else [1.0, 1.0, 1.0]
    caps = [max(MIN_AXIS_SPEED_M_S, v * share) for share in shares]
    vertical = speeds.climb if d[2] < 0 else speeds.descent
    if vertical is not None:
        caps[2] = min(caps[2], vertical)
    nav.set_speed_limits((caps[0], caps[1], caps[2]))
    nav.set_position_goal(PositionGoal(target, None, None, yaw, None))


def follow_orbit(nav: Navigator, orbit: OrbitPath, dt: float) -> None:
    """One tick of an orbit: position goal with feed-forward, yaw as the behaviour asks."""
    nav.set_speed_limits(None)
    nav.set_position_goal(orbit.step(dt, nav.pos_ref.pos))
    yaw = orbit.yaw()
    if yaw is not None:
        r, p, _ = nav.attitude_goal.euler
        rate = None if orbit.done else (0.0, 0.0, yaw[1])
        nav.set_attitude_goal(AttitudeGoal((r, p, yaw[0]), rate))


def horizontal_distance(a: Vec3, b: Vec3) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])
