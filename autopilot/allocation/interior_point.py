"""One level of the prioritized allocation (prioritized.py) solved in the primal by a primal-dual
interior point: what a level falls back on where its dual Newton stalls (paper 001's arms on the arcs
and at the corners of their sectors, on a hugely infeasible request: the dual is blind on one side of
a kink and stiff on the other, and continuation in eps spent the whole budget there), and how the
levels below a short one are solved (that level held within a bound on its miss, not pinned).

The level problem, in prioritized.py's normalised units (lam = 1 / inv_lam: the level's rows at 1,
the rows above pinned at 1 / PIN, the rows below at BELOW):

    min_v  F(v) = 1/2 sum_a lam_a (u_a - (A v)_a)^2 + eps/2 |v|^2   over v_i in K_i,
    and    sum_{a in rows_h} (u_a - (A v)_a)^2 <= bound_h             for each held level h,

strongly convex (eps > 0): one minimiser, whose dual is y = Lam (u - A v) (what prioritized.py
warm-starts the next tick with). Each arm's v is affine in its free parameters z, with orthonormal
tangents (so |v|^2 = |z|^2 plus a constant):

* a SECTOR arm: v itself, with r^2 - |v|^2 >= 0 and the half planes m_lo . v >= 0, m_hi . v >= 0 of
  its boundary rays (one, where the two rays are one line: a travel of +-90 deg);
* an INTERVAL arm, or a sector arm restricted to a boundary ray by a level above that could not be
  met: its thrust s along a fixed direction, 0 <= s <= r;
* an arm restricted to a point: none.

No faces and no kinks: every constraint c_j(z) >= 0 is smooth, and a corner is just where two of them
are small. Newton on the perturbed KKT conditions grad F = sum l_j grad c_j, l_j c_j = mu, with mu
SIGMA (0.5 after a short step) of the mean l_j c_j, each step cut to TO_BOUNDARY of the longest that
keeps every c_j and l_j positive; it stops where the gap sum l_j c_j is below GAP of F and the dual
residual below RESIDUAL of the gradient, or after ``max_newton`` steps. The start is the given point
moved PULL of the way to the centre of each set (less, down to none, until every held level is
strictly within its bound). Every iterate is strictly inside K, so any stop is a setting within every
limit. The faces the minimiser ends on (a slack below ON_FACE of its range) are reported as
prioritized.py's Jacobian forms (what restricts an arm below a short level). Half-ball arms (paper
000's) are not handled here (``solve_level`` answers None): their levels do not stall this way.

The loop runs on flat lists (the constraints as kind / parameter / coefficients, n <= 6 parameters,
m <= 9 + held constraints): it is compiled (native/build.py), and at ~20 steps a level its cost is
per-step arithmetic, not allocation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final, NamedTuple

from autopilot.allocation.arm_sets import (
    HALF_BALL,
    INTERVAL,
    J_EYE,
    J_RAY,
    J_TANGENT,
    J_ZERO,
    POINT,
    ArmSet,
    Restriction,
)
from autopilot.allocation.small_solve import solve_spd

GAP: Final = 1e-8  # the duality gap sum l_j c_j at the end, relative to F
RESIDUAL: Final = 1e-5  # the dual residual at the end, relative to the gradient of F
SIGMA: Final = 0.1  # centring: each step aims at the central path at SIGMA x the mean gap (0.5 after a short step)
MAX_NEWTON: Final = 60  # Newton steps per level
TO_BOUNDARY: Final = 0.99  # of the longest step that stays strictly inside
PULL: Final = 0.1  # the start: the given point moved this fraction of the way to the centre of its set
ON_FACE: Final = 1e-5  # a slack below this of its range: the minimiser is on that face
# Final: constants the compiled module inlines (a plain module global is a dict lookup at each use)
PLANE: Final = 0  # an arm's parametrisation: v = z (2 parameters)
LINE: Final = 1  # v = s d (1)
FIXED: Final = 2  # v fixed (none)
DISK: Final = 0  # constraint kinds (see _Level)
HALF_PLANE: Final = 1
LOW: Final = 2
HIGH: Final = 3
HELD: Final = 4
Jac = tuple[int, float, tuple[float, ...]]
Held = tuple[tuple[int, ...], float]  # a level below which this one is solved: its rows, the bound on their sum res^2


class LevelSolution(NamedTuple):
    vs: list[list[float]]  # each arm's setting
    y: list[float]  # Lam (u - A v): the level's dual without the held levels' multipliers (a warm start)
    forms: list[Jac]  # each arm's face, as prioritized.py's Jacobian form
    steps: int  # Newton steps
    converged: bool  # False: stopped at max_newton or on rounding, at a point within every limit
    start: list[list[float]]  # the strictly inside point it started from (``toward`` of the next level)


class _Arm:
    """One arm's parametrisation, its start and centre, and the face its final point is on."""

    def __init__(self, arm: ArmSet, r: float, fix: Restriction | None, start: Sequence[float],
                 toward: Sequence[float] | None) -> None:
        self.r = r
        self.d: tuple[float, ...] = ()
        self.fixed: list[float] = []
        self.anchor: list[float] = []
        self.centre: list[float] = []
        self.sector = arm.kind != INTERVAL
        lo, hi = arm.lo, arm.hi
        self.m_lo = (math.cos(lo), -math.sin(lo))  # inward normals of the sector's boundary rays
        self.m_hi = (-math.cos(hi), math.sin(hi))
        self.two_planes = hi - lo < math.pi - 1e-12
        if r <= 0.0:  # no interior (a limit of zero): the arm is its one point
            self.kind, self.fixed = FIXED, [0.0] * arm.k
        elif fix is not None and fix[0] == POINT:
            self.kind, self.fixed = FIXED, [float(x) for x in fix[1]]
        elif not self.sector or fix is not None or hi - lo <= 1e-9:  # a thrust along a fixed direction
            self.kind = LINE
            self.d = ((1.0,) if not self.sector else tuple(float(x) for x in fix[1]) if fix is not None
                      else (math.sin(lo), math.cos(lo)))  # (the last: a sector of no width, a ray)
            self.anchor = [min(max(sum(a * b for a, b in zip(start, self.d, strict=True)), 0.0), r)]
            self.centre = [0.5 * r] if toward is None else [sum(a * b for a, b in zip(toward, self.d, strict=True))]
        else:
            self.kind = PLANE
            mid = 0.5 * (lo + hi)
            self.anchor = [float(start[0]), float(start[1])]
            self.centre = ([0.5 * r * math.sin(mid), 0.5 * r * math.cos(mid)] if toward is None
                           else [float(toward[0]), float(toward[1])])
        self.k = len(self.anchor)

    def pulled(self, p: float) -> list[float]:
        """The start moved the fraction p of the way to the centre of the set, or to the given strictly
        inside point (strictly inside for p > 0)."""
        return [(1.0 - p) * a + p * c for a, c in zip(self.anchor, self.centre, strict=True)]

    def tangents(self) -> list[tuple[float, ...]]:
        """dv/dz_j for each parameter (orthonormal)."""
        if self.kind == PLANE:
            return [(1.0, 0.0), (0.0, 1.0)]
        if self.kind == LINE:
            return [self.d]
        return []

    def point(self, z: Sequence[float]) -> list[float]:
        if self.kind == PLANE:
            return [z[0], z[1]]
        if self.kind == LINE:
            return [z[0] * x for x in self.d]
        return list(self.fixed)

    def face(self, z: Sequence[float]) -> Jac:
        """The face the final point lies on, as prioritized.py's Jacobian form."""
        r = self.r
        if self.kind == FIXED:
            return J_ZERO, 0.0, ()
        if self.kind == LINE:
            if z[0] <= ON_FACE * r or z[0] >= (1.0 - ON_FACE) * r:
                return J_ZERO, 0.0, ()
            return (J_RAY, 1.0, self.d) if self.sector else (J_EYE, 1.0, ())
        x, y = z[0], z[1]
        on_arc = r * r - x * x - y * y <= ON_FACE * r * r
        d_lo = (-self.m_lo[1], self.m_lo[0])  # the rays' directions (sin b, cos b)
        d_hi = (self.m_hi[1], -self.m_hi[0])
        on_lo = self.m_lo[0] * x + self.m_lo[1] * y <= ON_FACE * r
        on_hi = self.two_planes and self.m_hi[0] * x + self.m_hi[1] * y <= ON_FACE * r
        if x * x + y * y <= (ON_FACE * r) ** 2 or ((on_lo or on_hi) and on_arc) or (on_lo and on_hi):
            return J_ZERO, 0.0, ()  # a corner, or the origin
        if on_lo or on_hi:  # on one ray (with one line of +-90 deg: the one on the point's side)
            return J_RAY, 1.0, d_lo if on_lo and d_lo[0] * x + d_lo[1] * y >= 0.0 else d_hi
        if on_arc:
            return J_TANGENT, 0.0, ()
        return J_EYE, 1.0, ()


def _gram(dirs: list[float], n: int, weight: list[float]) -> list[float]:
    """sum_a weight_a dirs_j[a] dirs_k[a] for j, k < n (row-major n x n)."""
    out = [0.0] * (n * n)
    for j in range(n):
        oj = 6 * j
        for k in range(j + 1):
            ok = 6 * k
            s = 0.0
            for a in range(6):
                s += weight[a] * dirs[oj + a] * dirs[ok + a]
            out[j * n + k] = s
            out[k * n + j] = s
    return out


class _Level:
    """The level problem in the arms' parameters z, flat: the wrench of each parameter (dirs[6 j + a]),
    the request less the fixed parts (base), F's Hessian (n x n, row-major), and the constraints c_j:

    * DISK       ca - z_i^2 - z_i+1^2      (ca = r^2; minus its Hessian: 2 on the two diagonal entries)
    * HALF_PLANE ca z_i + cb z_i+1          (ca, cb: the ray's inward normal)
    * LOW        z_i
    * HIGH       ca - z_i                   (ca = r)
    * HELD       bound_h - sum_rows res_a^2 (h = at[j]; res = base - sum_j z_j dirs_j; minus its Hessian
                 2 D_rows' D_rows, precomputed)
    """

    def __init__(self, arms: list[_Arm], cols: Sequence[Sequence[Sequence[float]]], un: Sequence[float],
                 inv_lam: Sequence[float], eps: float, held: Sequence[Held]) -> None:
        self.lam = [1.0 / x for x in inv_lam]
        self.eps = eps
        self.offsets: list[int] = []
        self.dirs: list[float] = []
        self.base = [float(x) for x in un]
        self.kind: list[int] = []
        self.at: list[int] = []
        self.ca: list[float] = []
        self.cb: list[float] = []
        self.fixed_reg = 0.0
        n = 0
        dirs = self.dirs
        for arm, arm_cols in zip(arms, cols, strict=True):
            self.offsets.append(n)
            for tan in arm.tangents():
                for a in range(6):
                    s = 0.0
                    for tk, c in zip(tan, arm_cols, strict=True):
                        s += tk * c[a]
                    dirs.append(s)
            for c, x in zip(arm_cols, arm.fixed, strict=False):  # (fixed is empty but for a FIXED arm)
                self.fixed_reg += x * x
                for a in range(6):
                    self.base[a] -= c[a] * x
            if arm.kind == PLANE:
                self._add(DISK, n, arm.r * arm.r, 0.0)
                self._add(HALF_PLANE, n, arm.m_lo[0], arm.m_lo[1])
                if arm.two_planes:
                    self._add(HALF_PLANE, n, arm.m_hi[0], arm.m_hi[1])
            elif arm.kind == LINE:
                self._add(LOW, n, 0.0, 0.0)
                self._add(HIGH, n, arm.r, 0.0)
            n += arm.k
        self.n = n
        lam = self.lam
        self.hess_f = _gram(dirs, n, lam)
        for j in range(n):
            self.hess_f[j * n + j] += eps
        self.held_rows = [list(rows) for rows, _ in held]
        self.held_bound = [float(b) for _, b in held]
        self.held_curv = []
        for rows, _ in held:
            weight = [2.0 if a in rows else 0.0 for a in range(6)]
            self.held_curv.append(_gram(dirs, n, weight))
        for h in range(len(held)):
            self._add(HELD, h, 0.0, 0.0)
        self.m = len(self.kind)

    def _add(self, kind: int, at: int, ca: float, cb: float) -> None:
        self.kind.append(kind)
        self.at.append(at)
        self.ca.append(ca)
        self.cb.append(cb)

    def residual(self, z: list[float]) -> list[float]:
        res = list(self.base)
        dirs = self.dirs
        for j in range(self.n):
            zj = z[j]
            o = 6 * j
            for a in range(6):
                res[a] -= dirs[o + a] * zj
        return res

    def objective(self, z: list[float], res: list[float]) -> float:
        s = 0.0
        for a in range(6):
            s += self.lam[a] * res[a] * res[a]
        reg = self.fixed_reg
        for x in z:
            reg += x * x
        return 0.5 * s + 0.5 * self.eps * reg

    def slacks(self, z: list[float], res: list[float]) -> list[float]:
        out = [0.0] * self.m
        for j in range(self.m):
            kind, i = self.kind[j], self.at[j]
            if kind == DISK:
                out[j] = self.ca[j] - z[i] * z[i] - z[i + 1] * z[i + 1]
            elif kind == HALF_PLANE:
                out[j] = self.ca[j] * z[i] + self.cb[j] * z[i + 1]
            elif kind == LOW:
                out[j] = z[i]
            elif kind == HIGH:
                out[j] = self.ca[j] - z[i]
            else:
                s = self.held_bound[i]
                for a in self.held_rows[i]:
                    s -= res[a] * res[a]
                out[j] = s
        return out

    def longest_step(self, z: list[float], res: list[float], c: list[float], dz: list[float]) -> float:
        """The step (in units of dz) at which a constraint reaches zero (inf if none does)."""
        best = math.inf
        dirs = self.dirs
        for j in range(self.m):
            kind, i = self.kind[j], self.at[j]
            if kind == DISK:  # |z + t dz|^2 = r^2
                dx, dy = dz[i], dz[i + 1]
                qa = dx * dx + dy * dy
                if qa > 0.0:
                    qb = 2.0 * (z[i] * dx + z[i + 1] * dy)
                    qc = min(-c[j], 0.0)
                    root = math.sqrt(qb * qb - 4.0 * qa * qc)  # the positive root, without cancellation
                    best = min(best, (-qb + root) / (2.0 * qa) if qb < 0.0 else -2.0 * qc / (qb + root)
                               if qb + root > 0.0 else 0.0)
                continue
            if kind == HELD:  # |res - t q|^2 = bound, q the wrench of the step on the held rows
                qq = rq = rr = 0.0
                for a in self.held_rows[i]:
                    q = 0.0
                    for p in range(self.n):
                        q += dz[p] * dirs[6 * p + a]
                    qq += q * q
                    rq += res[a] * q
                    rr += res[a] * res[a]
                if qq > 0.0:
                    rest = min(rr - self.held_bound[i], 0.0)
                    root = math.sqrt(rq * rq - qq * rest)  # the positive root, without cancellation
                    best = min(best, (rq + root) / qq if rq > 0.0 else -rest / (root - rq)
                               if root - rq > 0.0 else 0.0)
                continue
            if kind == HALF_PLANE:
                rate = self.ca[j] * dz[i] + self.cb[j] * dz[i + 1]
            elif kind == LOW:
                rate = dz[i]
            else:
                rate = -dz[i]
            if rate < 0.0:
                best = min(best, c[j] / -rate)
        return best


def _newton(prob: _Level, z: list[float], res: list[float], c: list[float], max_newton: int
            ) -> tuple[list[float], list[float], int, bool]:
    """The primal-dual path following from a strictly feasible z: (z, its residual, Newton steps,
    converged)."""
    n, m = prob.n, prob.m
    dirs, lam, eps = prob.dirs, prob.lam, prob.eps
    kinds, at, ca, cb = prob.kind, prob.at, prob.ca, prob.cb
    f = prob.objective(z, res)
    mu = max(f, 1e-12) / m
    lc = [mu / x for x in c]  # the constraints' multipliers, on the central path at mu
    g0 = [0.0] * m  # each constraint's gradient: its two (one) entries at at[j] (arm constraints)
    g1 = [0.0] * m
    held_grads = [[0.0] * n for _ in prob.held_rows]
    steps = 0
    alpha = 1.0
    converged = False
    while steps < max_newton:
        steps += 1
        grad = [0.0] * n  # of F
        for j in range(n):
            s = eps * z[j]
            o = 6 * j
            for a in range(6):
                s -= lam[a] * res[a] * dirs[o + a]
            grad[j] = s
        gap = 0.0
        for j in range(m):
            gap += lc[j] * c[j]
        mu = (SIGMA if alpha > 0.5 else 0.5) * gap / m
        hess = list(prob.hess_f)
        rhs = [-x for x in grad]  # -(grad F - sum (mu / c_j) grad c_j)
        dual_res = list(grad)  # grad F - sum l_j grad c_j
        for j in range(m):
            kind, i, lj, cj = kinds[j], at[j], lc[j], c[j]
            w, t = lj / cj, mu / cj
            if kind == HELD:
                gh = held_grads[i]
                curv = prob.held_curv[i]
                for p in range(n):
                    s = 0.0
                    for a in prob.held_rows[i]:
                        s += res[a] * dirs[6 * p + a]
                    gh[p] = 2.0 * s
                for p in range(n):
                    gp = gh[p]
                    rhs[p] += t * gp
                    dual_res[p] -= lj * gp
                    o = p * n
                    for q in range(n):
                        hess[o + q] += w * gp * gh[q] + lj * curv[o + q]
                continue
            if kind <= HALF_PLANE:  # DISK or HALF_PLANE: two entries
                if kind == DISK:
                    a0, a1 = -2.0 * z[i], -2.0 * z[i + 1]
                    hess[i * n + i] += 2.0 * lj
                    hess[(i + 1) * n + i + 1] += 2.0 * lj
                else:
                    a0, a1 = ca[j], cb[j]
                g0[j], g1[j] = a0, a1
                rhs[i] += t * a0
                rhs[i + 1] += t * a1
                dual_res[i] -= lj * a0
                dual_res[i + 1] -= lj * a1
                hess[i * n + i] += w * a0 * a0
                hess[i * n + i + 1] += w * a0 * a1
                hess[(i + 1) * n + i] += w * a0 * a1
                hess[(i + 1) * n + i + 1] += w * a1 * a1
            else:
                a0 = 1.0 if kind == LOW else -1.0
                g0[j] = a0
                rhs[i] += t * a0
                dual_res[i] -= lj * a0
                hess[i * n + i] += w
        big_res = big_grad = 0.0
        for p in range(n):
            big_res = max(big_res, abs(dual_res[p]))
            big_grad = max(big_grad, abs(grad[p]))
        if gap <= GAP * max(f, 1e-12) and big_res <= RESIDUAL * (1.0 + big_grad):
            converged = True
            break
        dz = solve_spd(hess, rhs)
        if not all(math.isfinite(x) for x in dz):
            break  # a barrier term swamped the system (a slack at rounding level): stop where it was
        alpha = min(1.0, TO_BOUNDARY * prob.longest_step(z, res, c, dz))
        dlc = [0.0] * m
        for j in range(m):
            kind, i = kinds[j], at[j]
            if kind == HELD:
                gh = held_grads[i]
                slope = 0.0
                for p in range(n):
                    slope += gh[p] * dz[p]
            elif kind <= HALF_PLANE:  # DISK or HALF_PLANE: two entries
                slope = g0[j] * dz[i] + g1[j] * dz[i + 1]
            else:
                slope = g0[j] * dz[i]
            d = (mu - lc[j] * slope) / c[j] - lc[j]
            dlc[j] = d
            if d < 0.0:
                alpha = min(alpha, TO_BOUNDARY * lc[j] / -d)
        z_new = [z[p] + alpha * dz[p] for p in range(n)]
        res_new = prob.residual(z_new)
        c_new = prob.slacks(z_new, res_new)
        if not min(c_new) > 0.0:
            break  # rounding at a boundary (the step keeps 1 % of the way to it): stop where it was
        z, res, c = z_new, res_new, c_new
        for j in range(m):
            lc[j] += alpha * dlc[j]
        f = prob.objective(z, res)
    return z, res, steps, converged


def solve_level(cols: Sequence[Sequence[Sequence[float]]], sets: Sequence[ArmSet], radii: Sequence[float],
                frozen: Sequence[Restriction | None], un: Sequence[float], inv_lam: Sequence[float],
                eps: float, start: Sequence[Sequence[float]], held: Sequence[Held] = (),
                toward: Sequence[Sequence[float]] | None = None, max_newton: int = MAX_NEWTON
                ) -> LevelSolution | None:
    """The level's minimiser from ``start`` (a point of K within every ``held`` level's bound), moved a
    little towards ``toward`` (a point strictly inside K and strictly within all but the newest held
    bound: the level above's start; without it, the centres of the sets) to be strictly inside; None
    where an arm is a half ball, or where no start strictly inside is found."""
    if any(arm.kind == HALF_BALL for arm in sets):
        return None
    arms = [_Arm(arm, r, fix, v, None if toward is None else toward[i])
            for i, (arm, r, fix, v) in enumerate(zip(sets, radii, frozen, start, strict=True))]
    prob = _Level(arms, cols, un, inv_lam, eps, held)
    z: list[float] = []
    z0 = z
    res = list(prob.base)
    steps = 0
    converged = True  # (nothing free to solve for)
    if prob.n:
        pull = PULL
        while True:  # strictly inside every set, and every held level strictly within its bound
            z = [x for arm in arms for x in arm.pulled(pull)]
            res = prob.residual(z)
            c = prob.slacks(z, res)
            if min(c) > 0.0:
                break
            if pull == 0.0:
                return None
            pull = pull * 0.1 if pull > 1e-9 else 0.0  # at last the start itself: an iterate of the level
            # above ends with its held levels a hair within their bounds, where any pull can cross one
        z0 = z
        z, res, steps, converged = _newton(prob, z, res, c, max_newton)
    vs, forms, starts = [], [], []
    for arm, off in zip(arms, prob.offsets, strict=True):
        zz = z[off:off + arm.k]
        vs.append(arm.point(zz))
        forms.append(arm.face(zz))
        starts.append(arm.point(z0[off:off + arm.k]))
    return LevelSolution(vs, [res[a] / inv_lam[a] for a in range(6)], forms, steps, converged, starts)
