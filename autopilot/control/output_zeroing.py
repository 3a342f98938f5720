"""Discrete output zeroing: circle motion of the three-input skew tri-rotor (paper 002, section IV).

1st step (eqs. 24-32). Outputs h = xi - xi_ref(t) (NED), each of relative degree 3:
    xi''' = a(q) + A(q) u                                 (autopilot/control/skew_model.py)
    u = A^-1 (xi_ref''' + v - a),   v = -K sigma          (eq. 25: u = -alpha^-1 (beta - v))
    sigma = [h1, h1', h1'', h2, h2', h2'', h3, h3', h3'']  (eq. 32's order)
    h' = v_ned - xi_ref',   h'' = R F(w) / m + g - xi_ref''   (F from the measured rotor speeds)
K is the LQ gain of the 9-state triple-integrator chain (eqs. 29-31), solved once with
scipy.linalg.solve_continuous_are. Q = diag(lq_q) weights sigma in eq. 32's order, so Table IV's
100 weights h3 (the altitude error). The continuous design is kept because the closed-loop poles
(0.7-2.2 rad/s) are two orders below the 250 Hz loop: the discrete ARE at 4 ms differs by < 1 %.
The inversion itself is done in two exact stages instead of forming A^-1: the rotor accelerations
w' = diag(1/c) D^-1 (m R^T jerk - omega x F) (c_i = 2 k_p |w_i|), then u = M_u^-1 (w' - drift).

2nd step (eqs. 15-23, 36-38, ERRATA). Psi = yaw, Theta = atan2(y - y_c, x - x_c) (eq. 17), its rate
eq. 18 with the sign corrected (and the centre's own velocity subtracted while it moves); the face
that must point at the centre is the body's forward axis x_F, so e = wrap(Psi - (Theta + pi)).
Every update_interval_s the revolution angle's plan Theta_d is re-planned: Theta_d' is the quintic
from its value at t_k to u_v = Psi'(t_k) + kp e + ki int e (eq. 38) with Theta_d'' = Theta_d''' = 0
at both ends, so Theta_d is eq. 36's sixth-order polynomial (conditions I-VII as ERRATA reads
them). Conditions I-IV are taken from the previous plan's end (not from the measured Theta, as the
paper prints I-II): the plans then join C3 and the reference never jumps, whatever h is.
kp e + ki int e is clipped to +-max_rate_correction_rad_s (the integral is held inside the clip).

Reference (NED), always C3 so relative degree 3 is never handed a jump:
* no circle (setpoint.circle is None): the setpoint's pos/vel/acc/jerk (climb, descent), 1st step;
* a circle: xi_c(t) = c(t) + rho(t) (cos Theta_d, sin Theta_d, 0), with the centre c (z = the
  altitude) and radius rho each a C3 septic segment: a change of centre, altitude or radius starts a
  segment from the current value and its first three derivatives to the new value with zero
  derivatives, lasting max(transition_min_s, 35/16 |change| / transition_speed_mps) (35/16 = peak
  speed of the septic per unit of mean speed);
* circle start (from a trajectory) and circle end (back to the trajectory): the new source plus an
  offset that starts at (old reference - new source) in value and three derivatives and decays to 0
  with a septic Hermite segment of the same duration rule; the first update with a circle starts it
  from the measured state (position, velocity, acceleration R F/m + g);
* the circle's phase at start: with face_centre, Theta_d(t0) = yaw - pi, so that the front faces the
  centre from the start: the yaw turns at its natural rate and Theta_d at the goal's rate, which
  guidance sets to that natural rate (circle_equilibrium in skew_model.py); a measured yaw rate
  would not do, it is unsettled at a start from rest; otherwise the angle of the circle's point
  nearest the old reference;
* Theta_d is re-planned only at plan boundaries (where Theta_d'' = Theta_d''' = 0), every
  update_interval_s from the circle's start: to u_v in the 2nd step, otherwise to the goal's rate;
* the 2nd step starts at the first boundary at least max(first_step_s, T_offset) after the start
  (Table IV: 5 s) and only with face_centre; Theta uses the reference centre c(t).

Near w_i = 0 (the decoupling matrix is singular there): |w_i| is floored at
min_rotor_speed_rad_s in the inversion, and the commanded rotor acceleration is clamped so that
every rotor speed is driven back into [min_rotor_speed_rad_s, max_speed_rad_s] with the time
constant rotor_guard_time_s (a rotor is never commanded through zero). Tracking is then not exact,
but the torques stay bounded and finite. A non-finite state gives the torques that hold the hover
rotor speed; a non-finite trajectory setpoint is replaced by a hold of the last good position and an
invalid circle goal (radius <= 0, non-finite) keeps the previous goal, both counted in
``rejected_setpoints``. The disturbance estimate is not used (no observer on this airframe).

Returned wrench (the seam to the "rotor_torque" allocator): force = the current body force
F(w_measured) (the force is a state of this vehicle, not an input: requested = achieved), moment =
sum r_i x F_i(w_measured) - sum u_i d_i, which the allocator inverts back to u exactly.
Per step: plain floats; numpy and scipy at construction only.
"""

from __future__ import annotations

import math
from operator import mul
from typing import ClassVar

import numpy as np
import scipy.linalg

from airframes import Airframe
from autopilot.control.base import Disturbance
from autopilot.control.skew_model import SkewRotorModel
from autopilot.mathutil import Mat3, mat_vec, quat_to_rotation, wrap_pi
from autopilot.registry import CONTROLLERS
from autopilot.types import CircleGoal, TrajectorySetpoint, VehicleState, Wrench

Vec4 = tuple[float, float, float, float]  # a value and its first three time derivatives

DEFAULTS: dict[str, object] = {
    "lq_q": [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 100.0, 1.0, 1.0],  # Table IV, sigma in eq. 32's order
    "lq_r": [1.0, 1.0, 1.0],  # Table IV
    "update_interval_s": 1.0,  # t_{k+1} - t_k of the Theta_d plans (Table IV)
    "kp": 0.01,  # eq. (38), Table IV
    "ki": 0.001,
    "first_step_s": 5.0,  # 1st step only for this long after a circle starts (Table IV)
    "max_rate_correction_rad_s": 0.3,  # |kp e + ki int e| bound in u_v
    "min_rotor_speed_rad_s": 100.0,  # floor of |w| in the inversion; the guard's lower speed
    "rotor_guard_time_s": 0.05,  # time constant that drives a rotor back inside its speed range
    "transition_min_s": 3.0,  # shortest C3 transition (circle start, change, end)
    "transition_speed_mps": 0.3,  # mean speed of a transition, sets its duration from the distance
}
MIN_CENTRE_DISTANCE_M = 0.01  # below this Theta is undefined: e is held at 0


def _triple_integrator_lq(q: list[float], r: list[float]) -> tuple[tuple[float, ...], ...]:
    a3 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    b3 = np.array([[0.0], [0.0], [1.0]])
    a = np.kron(np.eye(3), a3)
    b = np.kron(np.eye(3), b3)
    qm, rm = np.diag(q), np.diag(r)
    p = scipy.linalg.solve_continuous_are(a, b, qm, rm)
    k = np.linalg.solve(rm, b.T @ p)
    return tuple(tuple(float(x) for x in row) for row in k)


def _floats(config: dict[str, object], key: str, n: int) -> list[float]:
    raw = config.get(key, DEFAULTS[key])
    if not isinstance(raw, list | tuple) or len(raw) != n:
        raise ValueError(f"autopilot.controller.{key}: expected {n} numbers, got {raw!r}")
    out = [float(x) for x in raw]
    if not all(math.isfinite(x) and x > 0.0 for x in out):
        raise ValueError(f"autopilot.controller.{key}: every entry must be positive and finite, got {out}")
    return out


def _number(config: dict[str, object], key: str, *, positive: bool = True) -> float:
    raw = config.get(key, DEFAULTS[key])
    if isinstance(raw, bool) or not isinstance(raw, int | float) or not math.isfinite(float(raw)):
        raise ValueError(f"autopilot.controller.{key}: expected a finite number, got {raw!r}")
    x = float(raw)
    if x < 0.0 or (positive and x == 0.0):
        raise ValueError(f"autopilot.controller.{key}: must be {'> 0' if positive else '>= 0'}, got {x}")
    return x


# --- C3 segments ------------------------------------------------------------------------------

# Septic Hermite: q(x) = sum c_k x^k on [0, 1] with c_0..c_3 from the start's value and derivatives
# and q = q' = q'' = q''' = 0 at x = 1. c_4..c_7 = SEPTIC_END @ (-(sum c_k), -(sum k c_k), ...) over
# k = 0..3: the inverse of the end conditions' 4x4 matrix, once.
_END = np.array([[1.0, 1.0, 1.0, 1.0], [4.0, 5.0, 6.0, 7.0], [12.0, 20.0, 30.0, 42.0],
                 [24.0, 60.0, 120.0, 210.0]])
SEPTIC_END = tuple(tuple(float(x) for x in row) for row in np.linalg.inv(_END))


class SepticSegment:
    """A scalar that moves C3 from its current value and derivatives to a target, then stays."""

    __slots__ = ("target", "t0", "duration", "c")

    def __init__(self, value: float) -> None:
        self.target = value
        self.t0 = 0.0
        self.duration = 0.0
        self.c = (0.0,) * 8

    def start(self, t: float, now: Vec4, target: float, duration: float) -> None:
        """From ``now`` (value and three derivatives at t) to ``target`` in ``duration`` s."""
        tt = duration
        c0, c1, c2, c3 = now[0] - target, now[1] * tt, now[2] * tt * tt / 2.0, now[3] * tt ** 3 / 6.0
        rhs = (-(c0 + c1 + c2 + c3), -(c1 + 2 * c2 + 3 * c3), -(2 * c2 + 6 * c3), -(6 * c3))
        e = SEPTIC_END
        c4, c5, c6, c7 = (sum(e[i][j] * rhs[j] for j in range(4)) for i in range(4))
        self.target, self.t0, self.duration = target, t, duration
        self.c = (c0, c1, c2, c3, c4, c5, c6, c7)

    def active(self, t: float) -> bool:
        return t < self.t0 + self.duration

    def eval(self, t: float) -> Vec4:
        tau = t - self.t0
        if tau >= self.duration or self.duration <= 0.0:
            return (self.target, 0.0, 0.0, 0.0)
        tt = self.duration
        x = max(tau, 0.0) / tt
        c0, c1, c2, c3, c4, c5, c6, c7 = self.c
        q = c0 + x * (c1 + x * (c2 + x * (c3 + x * (c4 + x * (c5 + x * (c6 + x * c7))))))
        q1 = c1 + x * (2 * c2 + x * (3 * c3 + x * (4 * c4 + x * (5 * c5 + x * (6 * c6 + x * 7 * c7)))))
        q2 = 2 * c2 + x * (6 * c3 + x * (12 * c4 + x * (20 * c5 + x * (30 * c6 + x * 42 * c7))))
        q3 = 6 * c3 + x * (24 * c4 + x * (60 * c5 + x * (120 * c6 + x * 210 * c7)))
        return (self.target + q, q1 / tt, q2 / (tt * tt), q3 / (tt * tt * tt))


class RevolutionPlan:
    """Theta_d of eq. (36): over [t_k, t_k + T] the rate is the quintic smoothstep from w0 to w1
    (zero acceleration and jerk at both ends), Theta_d its integral; constant rate w1 afterwards."""

    __slots__ = ("t_k", "theta0", "w0", "w1", "duration")

    def __init__(self, t: float, theta: float, rate: float) -> None:
        self.t_k, self.theta0, self.w0, self.w1, self.duration = t, theta, rate, rate, 1.0

    def eval(self, t: float) -> Vec4:
        tau = t - self.t_k
        tt = self.duration
        dw = self.w1 - self.w0
        if tau >= tt:
            return (self.theta0 + (self.w0 + 0.5 * dw) * tt + self.w1 * (tau - tt), self.w1, 0.0, 0.0)
        x = max(tau, 0.0) / tt
        x2 = x * x
        x3 = x2 * x
        big_s = x3 * x * (2.5 - 3.0 * x + x2)  # integral of the smoothstep
        s = x3 * (10.0 - 15.0 * x + 6.0 * x2)
        s1 = 30.0 * x2 * (1.0 - x) * (1.0 - x)
        s2 = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)
        return (self.theta0 + self.w0 * tau + dw * tt * big_s, self.w0 + dw * s, dw * s1 / tt, dw * s2 / (tt * tt))

    def replan(self, t: float, rate: float, duration: float) -> None:
        theta, w, _, _ = self.eval(t)
        self.t_k, self.theta0, self.w0, self.w1, self.duration = t, theta, w, rate, duration


# --- the controller ---------------------------------------------------------------------------


class DiscreteOutputZeroing:
    type_id: ClassVar[int] = 4  # TRI_CONTROLLER_OUTPUT_ZEROING

    def __init__(self, airframe: Airframe, config: dict[str, object]) -> None:
        self.model = SkewRotorModel(airframe)
        self.k_lq = _triple_integrator_lq(_floats(config, "lq_q", 9), _floats(config, "lq_r", 3))
        self.interval = _number(config, "update_interval_s")
        self.kp = _number(config, "kp", positive=False)
        self.ki = _number(config, "ki", positive=False)
        self.first_step_s = _number(config, "first_step_s", positive=False)
        self.max_correction = _number(config, "max_rate_correction_rad_s")
        self.w_min = _number(config, "min_rotor_speed_rad_s")
        self.w_max = float(airframe.motor.max_speed_rad_s)
        if not self.w_max > self.w_min:
            raise ValueError("motor.max_speed_rad_s must exceed autopilot.controller.min_rotor_speed_rad_s")
        self.guard_time = _number(config, "rotor_guard_time_s")
        self.transition_min = _number(config, "transition_min_s")
        self.transition_speed = _number(config, "transition_speed_mps")
        w_h = self.model.hover_rotor_speed()
        self._hover_w = (w_h, w_h, w_h)
        self.reset()

    def reset(self) -> None:
        # telemetry
        self.h = (0.0, 0.0, 0.0)
        self.e = 0.0
        self.e_dot = 0.0
        self.theta_d_dot = 0.0
        self.u_v = 0.0
        self.step = 1
        self.torques = (0.0, 0.0, 0.0)
        self.jerk_cmd = (0.0, 0.0, 0.0)  # xi_ref''' - K sigma (NED, m/s^3)
        self.reference: tuple[Vec4, Vec4, Vec4] = ((0.0,) * 4,) * 3  # type: ignore[assignment]
        self.rejected_setpoints = 0
        # reference
        self._started = False
        self._goal: CircleGoal | None = None
        self._offset = [SepticSegment(0.0), SepticSegment(0.0), SepticSegment(0.0)]
        self._centre = [SepticSegment(0.0), SepticSegment(0.0), SepticSegment(0.0)]
        self._radius = SepticSegment(1.0)
        self._plan = RevolutionPlan(0.0, 0.0, 0.0)
        self._next_plan = 0.0
        self._second_from = math.inf
        self._int_e = 0.0
        self._t_prev: float | None = None
        self._last_traj: TrajectorySetpoint | None = None

    # --- reference -----------------------------------------------------------------------------

    def _duration(self, distance: float) -> float:
        return max(self.transition_min, 35.0 / 16.0 * distance / self.transition_speed)

    def _circle_ref(self, t: float) -> tuple[Vec4, Vec4, Vec4]:
        """x, y, z of the circle source, each as (value, 1st, 2nd, 3rd derivative)."""
        th, th1, th2, th3 = self._plan.eval(t)
        rho0, rho1, rho2, rho3 = self._radius.eval(t)
        c, s = math.cos(th), math.sin(th)
        # E0 = (c, s), Et = (-s, c); E1 = th1 Et, E2 = th2 Et - th1^2 E0, E3 = (th3 - th1^3) Et - 3 th1 th2 E0
        k2, k3 = -th1 * th1, -3.0 * th1 * th2
        t3 = th3 - th1 * th1 * th1
        out = []
        for axis, (e0, et) in enumerate(((c, -s), (s, c))):
            e1, e2, e3 = th1 * et, th2 * et + k2 * e0, t3 * et + k3 * e0
            cv = self._centre[axis].eval(t)
            out.append((cv[0] + rho0 * e0,
                        cv[1] + rho1 * e0 + rho0 * e1,
                        cv[2] + rho2 * e0 + 2.0 * rho1 * e1 + rho0 * e2,
                        cv[3] + rho3 * e0 + 3.0 * rho2 * e1 + 3.0 * rho1 * e2 + rho0 * e3))
        out.append(self._centre[2].eval(t))
        return out[0], out[1], out[2]

    @staticmethod
    def _traj_ref(sp: TrajectorySetpoint) -> tuple[Vec4, Vec4, Vec4]:
        p, v, a, j = sp.pos_ned, sp.vel_ned, sp.acc_ned, sp.jerk_ned
        return ((p[0], v[0], a[0], j[0]), (p[1], v[1], a[1], j[1]), (p[2], v[2], a[2], j[2]))

    def _source(self, t: float, sp: TrajectorySetpoint) -> tuple[Vec4, Vec4, Vec4]:
        return self._circle_ref(t) if self._goal is not None else self._traj_ref(sp)

    def _reference(self, t: float, sp: TrajectorySetpoint) -> tuple[Vec4, Vec4, Vec4]:
        src = self._source(t, sp)
        out = []
        for axis in range(3):
            s, o = src[axis], self._offset[axis].eval(t)
            out.append((s[0] + o[0], s[1] + o[1], s[2] + o[2], s[3] + o[3]))
        return out[0], out[1], out[2]

    def _blend_to(self, t: float, old: tuple[Vec4, Vec4, Vec4], new: tuple[Vec4, Vec4, Vec4],
                  duration: float | None = None) -> float:
        """Offset from the new source back to the old reference, decaying to zero (C3). A NaN jerk in
        ``old`` means unknown (a start from the measured state): the offset's jerk then starts at 0."""
        diff = [(old[i][0] - new[i][0], old[i][1] - new[i][1], old[i][2] - new[i][2],
                 0.0 if math.isnan(old[i][3]) else old[i][3] - new[i][3]) for i in range(3)]
        if duration is None:
            duration = self._duration(math.sqrt(sum(d[0] * d[0] for d in diff)))
        for axis in range(3):
            self._offset[axis].start(t, diff[axis], 0.0, duration)  # type: ignore[arg-type]
        return duration

    @staticmethod
    def _valid_goal(goal: object) -> bool:
        if not isinstance(goal, CircleGoal):
            return False
        vals = (*goal.centre_ned, goal.radius_m, goal.rate_rad_s)
        return math.isfinite(sum(vals)) and goal.radius_m > 0.0

    def _start_circle(self, t: float, goal: CircleGoal, old: tuple[Vec4, Vec4, Vec4], yaw: float) -> None:
        cx, cy, cz = goal.centre_ned
        for seg, value in zip(self._centre, (cx, cy, cz), strict=True):
            seg.start(t, (value, 0.0, 0.0, 0.0), value, 0.0)
        self._radius.start(t, (goal.radius_m, 0.0, 0.0, 0.0), goal.radius_m, 0.0)
        self._goal = goal
        dx, dy = old[0][0] - cx, old[1][0] - cy
        off_centre = math.hypot(dx, dy)
        if goal.face_centre:
            # the front faces the centre at angle yaw - pi; the yaw then turns at about the goal's rate
            # (the natural spin, which guidance supplies; a measured rate is unsettled at a start from
            # rest), as Theta_d does, so the phase stays matched through the transition
            self._plan = RevolutionPlan(t, wrap_pi(yaw - math.pi), goal.rate_rad_s)
            duration = self._blend_to(t, old, self._circle_ref(t))
        else:  # the nearest point of the circle
            theta0 = math.atan2(dy, dx) if off_centre > MIN_CENTRE_DISTANCE_M else wrap_pi(yaw - math.pi)
            self._plan = RevolutionPlan(t, theta0, goal.rate_rad_s)
            duration = self._blend_to(t, old, self._circle_ref(t))
        self._next_plan = t + self.interval
        self._second_from = t + max(self.first_step_s, duration)
        self._int_e = 0.0

    def _change_circle(self, t: float, goal: CircleGoal) -> None:
        old = self._goal
        assert old is not None
        if goal.centre_ned != old.centre_ned:
            now = [seg.eval(t) for seg in self._centre]
            dist = math.sqrt(sum((now[i][0] - goal.centre_ned[i]) ** 2 for i in range(3)))
            duration = self._duration(dist)
            for i in range(3):
                self._centre[i].start(t, now[i], goal.centre_ned[i], duration)
        if goal.radius_m != old.radius_m:
            now_r = self._radius.eval(t)
            self._radius.start(t, now_r, goal.radius_m, self._duration(abs(now_r[0] - goal.radius_m)))
        self._goal = goal

    def _update_goal(self, t: float, sp: TrajectorySetpoint, state: VehicleState, rot: Mat3,
                     force: tuple[float, float, float], yaw: float, yaw_rate: float) -> None:
        goal = sp.circle
        if goal is not None and not self._valid_goal(goal):
            self.rejected_setpoints += 1
            goal = self._goal
        if not self._started:
            self._started = True
            if goal is not None:
                m, g = self.model.mass, self.model.g
                acc = mat_vec(rot, force)
                p, v = state.pos_ned, state.vel_ned
                # the jerk is not measured (and not in sigma): NaN lets the offset start without one
                old = tuple((p[i], v[i], acc[i] / m + (g if i == 2 else 0.0), math.nan) for i in range(3))
                self._start_circle(t, goal, old, yaw)  # type: ignore[arg-type]
            return
        if goal is None and self._goal is not None:
            old = self._reference(t, sp)
            self._goal = None
            self._blend_to(t, old, self._traj_ref(sp))
            self._second_from = math.inf
        elif goal is not None and self._goal is None:
            self._start_circle(t, goal, self._reference(t, sp), yaw)
        elif goal is not None and goal != self._goal:
            self._change_circle(t, goal)

    def _valid_setpoint(self, sp: TrajectorySetpoint) -> TrajectorySetpoint:
        """A non-finite trajectory is replaced by a hold of the last good position."""
        vals = (*sp.pos_ned, *sp.vel_ned, *sp.acc_ned, *sp.jerk_ned)
        if math.isfinite(sum(vals)):  # NaN and inf propagate through a sum
            self._last_traj = sp
            return sp
        self.rejected_setpoints += 1
        last = self._last_traj
        pos = last.pos_ned if last is not None else (0.0, 0.0, 0.0)
        zero = (0.0, 0.0, 0.0)
        return TrajectorySetpoint(pos, zero, zero, zero, zero, zero, zero, sp.circle)

    # --- 2nd step ------------------------------------------------------------------------------

    def _revolution_error(self, t: float, pos: tuple[float, float, float], vel: tuple[float, float, float],
                          yaw: float, yaw_rate: float) -> None:
        cx, cy = self._centre[0].eval(t), self._centre[1].eval(t)
        rx, ry = pos[0] - cx[0], pos[1] - cy[0]
        vx, vy = vel[0] - cx[1], vel[1] - cy[1]
        d2 = rx * rx + ry * ry
        if d2 < MIN_CENTRE_DISTANCE_M * MIN_CENTRE_DISTANCE_M:
            self.e, self.e_dot = 0.0, 0.0
            return
        theta = math.atan2(ry, rx)
        theta_dot = (rx * vy - ry * vx) / d2
        self.e = wrap_pi(yaw - (theta + math.pi))
        self.e_dot = yaw_rate - theta_dot

    def _plan_boundary(self, t: float, yaw_rate: float) -> None:
        goal = self._goal
        assert goal is not None
        if t - self._next_plan > 10.0 * self.interval:  # a long gap in time: resume at now
            self._next_plan = t
        while t >= self._next_plan - 1e-6:
            second = goal.face_centre and self._next_plan >= self._second_from - 1e-6
            if second:
                self.step = 2
                corr = self.kp * self.e + self.ki * self._int_e
                if abs(corr) > self.max_correction:
                    corr = math.copysign(self.max_correction, corr)
                    if self.ki > 0.0:  # hold the integral inside the clip
                        lim = max(self.max_correction - self.kp * abs(self.e), 0.0) / self.ki
                        self._int_e = max(-lim, min(lim, self._int_e))
                self.u_v = yaw_rate + corr
            else:
                self.step = 1
                self.u_v = goal.rate_rad_s
                self._int_e = 0.0
            self._plan.replan(t, self.u_v, self.interval)
            self._next_plan += self.interval

    # --- contract --------------------------------------------------------------------------------

    def update(self, t: float, state: VehicleState, setpoint: TrajectorySetpoint,
               disturbance: Disturbance) -> Wrench:
        model = self.model
        w = tuple(state.rotor_speed_rad_s) if len(state.rotor_speed_rad_s) == 3 else (0.0, 0.0, 0.0)
        raw = (t, *state.pos_ned, *state.vel_ned, *state.quat, *state.omega_frd, *w)
        if not math.isfinite(sum(raw)):  # NaN and inf propagate through a sum
            return self._fallback(w)
        qn = math.sqrt(sum(x * x for x in state.quat))
        if qn < 0.5:
            return self._fallback(w)
        q = (state.quat[0] / qn, state.quat[1] / qn, state.quat[2] / qn, state.quat[3] / qn)
        rot = quat_to_rotation(q)
        omega = state.omega_frd
        wv = (w[0], w[1], w[2])
        thrust = model.thrusts(wv)
        force = model.force_body(thrust)
        yaw = math.atan2(rot[1][0], rot[0][0])
        yaw_rate = rot[2][0] * omega[0] + rot[2][1] * omega[1] + rot[2][2] * omega[2]  # eq. (16)

        sp = self._valid_setpoint(setpoint)
        self._update_goal(t, sp, state, rot, force, yaw, yaw_rate)
        dt = 0.0 if self._t_prev is None else min(max(t - self._t_prev, 0.0), 0.1)
        self._t_prev = t
        if self._goal is not None:
            self._revolution_error(t, state.pos_ned, state.vel_ned, yaw, yaw_rate)
            if self.step == 2:
                self._int_e += self.e * dt
            self._plan_boundary(t, yaw_rate)
            self.theta_d_dot = self._plan.eval(t)[1]
        else:
            self.step = 1
            self.e = self.e_dot = 0.0
            self.theta_d_dot = 0.0
        ref = self._reference(t, sp)

        # sigma (eq. 32) and v = -K sigma
        m, g = model.mass, model.g
        acc = mat_vec(rot, force)
        p, v = state.pos_ned, state.vel_ned
        sigma = []
        for i in range(3):
            r = ref[i]
            sigma += [p[i] - r[0], v[i] - r[1], acc[i] / m + (g if i == 2 else 0.0) - r[2]]
        self.h = (sigma[0], sigma[3], sigma[6])
        self.reference = ref
        k0, k1, k2 = self.k_lq
        jerk = (ref[0][3] - sum(map(mul, k0, sigma)), ref[1][3] - sum(map(mul, k1, sigma)),
                ref[2][3] - sum(map(mul, k2, sigma)))
        self.jerk_cmd = jerk

        # exact inversion, with the rotor-speed guard
        w_dot = model.rotor_accel_for_jerk(rot, omega, wv, force, jerk, self.w_min)
        tg = self.guard_time
        guarded = []
        for i in range(3):
            lo = (self.w_min - wv[i]) / tg
            hi = (self.w_max - wv[i]) / tg
            guarded.append(min(max(w_dot[i], lo), hi))
        n0 = model.drift_moment(omega, wv, thrust)
        u = model.torques_for_rotor_accel(wv, n0, (guarded[0], guarded[1], guarded[2]))
        self.torques = u
        mom = model.moment_from_torques(thrust, u)
        return Wrench(force[0], force[1], force[2], mom[0], mom[1], mom[2])

    def _fallback(self, w: tuple[float, ...]) -> Wrench:
        """The torques that hold the hover rotor speed, as the moment they give at the speeds the
        allocator will see (the measured ones if finite, else 0)."""
        model = self.model
        wv = (w[0], w[1], w[2]) if len(w) == 3 and all(math.isfinite(x) for x in w) else (0.0, 0.0, 0.0)
        wh = self._hover_w
        u = (model.d_p * wh[0], model.d_p * wh[1], model.d_p * wh[2])
        thrust = model.thrusts(wv)
        force = model.force_body(thrust)
        mom = model.moment_from_torques(thrust, u)
        self.torques = u
        return Wrench(force[0], force[1], force[2], mom[0], mom[1], mom[2])


CONTROLLERS.register("discrete_output_zeroing")(DiscreteOutputZeroing)
