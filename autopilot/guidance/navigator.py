"""Turns the active goal into the smooth TrajectorySetpoint the controller tracks.

Position and attitude have separate reference models: on the over-actuated airframe they
are tracked independently, so the body attitude goal survives position moves and holds.
"""

from __future__ import annotations

import math

from autopilot.guidance.goals import (
    MAX_PROPAGATION_S,
    AttitudeGoal,
    PositionGoal,
    propagate_attitude,
    propagate_position,
)
from autopilot.guidance.reference_model import AxisReference, Reference3, unwrap_near
from autopilot.mathutil import wrap_pi
from autopilot.types import CircleGoal, TrajectorySetpoint, Vec3, VehicleState

ZERO3: Vec3 = (0.0, 0.0, 0.0)


class Navigator:
    def __init__(self, guidance: dict[str, float]) -> None:
        g = {k: float(v) for k, v in guidance.items()}
        self.max_tilt = g["max_tilt_setpoint_rad"]
        self.pos_ref = Reference3(g["position_bandwidth_rad_s"], g["max_speed_m_s"], g["max_accel_m_s2"],
                                  g.get("max_jerk_m_s3", math.inf))
        self.att_ref = [
            AxisReference(g["attitude_bandwidth_rad_s"], g["max_rate_rad_s"], g["max_ang_accel_rad_s2"])
            for _ in range(3)
        ]
        self.position_goal = PositionGoal(ZERO3, None, None, None, None)
        self.attitude_goal = AttitudeGoal(ZERO3)
        self._position_goal_age = 0.0
        self._attitude_goal_age = 0.0
        # circle motion, flown by the controller itself (an airframe that cannot hover): passed on
        self.circle: CircleGoal | None = None

    def reset(self, state: VehicleState) -> None:
        """Start the references at the vehicle's state, at rest (on arming)."""
        self.reset_references(state)
        self.position_goal = PositionGoal(state.pos_ned, None, None, None, None)
        self.attitude_goal = AttitudeGoal((0.0, 0.0, state.euler[2]))
        self.circle = None

    def reset_references(self, state: VehicleState) -> None:
        """The references at the vehicle's state, at rest; the goals kept."""
        self.pos_ref.reset(state.pos_ned)
        for ax, e in zip(self.att_ref, state.euler, strict=True):
            ax.reset(e)

    def hold_here(self, state: VehicleState) -> None:
        """Hold the reference's current position; keep the attitude goal (it may be tilted), at rest."""
        self.position_goal = PositionGoal(self.pos_ref.pos, None, None, None, None)
        self.attitude_goal = self.attitude_goal._replace(euler_rate=None)

    def set_position_goal(self, goal: PositionGoal) -> None:
        self.position_goal = goal
        self._position_goal_age = 0.0
        if goal.yaw is not None:
            r, p, _ = self.attitude_goal.euler
            self.attitude_goal = AttitudeGoal((r, p, goal.yaw))

    def set_attitude_goal(self, goal: AttitudeGoal) -> None:
        r, p, y = goal.euler
        lim = self.max_tilt
        self.attitude_goal = AttitudeGoal((max(-lim, min(lim, r)), max(-lim, min(lim, p)), wrap_pi(y)),
                                          goal.euler_rate)
        self._attitude_goal_age = 0.0

    def set_vertical_speed_limit(self, v_max: float | None) -> None:
        self.pos_ref.set_speed_limit(2, v_max)

    def set_speed_limits(self, v_ned: Vec3 | None) -> None:
        """Per-axis cruise speeds (m/s) of the reference; None restores the defaults."""
        for i in range(3):
            self.pos_ref.set_speed_limit(i, None if v_ned is None else v_ned[i])

    def step(self, dt: float) -> TrajectorySetpoint:
        g = self.position_goal
        ref = self.pos_ref
        vel = g.vel_ned if g.vel_ned is not None else ZERO3
        acc = g.acc_ned if g.acc_ned is not None else ZERO3
        if g.pos_ned is not None:
            pos = g.pos_ned
        else:
            # velocity / acceleration control: the position goal rides with the reference
            pos = ref.pos
            if g.vel_ned is None:
                vel = ref.vel
        if g.pos_ned is not None and g.vel_ned is not None and g.acc_ned is not None:
            ref.step_trajectory(dt, pos, vel, acc)
        else:
            ref.step(dt, pos, vel, acc)
        # a streamed trajectory moves on between its messages: dead-reckon it to the next tick
        if self._position_goal_age < MAX_PROPAGATION_S:
            self._position_goal_age += dt
            self.position_goal = propagate_position(g, dt)
        elif g.pos_ned is not None and (g.vel_ned is not None or g.acc_ned is not None):
            self.position_goal = g._replace(vel_ned=None, acc_ned=None)  # stale stream: stop there

        if g.yaw is None and g.yaw_rate is not None:
            r, p, y = self.attitude_goal.euler
            self.attitude_goal = AttitudeGoal((r, p, wrap_pi(y + g.yaw_rate * dt)))
        euler = self.attitude_goal.euler
        yaw_t = unwrap_near(euler[2], self.att_ref[2].p)
        targets = (euler[0], euler[1], yaw_t)
        rates = self.attitude_goal.euler_rate or ZERO3
        for ax, target, rate in zip(self.att_ref, targets, rates, strict=True):
            ax.step(dt, target, rate)
        if self._attitude_goal_age < MAX_PROPAGATION_S:
            self._attitude_goal_age += dt
            self.attitude_goal = propagate_attitude(self.attitude_goal, dt)
        elif self.attitude_goal.euler_rate is not None:
            self.attitude_goal = self.attitude_goal._replace(euler_rate=None)
        a0, a1, a2 = self.att_ref
        return TrajectorySetpoint(
            ref.pos, ref.vel, ref.acc,
            (a0.p, a1.p, wrap_pi(a2.p)), (a0.v, a1.v, a2.v), (a0.a, a1.a, a2.a),
            ref.jerk, self.circle,
        )
