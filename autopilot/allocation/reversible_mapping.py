"""Allocation by reversible mapping + weighted pseudo-inverse (paper 000, eqs. 24-31), health-aware.

1. C0 = W^-1 B^T (B W^-1 B^T)^-1 U        (eq. 30 with c = 0; B = K/2, ERRATA)
2. If every arm's c = (c_alpha, c_beta, c_0) lies in its feasible set
   S_i = { |c| <= F_max, c_0 >= 0 }  (F in [0, F_max], alpha, beta in [-90, 90] deg),
   tau = Theta^-1(C0): exact, U achieved.
3. Otherwise search the 3-dimensional null space of B (C = C0 + N z keeps B C = U exactly)
   by alternating projections onto a slightly shrunk S (so a strictly feasible point is
   reached in finitely many steps when U is feasible with some margin) — this is the
   "redistribution" the paper leaves to future work.
4. If no feasible point was found, the request is (taken as) infeasible: the prioritized bounded
   least squares of prioritized.py (roll and pitch before vertical thrust before yaw before
   horizontal force, errors in accelerations) decides what is given up; the achieved wrench and the
   axes given up are reported. An answer within 1e-3 m/s^2 of the request is polished to exact (a
   minimum-norm correction, then a few null-space steps). While the allocation stays saturated the
   search of step 3 gets 8 steps, not ``max_iterations``: it would mostly run to its stall again.
   With every arm live and free (paper 000's own structure, weak motors included) the problem splits
   into Z, L, M over the c_0 components and X, Y, N over the tilt components (DecoupledPrioritized):
   that split solve runs before step 3 and, for a request it finds cannot be met, is the answer
   (the exact prioritized optimum, ~10x faster than steps 3-4; benchmarks/bench_allocation.py);
   what it may meet goes through steps 3-4 as above, step 4 being the split solve with a tie-break.
The angles of a zero thrust vector are undefined, so an arm below ``low_thrust_N`` counts as
infeasible too: the null-space search first tries to lift it (on this airframe "every arm
pushes outward" is a null-space direction, so it usually can); only if that fails does the
arm keep its last tilts, and the result is reported as not exact.

Actuator health (``set_health``, from autopilot/health/, once per tick):
* a weak motor (efficiency e): its arm's set shrinks to |c| <= e F_max (the thrust it can deliver), and
  the thrust commanded is the one wanted divided by e, so that the thrust delivered is the one wanted;
* a dead motor (e = 0): the arm leaves the allocation (its tilts hold);
* a stuck first joint (alpha): alpha is a fixed parameter; c = v_beta e_beta + v_u (sin a e_alpha +
  cos a d0) spans a plane, v in the sector of the second joint's travel (a half disk for +-90 deg);
* a stuck second joint (beta), alone or with alpha: the arm's thrust direction is fixed, at the
  stuck angle and (beta alone) the alpha it was commanded when the fault was found, which is then
  held: c = F d, F in [0, e F_max]. (With alpha free the directions form a cone, not a convex set;
  giving up alpha keeps the problem convex.)
Each structure (which motors dead, which joints stuck) gets its own matrices, built with numpy when
it changes: the arms' effectiveness A = B P (P: each arm's basis in C), the lexicographic inverse T
(the weighted pseudo-inverse when A has full row rank), A's null space for step 3, the prioritized
solver for step 4. Steps 1-4 run on A. ``set_health`` answers whether the level hover wrench
(Z = -m g) can still be produced (Assessment): the health monitor's ``uncontrollable``.
Never returns NaN: non-finite requests yield zero wrench.
All per-step math is plain floats; numpy is used only at construction and when the health changes.
"""

from __future__ import annotations

import math
from operator import mul

import numpy as np

from airframes import Airframe
from autopilot.allocation.arm_sets import HALF_BALL, INTERVAL, SECTOR, ArmSet, contains, project
from autopilot.allocation.common import finite_request, rows6, rows9, rows_times, rows_times9
from autopilot.allocation.decoupled_prioritized import SHORT_STATE, DecoupledPrioritized, _Arm
from autopilot.allocation.effectiveness import effectiveness_matrix, theta_inverse
from autopilot.allocation.health_report import HealthAware, axes_not_achieved
from autopilot.allocation.prioritized import (
    PrioritizedLeastSquares,
    acceleration_scale,
    lexicographic_inverse,
    priority_levels,
)
from autopilot.health.types import CONTROLLABLE, ActuatorHealth, nominal_health
from autopilot.registry import ALLOCATORS
from autopilot.types import ActuatorSetpoint, AllocationResult, Wrench

SHRINK = 0.995  # feasible-set margin used while searching the null space
C0_MARGIN_N = 0.02  # keep c_0 this far above 0 while searching
SAT_TOL = 1e-6
STALL_N = 1e-6  # null-space step (N) below which the search has stalled
SATURATED_SEARCH = 8  # null-space steps while the previous allocation was saturated


class _Plan:
    """The matrices of one structure (every arm live and free: paper 000's own allocation)."""

    def __init__(self, arms: list[_Arm], a: np.ndarray, t: np.ndarray, solver: PrioritizedLeastSquares,
                 decoupled: DecoupledPrioritized | None = None, nominal: bool = False) -> None:
        self.arms = arms
        self.n_v = a.shape[1]
        self.t_rows = rows6(t)
        _, sv, vt = np.linalg.svd(a)
        rank = int(np.sum(sv > 1e-9 * (sv[0] if sv.size else 1.0)))
        null = vt[rank:].T  # orthonormal basis of ker A, (n_v x n_v - rank)
        self.null_dim = null.shape[1]
        self.null_rows = [tuple(float(x) for x in row) for row in null]
        self.null_cols = [tuple(float(x) for x in col) for col in null.T]
        self.solver = solver
        self.decoupled = decoupled  # step 4 where the structure splits (DecoupledPrioritized), else None
        # the nominal structure (weak motors included): every arm live with both joints free, v = the arms' C in
        # order, which allocate() writes its outputs out for
        self.free_arms = nominal


class ReversibleMappingAllocator(HealthAware):
    def __init__(self, airframe: Airframe, config: dict[str, object]) -> None:
        n_arms = len(airframe.rotors)
        if airframe.servo is None:
            raise ValueError("reversible_mapping_wpinv: the airframe has no servos")
        self.airframe = airframe
        self.n_arms = n_arms
        self.f_max = self.full_limit = airframe.max_pair_thrust_N  # set_health scales it per arm
        self.tilt_min = airframe.servo.min_rad
        self.tilt_max = airframe.servo.max_rad
        weights = config.get("weights", [1.0] * 3 * n_arms)
        if not isinstance(weights, list | tuple) or len(weights) != 3 * n_arms:
            raise ValueError(f"autopilot.allocator.weights: expected {3 * n_arms} numbers")
        w = np.array([float(x) for x in weights])
        if not np.all(w > 0):
            raise ValueError("autopilot.allocator.weights: every weight must be > 0")
        self.weights = w
        self.low_thrust = float(config.get("low_thrust_N", 0.05))  # type: ignore[arg-type]
        self.max_iterations = int(config.get("max_iterations", 40))  # type: ignore[call-overload]
        self.levels = priority_levels(config)
        self.row_scale = acceleration_scale(airframe.vehicle.mass_kg, airframe.vehicle.inertia_kgm2)
        b = effectiveness_matrix(airframe)
        winv = np.diag(1.0 / w)
        pinv = winv @ b.T @ np.linalg.inv(b @ winv @ b.T)
        self.B = b
        self.pinv = pinv
        self._b_rows = [tuple(float(x) for x in row) for row in b]
        self._b_rows9 = rows9(b) if b.shape[1] == 9 else None  # three arms (every tri-rotor): the typed product
        self._last_tilts: list[tuple[float, float]] = [(0.0, 0.0)] * n_arms
        # output channel bookkeeping for the saturation mask
        self._motor_bit = [0] * n_arms
        self._tilt_bits = [[0, 0] for _ in range(n_arms)]
        for o in airframe.outputs:
            if o.kind == "motor":
                self._motor_bit[o.rotor] = 1 << o.channel
            else:
                j = [jt.name for jt in airframe.rotors[o.rotor].tilt_joints].index(o.kind)
                self._tilt_bits[o.rotor][j] = 1 << o.channel
        self.health = nominal_health(tuple(2 for _ in range(n_arms)))
        self._plan = self._build_plan(self.health)
        self._radius = [self.f_max] * n_arms
        self._duals: list[list[float]] | None = None
        self._saturated = False  # the last allocation was not exact
        self.decoupled_failures = 0  # split solves given up for the general path (ArithmeticError)
        self.assessment = CONTROLLABLE
        self.axes_given_up = 0  # of the last allocation: bit a (x y z l m n) = axis a not achieved

    def reset(self) -> None:
        self._last_tilts = [(0.0, 0.0)] * self.n_arms
        self._duals = None
        self._saturated = False
        self.axes_given_up = 0

    # --- health -------------------------------------------------------------------------------

    def _build_plan(self, health: ActuatorHealth) -> _Plan:
        arms: list[_Arm] = []
        blocks = []
        metric_blocks = []
        offset = 0
        for i in range(self.n_arms):
            if health.dead(i):
                continue
            a_s, b_s = health.stuck_angle[i][0], health.stuck_angle[i][1]
            fixed: tuple[float, float] | None = None
            alpha = math.nan
            if math.isnan(a_s) and math.isnan(b_s):
                arm_set = ArmSet(HALF_BALL)
                basis: tuple[tuple[float, float, float], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
            elif math.isnan(b_s):  # alpha stuck: the plane of the second joint's directions
                alpha = a_s
                arm_set = ArmSet(SECTOR, self.tilt_min, self.tilt_max)
                basis = ((0.0, 1.0, 0.0), (math.sin(a_s), 0.0, math.cos(a_s)))
            else:  # beta stuck (alpha too, or held where it was): a fixed direction
                al = a_s if math.isfinite(a_s) else self._last_tilts[i][0]
                fixed = (al, b_s)
                arm_set = ArmSet(INTERVAL)
                basis = ((math.sin(al) * math.cos(b_s), math.sin(b_s), math.cos(al) * math.cos(b_s)),)
            p = np.array(basis).T  # 3 x k
            blocks.append(self.B[:, 3 * i:3 * i + 3] @ p)
            metric_blocks.append(p.T @ np.diag(self.weights[3 * i:3 * i + 3]) @ p)
            arms.append(_Arm(i, arm_set, basis, offset, fixed, alpha))
            offset += arm_set.k
        if not arms:
            a = np.zeros((6, 0))
            return _Plan(arms, a, np.zeros((0, 6)), PrioritizedLeastSquares([], [], [], self.row_scale, self.levels))
        a = np.hstack(blocks)
        nominal = health.structure() == nominal_health((2,) * self.n_arms).structure()
        if nominal:
            t = self.pinv  # eq. (30): the paper's own solution
        else:
            metric = np.zeros((offset, offset))
            for arm, mb in zip(arms, metric_blocks, strict=True):
                metric[arm.offset:arm.offset + arm.set.k, arm.offset:arm.offset + arm.set.k] = mb
            t = lexicographic_inverse(a, self.levels, self.row_scale, metric)
        solver = PrioritizedLeastSquares(blocks, [arm.set for arm in arms], [self.f_max] * len(arms),
                                         self.row_scale, self.levels)
        decoupled = DecoupledPrioritized.build(a, arms, self.n_arms, self.f_max, self.row_scale, self.levels)
        return _Plan(arms, a, t, solver, decoupled, nominal)

    def _balance_achieved(self, wrench: tuple[float, ...]) -> list[float]:
        v, _, _, _ = self._solve(wrench, None)
        return list(self._wrench_of(v))

    # --- pieces ------------------------------------------------------------------------

    @staticmethod
    def _project_arm(
        ca: float, cb: float, c0: float, radius: float, c0_min: float, r_min: float = 0.0
    ) -> tuple[float, float, float]:
        """Projection onto the half ball { |c| <= radius, c_0 >= c0_min }, then out of the small
        ball |c| < r_min (non-convex: a nearest point with c_0 kept, not a convex projection)."""
        ca, cb, c0 = ReversibleMappingAllocator._project_half_ball(ca, cb, c0, radius, c0_min)
        if r_min > 0.0:
            n2 = ca * ca + cb * cb + c0 * c0
            if n2 < r_min * r_min:
                # lift along the tilt (c_alpha, c_beta) plane only: c_0 is fixed by Z, L, M on this
                # geometry, while the null space of B moves the tilt components freely
                h_need = math.sqrt(r_min * r_min - c0 * c0)
                hn = math.hypot(ca, cb)
                if hn <= 1e-9 * r_min:  # no direction to lift along (a denormal one overflowed h_need / hn)
                    return h_need, 0.0, c0
                k = h_need / hn
                return ca * k, cb * k, c0
        return ca, cb, c0

    @staticmethod
    def _project_half_ball(
        ca: float, cb: float, c0: float, radius: float, c0_min: float
    ) -> tuple[float, float, float]:
        """Euclidean projection onto the half ball { |c| <= radius, c_0 >= c0_min }."""
        if c0 >= c0_min:
            n2 = ca * ca + cb * cb + c0 * c0
            if n2 <= radius * radius:
                return ca, cb, c0
            k = radius / math.sqrt(n2)
            if c0 * k >= c0_min:  # the nearest point of the sphere lies on the cap
                return ca * k, cb * k, c0 * k
        # otherwise the nearest point lies on the flat face c_0 = c0_min (its rim included)
        h_max = math.sqrt(max(radius * radius - c0_min * c0_min, 0.0))
        hn = math.hypot(ca, cb)
        if hn > h_max:
            s = h_max / hn
            ca, cb = ca * s, cb * s
        return ca, cb, c0_min

    def _feasible(self, v: list[float], r_min: float) -> bool:
        rmin2 = r_min * r_min
        radius = self._radius
        if self._plan.free_arms:  # every arm a HALF_BALL at offset 3 i (written out: no NamedTuple per arm)
            for i in range(self.n_arms):
                ca, cb, c0 = v[3 * i], v[3 * i + 1], v[3 * i + 2]
                n2 = ca * ca + cb * cb + c0 * c0
                r = radius[i]
                if not (c0 >= 0.0 and rmin2 <= n2 <= r * r):  # (NaN fails too)
                    return False
            return True
        for arm in self._plan.arms:
            o = arm.offset
            if arm.set.kind == HALF_BALL:
                ca, cb, c0 = v[o], v[o + 1], v[o + 2]
                n2 = ca * ca + cb * cb + c0 * c0
                r = radius[arm.rotor]
                if not (c0 >= 0.0 and rmin2 <= n2 <= r * r):  # (NaN fails too)
                    return False
            elif not contains(arm.set, radius[arm.rotor], v[o:o + arm.set.k]):
                return False
        return True

    def _null_space_search(self, v0: list[float], r_min: float, max_iterations: int,
                           start: list[float] | None = None) -> tuple[list[float], int, bool]:
        """Alternating projections from v0 (or from ``start``, where an earlier search of v0 stopped)."""
        plan = self._plan
        nr = plan.null_rows
        ncols = plan.null_cols
        radius = self._radius
        v = v0 if start is None else start
        z_prev: list[float] | None = None
        for it in range(1, max_iterations + 1):
            p: list[float] = []
            for arm in plan.arms:
                o, r = arm.offset, radius[arm.rotor] * SHRINK
                if arm.set.kind == HALF_BALL:
                    p.extend(self._project_arm(v[o], v[o + 1], v[o + 2], r, C0_MARGIN_N,
                                               2.0 * r_min))  # aim well above the bound: the affine step pulls back
                else:
                    p.extend(project(arm.set, r, v[o:o + arm.set.k]))
            diff = [pi - ci for pi, ci in zip(p, v0, strict=True)]
            z = [sum(map(mul, col, diff)) for col in ncols]
            v = [c0 + sum(map(mul, row, z)) for c0, row in zip(v0, nr, strict=True)]
            if self._feasible(v, r_min):
                return v, it, True
            # stalled: alternating projections have settled on the closest points of two sets
            # that do not meet (an infeasible request); more iterations would change nothing
            if z_prev is not None and max(abs(a - b) for a, b in zip(z, z_prev, strict=True)) < STALL_N:
                return v, it, False
            z_prev = z
        return v, max_iterations, False

    def _solve(self, u: tuple[float, ...], duals: list[list[float]] | None
               ) -> tuple[list[float], int, bool, list[list[float]] | None]:
        """Steps 1-4 on the current structure: the arms' variables v, iterations, exact, the solver's duals."""
        plan = self._plan
        v = rows_times(plan.t_rows, u)
        iterations = 0
        exact = True
        # lift near-zero arms only while the vehicle is carried by the others: at an all-zero
        # request (free fall, idle) every arm keeps its tilts instead of swinging outwards. "Carried":
        # the largest arm above 1.5 low_thrust (it was 3: a wrench of three 0.3 N arms, feasible, could
        # leave one arm of the pseudo-inverse at 0.048 N and the largest at 0.149, so its tilts held)
        if plan.free_arms and len(v) == 9:
            carried = max(v[0] * v[0] + v[1] * v[1] + v[2] * v[2], v[3] * v[3] + v[4] * v[4] + v[5] * v[5],
                          v[6] * v[6] + v[7] * v[7] + v[8] * v[8])
        else:
            carried = max((sum(x * x for x in v[arm.offset:arm.offset + arm.set.k]) for arm in plan.arms),
                          default=0.0)
        r_min = self.low_thrust if carried >= (1.5 * self.low_thrust) ** 2 else 0.0
        if not self._feasible(v, r_min):
            exact = False
            if plan.decoupled is not None:
                try:
                    return self._solve_decoupled(u, v, r_min, duals)
                except ArithmeticError:  # a degenerate request the split solve cannot take: the general path
                    self.decoupled_failures += 1
                    duals = None
            if plan.null_dim > 0:
                # while the allocation stays saturated, the search mostly runs to its stall: a request
                # that became feasible with some margin is found in a few steps, the solver does the rest
                limit = SATURATED_SEARCH if self._saturated else self.max_iterations
                v, iterations, exact = self._null_space_search(v, r_min, limit)
            if not exact:
                radii = [self._radius[arm.rotor] for arm in plan.arms]
                parts, duals, newton = plan.solver.solve(u, radii, duals)
                v = [x for part in parts for x in part]
                iterations += newton
                v, exact = self._polish(v, u, r_min)
        return v, iterations, exact, duals

    def _solve_decoupled(self, u: tuple[float, ...], v0: list[float], r_min: float, duals: list[list[float]] | None
                         ) -> tuple[list[float], int, bool, list[list[float]] | None]:
        """Steps 3-4 where the structure splits (DecoupledPrioritized). First its exact solve for a request
        that cannot be met, which finds that out too: then its answer, the prioritized optimum, without
        running the null-space search to its stall. Otherwise the null-space search as on any structure,
        then the split solve with its tie-break, polished to exact if it meets the request."""
        plan = self._plan
        dec = plan.decoupled
        radii = [self._radius[arm.rotor] for arm in plan.arms]
        vd, duals_q, steps, state = dec.solve(u, radii, duals, quick=True)  # type: ignore[union-attr]
        if state == SHORT_STATE:
            return vd, 1 + steps, False, duals_q
        limit = SATURATED_SEARCH if self._saturated else self.max_iterations
        v, iterations, exact = self._null_space_search(v0, r_min, limit)
        if exact:
            return v, iterations, True, duals
        vd, duals, steps, state = dec.solve(u, radii, duals)  # type: ignore[union-attr]
        iterations += steps
        if state == SHORT_STATE:
            return vd, iterations, False, duals
        vd, exact = self._polish(vd, u, r_min)
        return vd, iterations, exact, duals

    def _polish(self, v: list[float], u: tuple[float, ...], r_min: float) -> tuple[list[float], bool]:
        """The solver's answer for a request it could meet is exact but for its damping (~1e-4): one
        minimum-norm correction with T puts the wrench on the request; if that leaves an arm a hair
        outside its set, a few null-space steps (which keep the wrench) bring it back."""
        ach = self._wrench_of(v)
        miss = [a - b for a, b in zip(u, ach, strict=True)]
        if max(abs(m) * s for m, s in zip(miss, self.row_scale, strict=True)) > 1e-3:
            return v, False
        corrected = [x + dx for x, dx in zip(v, rows_times(self._plan.t_rows, miss), strict=True)]
        if max(abs(a - b) for a, b in zip(self._wrench_of(corrected), u, strict=True)) > 1e-9:
            return v, False  # a structure with fewer inputs than axes: this request is not one it meets
        if self._feasible(corrected, r_min):
            return corrected, True
        if self._plan.null_dim > 0:
            searched, _, ok = self._null_space_search(corrected, r_min, SATURATED_SEARCH)
            if ok:
                return searched, True
        return v, False

    def _wrench_of(self, v: list[float]) -> list[float]:
        c = [0.0] * (3 * self.n_arms)
        for arm in self._plan.arms:
            for j, e in enumerate(arm.basis):
                x = v[arm.offset + j]
                for q in range(3):
                    c[3 * arm.rotor + q] += x * e[q]
        return [sum(map(mul, row, c)) for row in self._b_rows]

    def _outputs_free_arms(self, wrench: Wrench, u: tuple[float, ...], v: list[float], iterations: int,
                           exact: bool) -> AllocationResult:
        """allocate()'s outputs where every arm is live and free (the common case, every tick of a healthy
        flight): the general loop below, written out for HALF_BALL arms only (same results, half the time)."""
        eff = self.health.motor_efficiency
        radius = self._radius
        lo, hi, low, f_max = self.tilt_min, self.tilt_max, self.low_thrust, self.f_max
        last = self._last_tilts
        motor_bit, tilt_bits = self._motor_bit, self._tilt_bits
        sat_lo, sat_hi = lo + SAT_TOL, hi - SAT_TOL
        thrust: list[float] = []
        tilts: list[tuple[float, float]] = []
        achieved_c: list[float] = []
        sat = 0
        for i in range(self.n_arms):
            ca, cb, c0 = v[3 * i], v[3 * i + 1], v[3 * i + 2]
            f = math.sqrt(ca * ca + cb * cb + c0 * c0)  # theta_inverse, eqs. (25)-(27)
            if f < low:
                alpha, beta = last[i]
                exact = False
            else:
                alpha, beta = math.atan2(ca, c0), math.atan2(cb, math.hypot(ca, c0))
            r = radius[i]
            f = r if f > r else f
            alpha = lo if alpha < lo else hi if alpha > hi else alpha
            beta = lo if beta < lo else hi if beta > hi else beta
            tilts.append((alpha, beta))
            e = eff[i]
            thrust.append(min(f / e, f_max) if e < 1.0 else f)
            if f >= r * (1 - SAT_TOL) or f <= 0.0:
                sat |= motor_bit[i]
            if alpha <= sat_lo or alpha >= sat_hi:
                sat |= tilt_bits[i][0]
            if beta <= sat_lo or beta >= sat_hi:
                sat |= tilt_bits[i][1]
            cb_ = math.cos(beta)
            achieved_c.append(f * math.sin(alpha) * cb_)
            achieved_c.append(f * math.sin(beta))
            achieved_c.append(f * math.cos(alpha) * cb_)
        self._last_tilts = tilts
        b9 = self._b_rows9
        ach = (rows_times9(b9, achieved_c) if b9 is not None
               else [sum(map(mul, row, achieved_c)) for row in self._b_rows])
        achieved = Wrench(ach[0], ach[1], ach[2], ach[3], ach[4], ach[5])
        a0, a1, a2, a3, a4, a5 = ach
        u0, u1, u2, u3, u4, u5 = u
        # every axis within 1e-6, compared one by one (compiled: no call of the builtin max on six boxed floats)
        feasible = (exact and abs(a0 - u0) < 1e-6 and abs(a1 - u1) < 1e-6 and abs(a2 - u2) < 1e-6
                    and abs(a3 - u3) < 1e-6 and abs(a4 - u4) < 1e-6 and abs(a5 - u5) < 1e-6)
        self.axes_given_up = 0 if feasible else axes_not_achieved(u, ach, self.row_scale)
        return AllocationResult(ActuatorSetpoint(tuple(thrust), tuple(tilts)), wrench, achieved, sat, feasible,
                                iterations)

    # --- contract ------------------------------------------------------------------------

    def allocate(self, wrench: Wrench, state: object = None) -> AllocationResult:
        wrench = finite_request(wrench)
        u = tuple(wrench)
        v, iterations, exact, self._duals = self._solve(u, self._duals)
        self._saturated = not exact
        if self._plan.free_arms:
            return self._outputs_free_arms(wrench, u, v, iterations, exact)

        health = self.health
        thrust = [0.0] * self.n_arms  # commanded: what the motor is asked for (delivered / efficiency)
        delivered = [0.0] * self.n_arms
        tilts = list(self._last_tilts)
        sat = 0
        lo, hi = self.tilt_min, self.tilt_max
        live = set()
        for arm in self._plan.arms:
            i, o = arm.rotor, arm.offset
            live.add(i)
            last_a, last_b = self._last_tilts[i]
            if arm.set.kind == HALF_BALL:
                f, alpha, beta = theta_inverse(v[o], v[o + 1], v[o + 2])
                if f < self.low_thrust:
                    alpha, beta = last_a, last_b
                    exact = False
            elif arm.set.kind == SECTOR:
                f = math.hypot(v[o], v[o + 1])
                alpha = arm.alpha
                beta = math.atan2(v[o], v[o + 1]) if f >= self.low_thrust else last_b
                if f < self.low_thrust:
                    exact = False
                sat |= self._tilt_bits[i][0]  # stuck: no travel left
            else:
                f = v[o]
                alpha, beta = arm.fixed_tilts  # type: ignore[misc]
                sat |= self._tilt_bits[i][1] | (self._tilt_bits[i][0] if math.isfinite(health.stuck_angle[i][0])
                                                else 0)
            r = self._radius[i]
            f = min(max(f, 0.0), r)
            alpha = lo if alpha < lo else hi if alpha > hi else alpha
            beta = lo if beta < lo else hi if beta > hi else beta
            tilts[i] = (alpha, beta)
            delivered[i] = f
            e = health.motor_efficiency[i]
            thrust[i] = min(f / e, self.f_max) if e < 1.0 else f
            if f >= r * (1 - SAT_TOL) or f <= 0.0:
                sat |= self._motor_bit[i]
            if alpha <= lo + SAT_TOL or alpha >= hi - SAT_TOL:
                sat |= self._tilt_bits[i][0]
            if beta <= lo + SAT_TOL or beta >= hi - SAT_TOL:
                sat |= self._tilt_bits[i][1]
        for i in range(self.n_arms):
            if i not in live:  # dead motor: no thrust, the tilts hold (a stuck one where it stuck)
                sat |= self._motor_bit[i]
                a_s, b_s = health.stuck_angle[i]
                tilts[i] = (a_s if math.isfinite(a_s) else tilts[i][0], b_s if math.isfinite(b_s) else tilts[i][1])
        self._last_tilts = tilts

        achieved_c = []
        for f, (alpha, beta) in zip(delivered, tilts, strict=True):
            cb_ = math.cos(beta)
            achieved_c += [f * math.sin(alpha) * cb_, f * math.sin(beta), f * math.cos(alpha) * cb_]
        ach = [sum(map(mul, row, achieved_c)) for row in self._b_rows]
        achieved = Wrench(ach[0], ach[1], ach[2], ach[3], ach[4], ach[5])
        feasible = exact and max(abs(a - b) for a, b in zip(ach, u, strict=True)) < 1e-6
        self.axes_given_up = 0 if feasible else axes_not_achieved(u, ach, self.row_scale)
        return AllocationResult(
            ActuatorSetpoint(tuple(thrust), tuple(tilts)), wrench, achieved, sat, feasible, iterations
        )


ALLOCATORS.register("reversible_mapping_wpinv")(ReversibleMappingAllocator)
