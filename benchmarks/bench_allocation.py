"""Our allocators against an optimiser on the same wrenches: speed ratio and wrench error, per airframe.

    python -m benchmarks.bench_allocation

For every airframe in airframes/, its allocator is built from the airframe file as autopilot/app.py
builds it, and a fixed-seed set of requested wrenches is drawn:

* feasible ones: the forward map of random admissible actuator setpoints (thrust or squared speed in
  [0.1, 1] of the maximum, every joint anywhere in its travel, torques within their limits), so an
  allocation that meets them exactly exists;
* infeasible ones: the same map of setpoints beyond the limits (thrust or squared speed in [0.8, 1.8]
  of the maximum, torques up to twice the limit), kept only when the optimiser below misses them by
  more than 0.05 m/s^2 (rad/s^2) in all: no allocation meets them.

Each wrench is allocated by our allocator (``allocate()``, after ``reset()``, so it starts cold, as the
optimiser does) and solved by scipy on the same problem; both are timed one call at a time, and their
wrench errors are compared in the allocator's own weighting: accelerations (forces / mass, moments /
the inertia about the axis), ``||S (achieved - requested)||``.

* tilt_tri_2dof (reversible_mapping_wpinv, 9 inputs): the wrench is linear in each arm's
  c = F (s(alpha) c(beta), s(beta), c(alpha) c(beta)) (eq. 24), and the actuator box (F in [0, F_max],
  both tilts within +-90 deg) maps onto the half ball |c| <= F_max, c_0 >= 0: the exact convex
  reformulation of the nonlinear actuator model, so SLSQP on it finds the global optimum (on the
  9 nonlinear box variables it can stop in a local one). Infeasible wrenches are solved as the
  allocator's prioritized problem (roll and pitch, then thrust, then yaw, then horizontal force:
  lexicographic, level by level, each level's squared error minimised with the levels above held at
  their optimum), not as one weighted sum: our error is compared with the optimum of the problem
  the allocator is asked to solve. Feasible ones need no priorities: one SLSQP on the whole error.
  Each SLSQP of the chain is local, and a level is cut by the bounds of the ones above: from its own
  start the chain can end a level short of that level's optimum (paper 001's sectors, 22-29 of the
  200 infeasible wrenches, printed). So the chain runs once more from our allocation's setting, and the
  lexicographically better of the two is the optimum compared with (``best_of_two_starts``); the
  optimiser's time is its chain from its own start.
* tilt_tri_1dof (tilt_inverse_map, 6 inputs): linear in rho = w^2 (sin alpha, cos alpha) per arm,
  each in its sector (w^2 <= w_max^2, alpha within the servo's travel); the same two optimisers.
  The servo rate limit (alpha moves at most rate * dt per tick from the previous tick's angle) ties
  consecutive ticks and is no part of a single allocation: it is lifted for the comparison.
* skew_tri_3in (rotor_torque, 3 inputs): the force is not an input (it follows the rotor speeds), so
  only the moment is compared; it is affine in the three torques, each within +-u_max, which is
  scipy's lsq_linear. The allocator clips each torque: the least-squares solution in the rotors'
  accelerations, which is what its controller asks for, not in the body's; it is compared with
  lsq_linear in both metrics, the body's (the wrench error, as for the other airframes) and the
  rotors' (the problem it solves). The slew limit (consecutive ticks) is not applied (no clock).

Targets (printed beside the numbers, never asserted): feasible wrenches >= 1000x faster than the
optimiser with the same wrench (error ~0); infeasible ones within 10 % of the optimiser's error
(median and 90th percentile of ours / optimum) at >= 100x its speed. Speed ratios are ratios of the
median times. tests/test_allocation_optimum.py checks the errors (not the times) on a few wrenches.
"""

from __future__ import annotations

import dataclasses
import math
import random
import statistics
import time
from collections.abc import Callable, Sequence

import numpy as np
from scipy.optimize import lsq_linear, minimize

import autopilot.stages  # noqa: F401  (fills the registries, as autopilot/app.py does)
from airframes import Airframe, available_airframes, load_airframe
from autopilot.allocation.effectiveness import effectiveness_matrix as two_joint_matrix
from autopilot.allocation.effectiveness import theta_map
from autopilot.allocation.prioritized import DEFAULT_LEVELS, acceleration_scale, priority_levels
from autopilot.allocation.single_tilt import effectiveness_matrix as one_joint_matrix
from autopilot.allocation.single_tilt import rho_of
from autopilot.registry import ALLOCATORS
from autopilot.types import ActuatorSetpoint, VehicleState, Wrench

SEED = 20240
N_FEASIBLE = 200
N_INFEASIBLE = 200
INFEASIBLE_MISS = 0.05  # m/s^2 (rad/s^2): an optimum missing by more than this is an infeasible request
SLSQP_OPTIONS = {"ftol": 1e-12, "maxiter": 300}
REPEATS = 3  # every time is the fastest of this many calls (ours cold each time), for both sides
SLACK = 1e-4  # a short level above is held at its optimal squared error (1 + SLACK): SLSQP needs the room

Vector = Sequence[float]


# --- the optimiser: SLSQP over the arms' convex sets -----------------------------------------------------


class ArmsProblem:
    """A wrench linear in normalised arm variables, wrench = A x, each arm's x_i in a convex set: the
    half ball (|x| <= r, x[2] >= 0: paper 000's arm) or the sector (|x| <= r, lo <= atan2(x0, x1) <= hi:
    paper 001's (rho_t, rho_v)). Rows in accelerations (S A), variables in units of the nominal limit."""

    def __init__(self, a: np.ndarray, unit: float, kinds: Sequence[str], radii: Sequence[float], scale: Vector,
                 sector: tuple[float, float] = (-math.pi / 2, math.pi / 2)) -> None:
        self.unit = unit
        self.kinds = list(kinds)
        self.k = [3 if kind == "half_ball" else 2 for kind in kinds]
        self.offsets = [int(x) for x in np.cumsum([0, *self.k])[:-1]]
        self.radii = [r / unit for r in radii]
        self.scale = np.asarray(scale, dtype=float)
        self.a = np.asarray(a, dtype=float) * unit  # physical wrench of the normalised variables
        self.an = self.scale[:, None] * self.a
        self.sector = sector
        self.x0 = np.concatenate([[0.0, 0.0, 0.5 * r] if kind == "half_ball" else [0.0, 0.5 * r]
                                  for kind, r in zip(self.kinds, self.radii, strict=True)])
        self.constraints = self._constraints()

    def _constraints(self) -> list[dict]:
        n = self.a.shape[1]
        cons: list[dict] = []
        lo, hi = self.sector
        for o, k, kind, r in zip(self.offsets, self.k, self.kinds, self.radii, strict=True):
            def ball(x: np.ndarray, o: int = o, k: int = k, r: float = r) -> float:
                return float(r * r - x[o:o + k] @ x[o:o + k])

            def ball_jac(x: np.ndarray, o: int = o, k: int = k) -> np.ndarray:
                j = np.zeros(n)
                j[o:o + k] = -2.0 * x[o:o + k]
                return j

            cons.append({"type": "ineq", "fun": ball, "jac": ball_jac})
            if kind == "half_ball":
                rows = [np.eye(n)[o + 2]]
            else:  # lo <= atan2(x0, x1) <= hi, hi - lo <= pi: two half planes (one when they coincide)
                rows = [np.zeros(n), np.zeros(n)]
                rows[0][o:o + 2] = (math.cos(lo), -math.sin(lo))
                rows[1][o:o + 2] = (-math.cos(hi), math.sin(hi))
                if np.allclose(rows[0], rows[1], atol=1e-9):
                    rows = rows[:1]
            for row in rows:
                cons.append({"type": "ineq", "fun": lambda x, row=row: float(row @ x), "jac": lambda x, row=row: row})
        return cons

    def project(self, x: np.ndarray) -> np.ndarray:
        """Nearest point of the sets, arm by arm (SLSQP ends within its tolerance of them, not in them)."""
        x = np.array(x, dtype=float)
        lo, hi = self.sector
        for o, k, kind, r in zip(self.offsets, self.k, self.kinds, self.radii, strict=True):
            v = x[o:o + k]
            if kind == "half_ball":
                v[2] = max(v[2], 0.0)
            else:
                ang = math.atan2(v[0], v[1])
                if not lo <= ang <= hi:
                    best = None
                    for b in (lo, hi):
                        d = np.array([math.sin(b), math.cos(b)])
                        p = max(float(d @ v), 0.0) * d
                        if best is None or np.linalg.norm(p - v) < np.linalg.norm(best - v):
                            best = p
                    v[:] = best
            nrm = float(np.linalg.norm(v))
            if nrm > r:
                v *= r / nrm
        return x

    @staticmethod
    def _satisfies(x: np.ndarray, cons: list[dict], size: float) -> bool:
        """Every constraint within SLSQP's tolerance (the sets', and the levels' above)."""
        for c in cons:
            v = np.atleast_1d(c["fun"](x))
            if (c["type"] == "eq" and np.max(np.abs(v)) > 1e-7 * size) or (
                    c["type"] == "ineq" and np.min(v) < -1e-9 * (1.0 + size * size)):
                return False
        return True

    def violation(self, x: np.ndarray) -> float:
        return max(0.0, -min(c["fun"](x) for c in self.constraints))

    def wrench(self, x: np.ndarray) -> np.ndarray:
        return self.a @ x

    def least_squares(self, u: Vector) -> np.ndarray:
        """min |S (A x - u)|^2 over the sets: one SLSQP (what a feasible request needs)."""
        un = self.scale * np.asarray(u, dtype=float)
        an = self.an

        res = minimize(lambda x: float(np.sum((an @ x - un) ** 2)), self.x0,
                       jac=lambda x: 2.0 * an.T @ (an @ x - un), constraints=self.constraints, method="SLSQP",
                       options=SLSQP_OPTIONS)
        return self.project(res.x)

    def prioritized(self, u: Vector, levels: Sequence[int], rows: Sequence[int] = range(6),
                    start: np.ndarray | None = None) -> np.ndarray:
        """The lexicographic least squares: level by level (0 first), the level's squared error minimised
        over the sets with every level above held at its optimum (met: its rows as equalities; short: its
        squared error at most its optimum x (1 + SLACK)). A run SLSQP ends in failure restarts once from
        where it ended; an answer that breaks a constraint is not taken (the level above's stays)."""
        un = self.scale * np.asarray(u, dtype=float)
        an = self.an
        cons = list(self.constraints)
        x = self.x0 if start is None else self.project(start)
        size = 1.0 + float(np.linalg.norm(un))
        for lev in sorted({levels[r] for r in rows}):
            sel = [r for r in rows if levels[r] == lev]
            a_l, u_l = an[sel], un[sel]

            def f(x: np.ndarray, a_l: np.ndarray = a_l, u_l: np.ndarray = u_l) -> float:
                return float(np.sum((a_l @ x - u_l) ** 2))

            def f_jac(x: np.ndarray, a_l: np.ndarray = a_l, u_l: np.ndarray = u_l) -> np.ndarray:
                return 2.0 * a_l.T @ (a_l @ x - u_l)

            res = minimize(f, x, jac=f_jac, constraints=cons, method="SLSQP", options=SLSQP_OPTIONS)
            cand = res.x
            if res.status != 0:  # a failed run (SLSQP's exit modes 4, 8) restarts once from where it ended
                again = minimize(f, cand, jac=f_jac, constraints=cons, method="SLSQP", options=SLSQP_OPTIONS)
                if self._satisfies(again.x, cons, size) and (not self._satisfies(cand, cons, size)
                                                            or f(again.x) <= f(cand)):
                    cand = again.x
            if self._satisfies(cand, cons, size) and f(cand) <= f(x):  # else the level above's answer stays
                x = cand
            best = f(x)
            if math.sqrt(best) <= 1e-7 * size:  # met: its rows become equalities (a regular constraint)
                cons.append({"type": "eq", "fun": lambda x, a_l=a_l, u_l=u_l: a_l @ x - u_l,
                             "jac": lambda x, a_l=a_l: a_l})
            else:
                cons.append({"type": "ineq", "fun": lambda x, f=f, best=best: best * (1.0 + SLACK) + 1e-12 - f(x),
                             "jac": lambda x, f_jac=f_jac: -f_jac(x)})
        return self.project(x)


# --- per airframe: how its wrenches are drawn and how ours and the optimiser's are obtained ---------------


class Case:
    """One airframe's comparison. ``rows``: the wrench axes compared; ``scale``: their weights."""

    name: str
    allocator_name: str
    rows: tuple[int, ...] = (0, 1, 2, 3, 4, 5)
    scale: tuple[float, ...]
    levels: tuple[int, ...] = DEFAULT_LEVELS
    note: str = ""

    def __init__(self, airframe: Airframe) -> None:
        """The allocator as autopilot/app.py builds it, and the acceleration weights of the comparison."""
        cfg = airframe.autopilot
        self.name = airframe.name
        self.allocator_name = str(cfg.allocator["name"])
        self.alloc = ALLOCATORS.create(cfg.allocator["name"], airframe, cfg.allocator)
        self.scale = acceleration_scale(airframe.vehicle.mass_kg, airframe.vehicle.inertia_kgm2)

    def feasible(self, rng: random.Random) -> tuple[float, ...]:
        raise NotImplementedError

    def beyond(self, rng: random.Random) -> tuple[float, ...]:
        raise NotImplementedError

    def ours(self, u: tuple[float, ...]) -> tuple[tuple[float, ...], int]:
        """(achieved wrench, ns) of one cold allocate()."""
        raise NotImplementedError

    def ours_warm(self, u: tuple[float, ...]) -> int:
        """ns of a second allocate() of the same wrench (the next tick of a held, saturated request)."""
        raise NotImplementedError

    def optimum(self, u: tuple[float, ...], prioritized: bool) -> tuple[tuple[float, ...], int]:
        raise NotImplementedError

    def best_of_two_starts(self, u: tuple[float, ...], best: tuple[float, ...]) -> tuple[float, ...]:
        """The optimiser's prioritized chain once more, started from our allocation's setting, and the
        lexicographically better of its answer and ``best`` (its chain from its own start): each SLSQP
        is local on a level whose set is cut by the levels above, and on paper 001's sectors the chain
        from the centre can end a level short of its optimum (6 of the 200 infeasible wrenches, where
        ours was up to 2.9x its error and SLSQP from ours ends where ours does). Untimed: the speed
        ratio is of the chain from its own start. Where one start is the optimum, this is ``best``."""
        return best

    def error(self, u: Vector, achieved: Vector) -> float:
        return math.sqrt(sum(((achieved[a] - u[a]) * self.scale[a]) ** 2 for a in self.rows))

    def level_errors(self, u: Vector, achieved: Vector) -> list[float]:
        return [math.sqrt(sum(((achieved[a] - u[a]) * self.scale[a]) ** 2 for a in self.rows if self.levels[a] == lev))
                for lev in sorted({self.levels[a] for a in self.rows})]


def _timed(fn: Callable[[], object], before: Callable[[], object] | None = None) -> tuple[object, int]:
    """fn's result and its fastest of REPEATS calls (``before`` runs untimed before each: a reset)."""
    best = None
    out: object = None
    for _ in range(REPEATS):
        if before is not None:
            before()
        t0 = time.perf_counter_ns()
        out = fn()
        ns = time.perf_counter_ns() - t0
        best = ns if best is None else min(best, ns)
    return out, best  # type: ignore[return-value]


class _TiltCase(Case):
    problem: ArmsProblem

    def __init__(self, airframe: Airframe) -> None:
        super().__init__(airframe)
        cfg = airframe.autopilot
        self.levels = priority_levels(cfg.allocator)
        self.servo = airframe.servo
        self.n = len(airframe.rotors)

    def ours(self, u: tuple[float, ...]) -> tuple[tuple[float, ...], int]:
        w = Wrench(*u)
        res, ns = _timed(lambda: self.alloc.allocate(w), self.alloc.reset)
        return tuple(res.achieved), ns  # type: ignore[attr-defined]

    def ours_warm(self, u: tuple[float, ...]) -> int:
        w = Wrench(*u)
        self.alloc.reset()
        self.alloc.allocate(w)
        return _timed(lambda: self.alloc.allocate(w))[1]

    def optimum(self, u: tuple[float, ...], prioritized: bool) -> tuple[tuple[float, ...], int]:
        p = self.problem
        x, ns = _timed(lambda: p.prioritized(u, self.levels) if prioritized else p.least_squares(u))
        return tuple(float(v) for v in p.wrench(x)), ns  # type: ignore[arg-type]

    def best_of_two_starts(self, u: tuple[float, ...], best: tuple[float, ...]) -> tuple[float, ...]:
        self.alloc.reset()
        x = self.variables(self.alloc.allocate(Wrench(*u)).setpoint)
        other = tuple(float(v) for v in self.problem.wrench(self.problem.prioritized(u, self.levels, start=x)))
        size = 1.0 + math.sqrt(sum((u[a] * self.scale[a]) ** 2 for a in self.rows))
        better = lexicographically_worse(self.level_errors(u, best), self.level_errors(u, other), size, 0.0)
        return other if better else best

    def variables(self, setpoint: ActuatorSetpoint) -> np.ndarray:
        """The optimiser's variables (normalised) of an actuator setting."""
        raise NotImplementedError

    def _tilt(self, rng: random.Random) -> float:
        return rng.uniform(self.servo.min_rad, self.servo.max_rad)  # type: ignore[union-attr]


class TwoJointCase(_TiltCase):
    """Paper 000's arms: thrust and two tilts, c = Theta(tau) in a half ball (module text)."""

    def __init__(self, airframe: Airframe) -> None:
        super().__init__(airframe)
        self.f_max = airframe.max_pair_thrust_N
        self.b = two_joint_matrix(airframe)
        self.problem = ArmsProblem(self.b, self.f_max, ["half_ball"] * self.n, [self.f_max] * self.n, self.scale)

    def variables(self, setpoint: ActuatorSetpoint) -> np.ndarray:
        return np.array(theta_map(setpoint.thrust, setpoint.tilts)) / self.f_max

    def _wrench_of(self, thrust: list[float], rng: random.Random) -> tuple[float, ...]:
        tilts = tuple((self._tilt(rng), self._tilt(rng)) for _ in thrust)
        return tuple(float(x) for x in self.b @ np.array(theta_map(tuple(thrust), tilts)))

    def feasible(self, rng: random.Random) -> tuple[float, ...]:
        return self._wrench_of([rng.uniform(0.1, 1.0) * self.f_max for _ in range(self.n)], rng)

    def beyond(self, rng: random.Random) -> tuple[float, ...]:
        return self._wrench_of([rng.uniform(0.8, 1.8) * self.f_max for _ in range(self.n)], rng)


class OneJointCase(_TiltCase):
    """Paper 001's arms: rho = w^2 (sin alpha, cos alpha) in a sector of the servo's travel."""

    def __init__(self, airframe: Airframe) -> None:
        # the servo rate limit ties consecutive ticks: lifted, so that one allocate() is one allocation
        assert airframe.servo is not None
        servo = dataclasses.replace(airframe.servo, rate_limit_rad_s=math.inf)
        super().__init__(dataclasses.replace(airframe, servo=servo))
        self.w_max = airframe.motor.max_speed_rad_s
        self.k_f = airframe.motor.thrust_coefficient
        self.n_props = [len(rotor.propellers) for rotor in airframe.rotors]
        self.e = one_joint_matrix(airframe)
        n = self.n
        order = [k for i in range(n) for k in (i, n + i)]  # (rho_t, rho_v) of each arm in turn
        self.problem = ArmsProblem(self.e[:, order], self.w_max ** 2, ["sector"] * n, [self.w_max ** 2] * n,
                                   self.scale, (servo.min_rad, servo.max_rad))

    def variables(self, setpoint: ActuatorSetpoint) -> np.ndarray:
        per_w2 = [n * self.k_f for n in self.n_props]  # thrust per w^2 of each arm (healthy: no efficiency)
        out = []
        for f, (alpha,), k in zip(setpoint.thrust, setpoint.tilts, per_w2, strict=True):
            out += [f / k * math.sin(alpha), f / k * math.cos(alpha)]
        return np.array(out) / self.w_max ** 2

    def _wrench_of(self, w2: list[float], rng: random.Random) -> tuple[float, ...]:
        rho = rho_of(tuple(math.sqrt(x) for x in w2), tuple(self._tilt(rng) for _ in w2))
        return tuple(float(x) for x in self.e @ np.array(rho))

    def feasible(self, rng: random.Random) -> tuple[float, ...]:
        return self._wrench_of([rng.uniform(0.1, 1.0) * self.w_max ** 2 for _ in range(self.n)], rng)

    def beyond(self, rng: random.Random) -> tuple[float, ...]:
        return self._wrench_of([rng.uniform(0.8, 1.8) * self.w_max ** 2 for _ in range(self.n)], rng)


class TorqueCase(Case):
    """Paper 002's rotors: the moment is affine in the torques u, each within +-u_max (module text)."""

    rows = (3, 4, 5)

    def __init__(self, airframe: Airframe) -> None:
        super().__init__(airframe)
        self.levels = (0,) * 6
        model = self.alloc.model
        self.u_max = float(airframe.motor.max_torque_nm)
        speed = model.hover_rotor_speed()
        self.state = VehicleState(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                                  (0.0, 0.0, 0.0), False, (speed, speed, speed))
        self.thrust = model.thrusts(self.state.rotor_speed_rad_s)
        self.force = model.force_body(self.thrust)
        self.m0 = np.array(model.moment_from_torques(self.thrust, (0.0, 0.0, 0.0)))
        self.d = np.array(model.d, dtype=float).T  # D = [d_1 d_2 d_3]: the body feels -D u
        self.s = np.diag(self.scale[3:])
        self.m_u = np.array(model.m_u)
        self.note = ("force not an input (it follows the rotor speeds): moments compared; the allocator's "
                     "least squares is in the rotors' accelerations, not the body's")

    def _request(self, torques: list[float]) -> tuple[float, ...]:
        m = self.m0 - self.d @ np.array(torques)
        return (*self.force, *(float(x) for x in m))

    def feasible(self, rng: random.Random) -> tuple[float, ...]:
        return self._request([rng.uniform(-1.0, 1.0) * self.u_max for _ in range(3)])

    def beyond(self, rng: random.Random) -> tuple[float, ...]:
        return self._request([rng.uniform(-2.0, 2.0) * self.u_max for _ in range(3)])

    def ours(self, u: tuple[float, ...]) -> tuple[tuple[float, ...], int]:
        w = Wrench(*u)
        res, ns = _timed(lambda: self.alloc.allocate(w, self.state), self.alloc.reset)
        return tuple(res.achieved), ns  # type: ignore[attr-defined]

    def ours_warm(self, u: tuple[float, ...]) -> int:
        w = Wrench(*u)

        def again() -> None:  # the slew limit (a clock) would tie the two calls: a reset keeps it off
            self.alloc.reset()
            self.alloc.allocate(w, self.state)
            self.alloc.reset()

        return _timed(lambda: self.alloc.allocate(w, self.state), again)[1]

    def _wanted(self, u: tuple[float, ...]) -> np.ndarray:
        return np.linalg.solve(self.d, self.m0 - np.array(u[3:]))  # the torques that would meet it

    def optimum(self, u: tuple[float, ...], prioritized: bool, metric: str = "body") -> tuple[tuple[float, ...], int]:
        """lsq_linear over the torque box: the body's angular accelerations S D (u - u_wanted), or the
        rotors' M_u (u - u_wanted)."""
        wanted = self._wanted(u)
        m = self.s @ self.d if metric == "body" else self.m_u
        lim = np.full(3, self.u_max)
        res, ns = _timed(lambda: lsq_linear(m, m @ wanted, bounds=(-lim, lim)))
        torques = res.x  # type: ignore[attr-defined]
        return self._request(list(torques)), ns

    def rotor_error(self, u: tuple[float, ...], achieved: Vector) -> float:
        """The error in the rotors' accelerations, |M_u (u_achieved - u_wanted)|."""
        got = self._wanted(tuple(achieved))
        return float(np.linalg.norm(self.m_u @ (got - self._wanted(u))))


CASES: dict[str, Callable[[Airframe], Case]] = {
    "reversible_mapping_wpinv": TwoJointCase,
    "tilt_inverse_map": OneJointCase,
    "rotor_torque": TorqueCase,
}


# --- measurement -----------------------------------------------------------------------------------------


def _median(xs: list[float]) -> float:
    return statistics.median(xs) if xs else math.nan


def _p90(xs: list[float]) -> float:
    return sorted(xs)[min(len(xs) - 1, int(0.9 * len(xs)))] if xs else math.nan


def lexicographically_worse(mine: list[float], best: list[float], size: float, tol: float = 0.1) -> bool:
    """Worse than the optimum on the first level where the two differ: worse by more than tol of the
    optimum's error there (+ 1e-3 of the request's size), or better by more than 1 % of it (+ the same),
    which decides the other way (what the levels below get is the price of it)."""
    for m, b in zip(mine, best, strict=True):
        if m > b * (1.0 + tol) + 1e-3 * size:
            return True
        if m < b * 0.99 - 1e-3 * size:
            return False
    return False


def measure_case(case: Case, n_feasible: int = N_FEASIBLE, n_infeasible: int = N_INFEASIBLE,
                 seed: int = SEED) -> dict[str, float]:
    rng = random.Random(seed)
    out: dict[str, float] = {}
    t_ours, t_opt, e_ours, e_opt = [], [], [], []
    for _ in range(n_feasible):
        u = case.feasible(rng)
        ach, ns = case.ours(u)
        best, ns_opt = case.optimum(u, prioritized=False)
        t_ours.append(ns / 1e3)
        t_opt.append(ns_opt / 1e3)
        e_ours.append(case.error(u, ach))
        e_opt.append(case.error(u, best))
    out.update(feasible_n=n_feasible, feasible_ours_us=_median(t_ours), feasible_opt_us=_median(t_opt),
               feasible_speed_ratio=_median(t_opt) / _median(t_ours), feasible_max_error=max(e_ours),
               feasible_opt_max_error=max(e_opt))

    t_ours, t_opt, t_warm = [], [], []
    ratios: list[float] = []
    worse = 0
    rotor_ratios: list[float] = []
    tries = 0
    restarted = 0  # the optimiser's chain from our setting better than from its own start
    while len(ratios) < n_infeasible and tries < 20 * n_infeasible:
        tries += 1
        u = case.beyond(rng)
        best, ns_opt = case.optimum(u, prioritized=True)
        e_best = case.error(u, best)
        if e_best <= INFEASIBLE_MISS:
            continue  # the optimiser meets it: not an infeasible request
        ach, ns = case.ours(u)
        own = best
        best = case.best_of_two_starts(u, best)
        restarted += best != own
        e_best = case.error(u, best)
        t_ours.append(ns / 1e3)
        t_opt.append(ns_opt / 1e3)
        t_warm.append(case.ours_warm(u) / 1e3)
        ratios.append(case.error(u, ach) / e_best)
        size = 1.0 + math.sqrt(sum((u[a] * case.scale[a]) ** 2 for a in case.rows))
        worse += lexicographically_worse(case.level_errors(u, ach), case.level_errors(u, best), size)
        if isinstance(case, TorqueCase):
            rotor_best, _ = case.optimum(u, prioritized=True, metric="rotor")
            rotor_ratios.append(case.rotor_error(u, ach) / max(case.rotor_error(u, rotor_best), 1e-12))
    out.update(infeasible_n=len(ratios), infeasible_ours_us=_median(t_ours), infeasible_warm_us=_median(t_warm),
               infeasible_opt_us=_median(t_opt), infeasible_speed_ratio=_median(t_opt) / _median(t_ours),
               error_ratio_median=_median(ratios), error_ratio_p90=_p90(ratios),
               error_ratio_max=max(ratios) if ratios else math.nan, lexicographically_worse=worse,
               optimum_from_ours=restarted)
    if rotor_ratios:
        out.update(rotor_error_ratio_median=_median(rotor_ratios), rotor_error_ratio_p90=_p90(rotor_ratios),
                   rotor_error_ratio_max=max(rotor_ratios))
    return out


def measure(n_feasible: int = N_FEASIBLE, n_infeasible: int = N_INFEASIBLE) -> dict[str, dict[str, float]]:
    results: dict[str, dict[str, float]] = {}
    for name in available_airframes():
        af = load_airframe(name)
        kind = str(af.autopilot.allocator["name"])
        make = CASES.get(kind)
        if make is None:
            results[name] = {"comparable": 0.0}
            continue
        results[name] = {"comparable": 1.0, **measure_case(make(af), n_feasible, n_infeasible)}
    return results


def main() -> None:
    print(f"allocation against scipy (SLSQP / lsq_linear) on the same wrenches, seed {SEED}; "
          "times are medians of one call each (ours cold, after reset())")
    for name, r in measure().items():
        af = load_airframe(name)
        kind = af.autopilot.allocator["name"]
        if not r.get("comparable"):
            print(f"  {name} ({kind}): no comparison: no optimiser model of this allocator's problem in the benchmark")
            continue
        opt = "lsq_linear" if kind == "rotor_torque" else "SLSQP"
        head = f"  {name} ({kind}, vs {opt})"
        if kind == "rotor_torque":
            head += ": force not an input (it follows the rotor speeds), moments only"
        print(head)
        print(f"    feasible   ({r['feasible_n']:.0f}): ours {r['feasible_ours_us']:.1f} us, optimiser "
              f"{r['feasible_opt_us']:.0f} us, {r['feasible_speed_ratio']:.0f}x faster   [target: >= 1000x]; "
              f"max wrench error ours {r['feasible_max_error']:.1e}, optimiser {r['feasible_opt_max_error']:.1e} "
              f"(m/s^2, rad/s^2)   [target: ~0, same wrench]")
        print(f"    infeasible ({r['infeasible_n']:.0f}): ours {r['infeasible_ours_us']:.1f} us "
              f"(next tick, warm: {r['infeasible_warm_us']:.1f} us), optimiser {r['infeasible_opt_us']:.0f} us, "
              f"{r['infeasible_speed_ratio']:.0f}x faster   [target: >= 100x]")
        print(f"      wrench error ours / optimiser: median {r['error_ratio_median']:.3f}, p90 "
              f"{r['error_ratio_p90']:.3f}, max {r['error_ratio_max']:.3f}   [target: <= 1.10]; "
              f"lexicographically worse (10 %): {r['lexicographically_worse']:.0f}; the optimiser's chain "
              f"better from our setting than from its own start: {r['optimum_from_ours']:.0f}")
        if "rotor_error_ratio_median" in r:
            print(f"      in the rotors' accelerations (the allocator's own least squares): median "
                  f"{r['rotor_error_ratio_median']:.3f}, p90 {r['rotor_error_ratio_p90']:.3f}, max "
                  f"{r['rotor_error_ratio_max']:.3f}   [target: <= 1.10]")


if __name__ == "__main__":
    main()
