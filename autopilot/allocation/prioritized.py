"""Prioritized allocation: which part of the wrench an allocator gives up when it cannot have all of it.

Arm i adds A_i v_i to the body wrench (A_i: 6 x k_i, v_i in a convex set K_i, arm_sets.py). The six
axes carry priority levels (0 first); by default

    level 0: L, M      (roll and pitch moments: what keeps the vehicle level)
    level 1: Z         (vertical thrust: what keeps it up)
    level 2: N         (yaw)
    level 3: X, Y      (horizontal force: position accuracy)

Roll and pitch come strictly before thrust, as in PX4's and ArduPilot's mixers: a moment deficit,
however small, is one the attitude loop cannot reject, and it grows into an attitude error; a
thrust deficit only slows a climb. (Measured with one motor at 50 % on the 9-input vehicle: with Z,
L, M in one level the least-squares trade left ~0.01 N m of pitch deficit while the vehicle climbed
back to its altitude, and it pitched to 0.4 rad; with L, M first it stays level.) Errors are
compared in acceleration units (forces / m, moments / the inertia about the axis), so that one
number means the same on every axis of a level. ``priority`` in the allocator's section of the
airframe file overrides the levels.

Two pieces, both used by the tilt allocators:

1. ``lexicographic_inverse`` (numpy, built when the arms' structure changes): the unconstrained
   lexicographic least squares as a matrix T, v = T u. Level by level, the minimum-norm least-squares
   solution in the null space of the levels above (the recursive task-priority inverse:
   v_k = v_k-1 + (A_k N_k-1)^+ (u_k - A_k v_k-1), N_k = N_k-1 - (A_k N_k-1)^+ A_k N_k-1), in the
   metric of the allocation weights. With full row rank this is the weighted pseudo-inverse; with
   fewer independent inputs than axes (a stuck servo on a square allocation, a dead motor) the lowest
   levels are what is given up.

2. ``PrioritizedLeastSquares`` (plain floats, per tick, when the limits bind). Level by level:
       min_v  sum_a lam_a (u_a - (A v)_a)^2 + eps |v|^2   over v_i in K_i,
   lam_a = 1 on the level being solved, 1 / PIN on the levels above it (pinned at what they
   achieved), BELOW on the levels below. Each level through its dual in six numbers y,
       D(y) = -1/2 y' Lam^-1 y + y' u - sum_i h_i(A_i' y),  h_i(s) = max_{v in K_i} s.v - eps/2 |v|^2,
   whose maximiser is v_i(y) = proj_K_i(A_i' y / eps): D is concave with a piecewise-smooth gradient
   u - Lam^-1 y - A v(y). Semismooth Newton, H = Lam^-1 + sum_i A_i J_i A_i' / eps (J_i the
   projection's Jacobian, in closed forms that make H rank-one updates of precomputed Gram
   matrices), with backtracking on D; a step that backtracking cannot accept is replaced by one with
   the upper curvature Lam^-1 + sum A_i A_i' / eps (always an ascent). Warm-started from the
   previous tick's y, a level takes 1-2 steps. The kinks of the sets are the weak spot: where an arm
   sits on the flat face of its half ball or a corner of its sector (no thrust along its axis, a
   tilt at 90 deg) Newton is blind on one side and stiff on the other, so a stalled level restarts
   from the level above's dual; where that stalls too (a gradient left above STALLED_PRIMAL of the largest
   row), paper 001's sectors fall back on the primal interior point (interior_point.py) on the lean
   problem (the rows below left out: the next level is solved anyway), paper 000's half balls on
   continuation in eps (from 10^4 eps down). A level's result is kept only if the levels above keep
   what they had. A level that cannot be met: on sectors and intervals it is held within (1 + HOLD)
   of its squared miss (a constraint of the interior point, which then solves every level below, each
   lean), and, where the dual met it with the rows below weighed in, solved once more without them,
   kept if it misses by less (a yaw 150 rad/s^2 out of reach outweighs a thrust miss even at BELOW);
   on half balls it restricts the arms it left on the boundary of their sets for the levels below.
   At most ``budget``
   dual Newton steps per solve, and interior_point.MAX_NEWTON per primal level. Every iterate lies in
   K, so any stop still respects every limit, and the wrench it achieves is reported as it is. eps
   (the tie-break towards small thrust) is 1e-6 of the mean diagonal of sum A_i A_i' in the
   normalised units (variables normalised by each arm's nominal limit): its damping costs a level
   ~1e-4 of its request. Checked against SLSQP on the same sets and priorities
   (tests/test_actuator_health.py, tests/test_allocation_optimum.py, benchmarks/bench_allocation.py).
   The price of the interior point: an infeasible request to the 6-input vehicle costs ~1.3 ms cold and
   ~0.7 ms on the next tick (compiled; the dual alone: 1.0 ms and 59 us), where the dual alone left 27
   of 200 benchmark wrenches over 10 % (up to 3.4x) off the optimum's error (now 1, at 1.13x).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final

import numpy as np

from autopilot.allocation.arm_sets import (
    FACE,
    HALF_BALL,
    J_EYE,
    J_FACE,
    J_FACE_TANGENT,
    J_RAY,
    J_TANGENT,
    J_ZERO,
    POINT,
    RAY,
    ArmSet,
    Restriction,
    project_with_jacobian,
)
from autopilot.allocation.interior_point import Held, solve_level
from autopilot.allocation.small_solve import solve_spd

DEFAULT_LEVELS = (3, 3, 1, 0, 0, 2)  # x y z l m n


def priority_levels(config: dict[str, object]) -> tuple[int, ...]:
    """``priority`` from the allocator's airframe section: six levels (x y z l m n, 0 first)."""
    raw = config.get("priority", list(DEFAULT_LEVELS))
    if not isinstance(raw, list | tuple) or len(raw) != 6 or not all(
            isinstance(x, int) and not isinstance(x, bool) and 0 <= x <= 5 for x in raw):
        raise ValueError(f"autopilot.allocator.priority: expected six levels 0..5 (x y z l m n), got {raw!r}")
    return tuple(int(x) for x in raw)


def acceleration_scale(mass_kg: float, inertia_kgm2: Sequence[float]) -> tuple[float, ...]:
    """Per-axis factors that turn a wrench into accelerations (m/s^2, rad/s^2)."""
    return (1.0 / mass_kg,) * 3 + tuple(1.0 / i for i in inertia_kgm2)


def lexicographic_inverse(a: np.ndarray, levels: Sequence[int], row_scale: Sequence[float],
                          metric: np.ndarray) -> np.ndarray:
    """T (n x 6): v = T u is the lexicographic least-squares solution of A v = u (rows scaled by
    row_scale within a level), minimum-norm in |v|_metric among the solutions of every level."""
    n = a.shape[1]
    chol = np.linalg.cholesky(metric)  # metric = C C^T; z = C^T v has |z| = |v|_metric
    c_inv_t = np.linalg.inv(chol).T  # v = C^-T z
    az = a @ c_inv_t
    t_z = np.zeros((n, 6))
    null = np.eye(n)
    scaled_rows = np.diag(row_scale) @ az
    cut = 1e-9 * (np.linalg.norm(scaled_rows, 2) if scaled_rows.size else 1.0)  # absolute: a level that the
    # levels above left nothing to act on has only rounding noise left, which must not be inverted
    for lev in sorted(set(levels)):
        rows = [r for r in range(6) if levels[r] == lev]
        sel = np.zeros((len(rows), 6))
        for j, r in enumerate(rows):
            sel[j, r] = row_scale[r]
        a_l = sel @ az
        m = a_l @ null
        if m.size == 0:
            continue
        u_m, sv, vt_m = np.linalg.svd(m, full_matrices=False)
        keep = sv > cut
        if not np.any(keep):
            continue
        m_pinv = (vt_m[keep].T / sv[keep]) @ u_m[:, keep].T
        t_z = t_z + m_pinv @ (sel - a_l @ t_z)
        null = null - m_pinv @ m
    return c_inv_t @ t_z


def _miss(targets: Sequence[float], achieved: Sequence[float], rows: Sequence[int]) -> float:
    """The squared miss of some rows."""
    return sum((targets[a] - achieved[a]) ** 2 for a in rows)


def _dual_value(y: list[float], un: list[float], inv_lam: list[float], active: list[int], h: float) -> float:
    """D(y) = y' u - 1/2 y' Lam^-1 y - sum_i h_i over the active rows."""
    s = 0.0
    for a in active:
        ya = y[a]
        s += ya * (un[a] - 0.5 * inv_lam[a] * ya)
    return s - h


def _outer(w: list[float]) -> list[float]:
    out = [0.0] * 36
    for a in range(6):
        wa = w[a]
        for b in range(6):
            out[6 * a + b] = wa * w[b]
    return out


BOUNDARY_FORMS = (J_TANGENT, J_FACE_TANGENT, J_ZERO)  # the arm sits on a boundary point of its set
PIN: Final = 1e-6  # Lam^-1 of the levels above the one being solved: pinned at what they achieved
BELOW: Final = 1e-5  # weight of the levels below the one being solved (1e-3 let a hugely infeasible yaw, 79 rad/s^2
# off on paper 001's vehicle with a motor dead, pull roll and pitch off their optimum)
PRIMAL_BELOW: Final = 1e-9  # the rows below, where a short level is solved again without them
HOLD: Final = 1e-4  # a short level is held within (1 + HOLD) of its squared miss below it (the primal's sets)
MAX_BACKTRACKS: Final = 4
CONTINUATION: Final = 4  # decades of eps a stalled solve restarts from
TOLERANCE: Final = 1e-4  # dual gradient (the wrench error it leaves, in m/s^2 or rad/s^2) per unit of request
STALLED: Final = 1e-2  # a stall closer than this (per unit of the largest row) is kept; farther, continuation
STALLED_PRIMAL: Final = 1e-4  # the same where the sets have the primal fallback (a 0.5 m/s^2 thrust miss was
# within 1e-2 of a 118 rad/s^2 moment row: kept as converged, a level short of the optimum)
SHORT: Final = 10 * TOLERANCE  # a level missing its rows by more than this (per unit of request) is short
WARM_TRIES: Final = 6  # Newton steps from the previous tick's dual before starting from the level above's


class PrioritizedLeastSquares:
    """The bounded, prioritized least-squares allocation of one arm structure (see the module text)."""

    def __init__(self, blocks: Sequence[np.ndarray], sets: Sequence[ArmSet], nominal_radius: Sequence[float],
                 row_scale: Sequence[float], levels: Sequence[int], max_iterations: int = 12,
                 budget: int = 48) -> None:
        if not (len(blocks) == len(sets) == len(nominal_radius)):
            raise ValueError("one block, set and nominal radius per arm")
        self.sets = tuple(sets)
        self.var_scale = tuple(float(r) for r in nominal_radius)
        self.row_scale = tuple(float(x) for x in row_scale)
        self.levels = tuple(levels)
        self.level_order = tuple(sorted(set(levels)))
        self.max_iterations = max_iterations  # Newton steps per level and stage
        self.budget = budget  # Newton steps per solve: the per-tick cost stays bounded
        scaled = [np.diag(self.row_scale) @ np.asarray(b, dtype=float) * r
                  for b, r in zip(blocks, self.var_scale, strict=True)]
        for b, arm in zip(scaled, sets, strict=True):
            if b.shape != (6, arm.k):
                raise ValueError(f"block of shape {b.shape} for a set of dimension {arm.k}")
        self.cols = [tuple(tuple(float(x) for x in b[:, j]) for j in range(b.shape[1])) for b in scaled]
        self.gram = [[float(x) for x in (b @ b.T).ravel()] for b in scaled]
        self.gram_face = [[float(x) for x in (b[:, :2] @ b[:, :2].T).ravel()] if b.shape[1] == 3 else [0.0] * 36
                          for b in scaled]
        self._upper: dict[tuple[float, ...], list[float]] = {}
        self.primal_sets = all(arm.kind != HALF_BALL for arm in self.sets)  # interior_point.py solves them
        trace = sum(float(np.trace(b @ b.T)) for b in scaled)
        self.eps = 1e-6 * trace / 6.0 if trace > 0.0 else 1.0

    # --- pieces ----------------------------------------------------------------------------

    def _primal(self, y: list[float], radii: Sequence[float], frozen: Sequence[Restriction | None], eps: float
                ) -> tuple[list[list[float]], list[tuple[int, float, tuple[float, ...]]], float]:
        """v_i(y) = proj_K_i(A_i' y / eps), the Jacobian forms, and sum_i h_i(A_i' y). A restricted arm's
        set is the face of its set it was restricted to (see ``solve``)."""
        inv_eps = 1.0 / eps
        vs: list[list[float]] = []
        jacs: list[tuple[int, float, tuple[float, ...]]] = []
        h = 0.0
        y0, y1, y2, y3, y4, y5 = y
        for cols, arm, r, fix in zip(self.cols, self.sets, radii, frozen, strict=True):
            sv = [c[0] * y0 + c[1] * y1 + c[2] * y2 + c[3] * y3 + c[4] * y4 + c[5] * y5 for c in cols]
            p = [x * inv_eps for x in sv]
            if fix is None:
                v, form, k, q = project_with_jacobian(arm, r, p)
            elif fix[0] == POINT:
                v, form, k, q = fix[1], J_ZERO, 0.0, ()
            elif fix[0] == FACE:  # the flat face of a half ball: v[2] = 0
                v, form, k, q = project_with_jacobian(arm, r, [p[0], p[1], -1.0])
            else:  # a boundary ray of a sector
                ux, uy = fix[1]
                t = p[0] * ux + p[1] * uy
                if 0.0 < t < r:
                    v, form, k, q = [t * ux, t * uy], J_RAY, 1.0, (ux, uy)
                else:
                    t = min(max(t, 0.0), r)
                    v, form, k, q = [t * ux, t * uy], J_ZERO, 0.0, ()
            for j in range(len(v)):
                b = v[j]
                h += sv[j] * b - 0.5 * eps * b * b
            vs.append(v)
            jacs.append((form, k, q))
        return vs, jacs, h

    def wrench_of(self, vs: Sequence[Sequence[float]]) -> list[float]:
        """A v in the normalised units."""
        out = [0.0] * 6
        for i in range(len(vs)):  # (index loops: the compiled module keeps the floats unboxed)
            cols, v = self.cols[i], vs[i]
            for j in range(len(v)):
                x = v[j]
                if x != 0.0:
                    c = cols[j]
                    for a in range(6):
                        out[a] += c[a] * x
        return out

    def _hessian(self, jacs: Sequence[tuple[int, float, tuple[float, ...]]], inv_lam: Sequence[float],
                 eps: float) -> list[float]:
        """Lam^-1 + sum_i A_i J_i A_i' / eps, row-major 6 x 6."""
        hess = [0.0] * 36
        for i, (form, k, q) in enumerate(jacs):
            if form == J_ZERO:
                continue
            cols = self.cols[i]
            if form in (J_EYE, J_FACE):
                base = self.gram[i] if form == J_EYE else self.gram_face[i]
                for a in range(36):
                    hess[a] += base[a]
                continue
            w = [0.0] * 6
            for a in range(6):
                s = 0.0
                for j in range(len(q)):
                    s += q[j] * cols[j][a]
                w[a] = s
            ww = _outer(w)
            if form == J_RAY:
                for a in range(36):
                    hess[a] += ww[a]
                continue
            base = self.gram[i] if form == J_TANGENT else self.gram_face[i]
            for a in range(36):
                hess[a] += k * (base[a] - ww[a])
        inv_eps = 1.0 / eps
        for a in range(36):
            hess[a] *= inv_eps
        for a in range(6):
            hess[7 * a] += inv_lam[a]
        return hess

    def _upper_hessian(self, inv_lam: Sequence[float], eps: float) -> list[float]:
        key = (*inv_lam, eps)
        upper = self._upper.get(key)
        if upper is None:
            upper = self._hessian([(J_EYE, 1.0, ())] * len(self.sets), inv_lam, eps)
            self._upper[key] = upper
        return upper

    def _newton(self, un: list[float], rn: list[float], inv_lam: list[float], active: list[int],
                y: list[float], frozen: Sequence[Restriction | None], eps: float, max_it: int
                ) -> tuple[list[float], list[list[float]], list[tuple[int, float, tuple[float, ...]]], int, bool]:
        """Maximise the dual over the active rows (the others' y stay 0); converged or not."""
        y = [y[a] if a in active else 0.0 for a in range(6)]
        stalled = STALLED_PRIMAL if self.primal_sets else STALLED
        vs, jacs, h = self._primal(y, rn, frozen, eps)
        d_val = _dual_value(y, un, inv_lam, active, h)
        size = 1.0 + max(abs(un[a]) for a in active)
        tol = TOLERANCE * size
        it = 0
        converged = False
        g_max = math.inf
        while it < max_it:
            av = self.wrench_of(vs)
            g = [un[a] - av[a] - inv_lam[a] * y[a] for a in active]
            g_last = g_max
            g_max = 0.0
            for x in g:
                g_max = max(g_max, abs(x))
            if g_max <= tol:
                converged = True
                break
            if g_max <= stalled * size and g_max > 0.5 * g_last:
                break  # crawling along a kink a hair away from the optimum: stop here
            it += 1
            hess = self._hessian(jacs, inv_lam, eps)
            step = solve_spd([hess[6 * a + b] for a in active for b in active], g)
            slope = 0.0
            for j in range(len(g)):
                slope += g[j] * step[j]
            if not slope > 0.0:
                break
            accepted = False
            t = 1.0
            for _ in range(MAX_BACKTRACKS + 1):
                yt = y[:]
                for a, s in zip(active, step, strict=True):
                    yt[a] += t * s
                vs_t, jacs_t, h_t = self._primal(yt, rn, frozen, eps)
                d_t = _dual_value(yt, un, inv_lam, active, h_t)
                if d_t >= d_val + 1e-4 * t * slope:
                    accepted = True
                    break
                t *= 0.5
            if not accepted:
                # still no ascent: step with the upper curvature Lam^-1 + sum A_i A_i' / eps (every
                # projection has |J| <= 1), whose quadratic model lies below D: it always ascends
                upper = self._upper_hessian(inv_lam, eps)
                step = solve_spd([upper[6 * a + b] for a in active for b in active], g)
                yt = y[:]
                for a, s in zip(active, step, strict=True):
                    yt[a] += s
                vs_t, jacs_t, h_t = self._primal(yt, rn, frozen, eps)
                d_t = _dual_value(yt, un, inv_lam, active, h_t)
            if not d_t > d_val:  # no ascent left at this precision
                break
            y, vs, jacs, d_val = yt, vs_t, jacs_t, d_t
        # stalled close enough (a kink a hair away from the optimum): as good as converged
        return y, vs, jacs, it, converged or g_max <= stalled * size

    def _solve_level(self, un: list[float], rn: list[float], inv_lam: list[float], lean: list[float],
                     y_warm: list[float] | None, y_cold: list[float], frozen: Sequence[Restriction | None],
                     budget: int) -> tuple[list[float], list[list[float]], list[tuple[int, float, tuple[float, ...]]],
                                           int, int, bool]:
        """One level's dual: Newton from the warm start (the previous tick's), then from the cold one
        (the level above's dual); where both stall, the primal interior point (interior_point.py) from
        where Newton stopped, on the lean weights (the rows below left out: what a short level needs,
        and the next level is solved anyway), or (half-ball arms) continuation in eps. At most ``budget``
        dual Newton steps; returns them, the primal's steps (at most interior_point.MAX_NEWTON), and
        whether the answer is the lean problem's."""
        everything = list(range(6))
        total = 0
        vs: list[list[float]] = []
        for y0, tries in ((y_warm, WARM_TRIES), (y_cold, self.max_iterations)):
            if y0 is None:
                continue
            y, vs, jacs, it, ok = self._newton(un, rn, inv_lam, everything, y0, frozen, self.eps,
                                               min(tries, budget - total))
            total += it
            if ok:
                return y, vs, jacs, total, 0, False
            if total >= budget:
                break  # (the warm run's answer stands: a cold run with no steps left would only undo it)
        primal = solve_level(self.cols, self.sets, rn, frozen, un, lean, self.eps, vs)
        if primal is not None:
            return primal.y, primal.vs, primal.forms, total, primal.steps, True
        if total >= budget:
            return y, vs, jacs, total, 0, False
        y0 = y_cold
        # Continuation. The kinks of the sets stall Newton where the interior is stiff (curvature
        # 1 / eps) and a face flat (an arm at zero thrust along its axis, at a bound): from a smooth
        # problem (eps 10^CONTINUATION times larger) down to eps, each stage warm-started (y scaled to keep
        # A' y / eps), so Newton stays on the right pieces.
        scale = 10.0 ** CONTINUATION
        yc = [x * scale for x in y0]
        for _ in range(CONTINUATION + 1):
            yc, vs, jacs, it, ok = self._newton(un, rn, inv_lam, everything, yc, frozen, self.eps * scale,
                                                min(self.max_iterations, budget - total))
            total += it
            if scale <= 1.0 or total >= budget:
                break
            yc = [x * 0.1 for x in yc]
            scale *= 0.1
        return yc, vs, jacs, total, 0, False

    # --- contract -----------------------------------------------------------------------------

    def solve(self, u: Sequence[float], radii: Sequence[float], warm: Sequence[Sequence[float]] | None = None
              ) -> tuple[list[list[float]], list[list[float]], int]:
        """Arm variables (physical units) for the request u (physical wrench); the duals of each level
        to warm-start the next call with; the number of Newton steps.

        Level by level: that level's rows at weight 1 towards u, the rows above pinned (Lam^-1 = PIN)
        at what their own solve achieved, the rows below at weight BELOW (they keep the iterate off
        the apex of the sets, where a level with few rows, roll and pitch alone, has its minimum-norm
        solution and the projection its kinks; they move a level's optimum by ~BELOW of theirs). When
        a level cannot be met: on half balls, the arms its solution left on the boundary of their sets
        (at their thrust limit) are frozen there for the levels below (the level's optimum fixes them:
        their sets are strictly convex; a pin alone would ask the dual for an unbounded multiplier); on
        sectors and intervals, its squared miss is held within (1 + HOLD) of what it achieved and the
        levels below are solved by the interior point within that bound (freezing took freedom from
        them that the optimum keeps). Once a level's solve meets every row below it too, the rest is
        done. The step count returned is the dual's and the interior point's together."""
        un = [x * s for x, s in zip(u, self.row_scale, strict=True)]
        rn = [r / s for r, s in zip(radii, self.var_scale, strict=True)]
        targets = list(un)
        duals: list[list[float]] = []
        frozen: list[Restriction | None] = [None] * len(self.sets)
        held: list[Held] = []  # short levels above (sets the interior point handles): rows, bound on the miss^2
        inner: list[list[float]] | None = None  # the last held solve's start: strictly within all but the newest
        vs: list[list[float]] = [[0.0] * arm.k for arm in self.sets]
        total = 0
        primal_steps = 0
        tol = SHORT * (1.0 + max(abs(x) for x in un))
        last = self.level_order[-1]
        y_prev: list[float] | None = None
        for n, lev in enumerate(self.level_order):
            rows = tuple(a for a in range(6) if self.levels[a] == lev)
            inv_lam = [PIN if self.levels[a] < lev else 1.0 if self.levels[a] == lev else 1.0 / BELOW
                       for a in range(6)]
            lean = [1.0 / PRIMAL_BELOW if x > 1.0 else x for x in inv_lam]  # the rows below left out
            if held:  # below a short level: the primal, that level's rows held within their bound, not pinned
                for held_rows, _ in held:
                    for a in held_rows:
                        lean[a] = 1.0 / PRIMAL_BELOW
                solved = solve_level(self.cols, self.sets, rn, frozen, targets, lean, self.eps, vs, held, inner)
                if solved is None:
                    break  # no start strictly within the bounds (cannot happen from the level above's point)
                vs_new, y, jacs, it_primal, inner = solved.vs, solved.y, solved.forms, solved.steps, solved.start
                it = 0
                is_lean = True
            else:
                y_warm = list(warm[n]) if warm is not None and len(warm) > n and all(
                    math.isfinite(x) for x in warm[n]) else None
                y_cold = list(y_prev) if y_prev is not None else [0.0] * 6
                y, vs_new, jacs, it, it_primal, is_lean = self._solve_level(
                    targets, rn, inv_lam, lean, y_warm, y_cold, frozen, self.budget - total)
            total += it
            primal_steps += it_primal
            av = self.wrench_of(vs_new)
            if not is_lean and self.primal_sets and lev != last and _miss(targets, av, rows) > tol * tol:
                # short with the rows below weighed in: a hugely infeasible row below (yaw at 150 rad/s^2)
                # can outweigh a level's own miss even at BELOW. Solved again without them (the primal:
                # the dual's kinks are what BELOW is for), kept if it misses the level by less.
                again = solve_level(self.cols, self.sets, rn, frozen, targets, lean, self.eps, vs_new)
                if again is not None:
                    primal_steps += again.steps
                    av_again = self.wrench_of(again.vs)
                    if _miss(targets, av_again, rows) < _miss(targets, av, rows) - tol * tol:
                        vs_new, y, jacs, av = again.vs, again.y, again.forms, av_again
            held_rows_all = {a for held_rows, _ in held for a in held_rows}
            if n > 0 and (any(abs(targets[a] - av[a]) > tol for a in range(6)
                              if self.levels[a] < lev and a not in held_rows_all)
                          or any(_miss(targets, av, hr) > bound + tol * tol for hr, bound in held)):
                # the levels above lost what they had (a solve stalled on a kink): keep their solution
                duals.append(y_prev if y_prev is not None else y)
                break
            vs = vs_new
            duals.append(y)
            y_prev = y
            miss = _miss(targets, av, rows)
            # short: held by its squared miss on the primal's sets; on half balls, by any row (what freezes arms)
            short = miss > tol * tol if self.primal_sets else any(abs(targets[a] - av[a]) > tol for a in rows)
            if short and self.primal_sets:
                held.append((rows, miss * (1.0 + HOLD) + 1e-12 * (1.0 + sum(x * x for x in un))))
            else:
                for a in rows:
                    targets[a] = av[a]
            if lev == last or total >= self.budget:
                break
            if not short and all(abs(targets[a] - av[a]) <= tol for a in range(6) if self.levels[a] > lev):
                break  # the levels below are met as well
            if short and not self.primal_sets:
                for i, (form, _, q) in enumerate(jacs):
                    if frozen[i] is not None and frozen[i][0] == POINT:  # type: ignore[index]
                        continue
                    if form in BOUNDARY_FORMS:
                        frozen[i] = (POINT, vs[i])
                    elif form == J_FACE and frozen[i] is None:
                        frozen[i] = (FACE, None)
                    elif form == J_RAY and frozen[i] is None:
                        frozen[i] = (RAY, q)
        phys = [[x * s for x in v] for v, s in zip(vs, self.var_scale, strict=True)]
        return phys, duals, total + primal_steps
