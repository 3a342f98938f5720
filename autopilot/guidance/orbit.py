"""A circle around a centre as a smooth trajectory: approach the circle, then go round it.

Angles are measured in the horizontal NED plane from north towards east, so a positive
angular speed is clockwise seen from above (DO_ORBIT's positive radius). The angular speed
ramps up at a bounded tangential acceleration and the goal carries the circle's velocity
and centripetal acceleration, so the reference model follows it without lag or steps.
"""

from __future__ import annotations

import math

from autopilot.guidance.goals import PositionGoal
from autopilot.types import Vec3
from mavlink_dialect import mavlink as ml

APPROACH_TOLERANCE_M = 0.3
TANGENTIAL_ACCEL_M_S2 = 0.5


class OrbitPath:
    def __init__(self, centre: tuple[float, float], z: float, radius_m: float, speed_m_s: float,
                 yaw_behaviour: int, angle_rad: float, start: Vec3, start_yaw: float) -> None:
        self.cx, self.cy = centre
        self.z = z
        self.radius = radius_m
        self.omega_target = speed_m_s / radius_m
        self.yaw_behaviour = yaw_behaviour
        self.angle = angle_rad
        dx, dy = start[0] - self.cx, start[1] - self.cy
        # from the centre itself, start on the circle straight ahead of the vehicle
        self.theta = math.atan2(dy, dx) if math.hypot(dx, dy) > 0.05 else start_yaw
        self.omega = 0.0
        self.travelled = 0.0
        self.circling = False

    @property
    def done(self) -> bool:
        return self.travelled >= self.angle

    def point(self) -> Vec3:
        return (self.cx + self.radius * math.cos(self.theta), self.cy + self.radius * math.sin(self.theta), self.z)

    def step(self, dt: float, ref_pos: Vec3) -> PositionGoal:
        """The goal for this tick; ref_pos is the reference model's position."""
        p = self.point()
        if self.done:
            return PositionGoal(p, None, None, None, None)
        if not self.circling:
            if math.dist(ref_pos, p) > APPROACH_TOLERANCE_M:
                return PositionGoal(p, None, None, None, None)
            self.circling = True
        alpha_max = TANGENTIAL_ACCEL_M_S2 / self.radius
        dw = max(-alpha_max * dt, min(alpha_max * dt, self.omega_target - self.omega))
        alpha = dw / dt if dt > 0 else 0.0
        self.omega += dw
        self.theta += self.omega * dt
        self.travelled += abs(self.omega) * dt
        c, s, r, w = math.cos(self.theta), math.sin(self.theta), self.radius, self.omega
        pos = (self.cx + r * c, self.cy + r * s, self.z)
        vel = (-r * w * s, r * w * c, 0.0)
        acc = (-r * w * w * c - r * alpha * s, -r * w * w * s + r * alpha * c, 0.0)
        return PositionGoal(pos, vel, acc, None, None)

    def yaw(self) -> tuple[float, float] | None:
        """(yaw, yaw rate) the behaviour asks for, or None to keep the yaw goal. Taken from the
        goal's angle, not the vehicle's position, so it is smooth even from the centre."""
        if self.yaw_behaviour == ml.ORBIT_YAW_BEHAVIOUR_HOLD_FRONT_TO_CIRCLE_CENTER:
            return self.theta + math.pi, self.omega
        if self.yaw_behaviour == ml.ORBIT_YAW_BEHAVIOUR_HOLD_FRONT_TANGENT_TO_CIRCLE:
            direction = 1.0 if self.omega_target >= 0 else -1.0
            return self.theta + direction * math.pi / 2, self.omega
        return None
