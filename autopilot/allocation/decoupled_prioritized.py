"""Step 4 of the reversible-mapping allocation on paper 000's own structure, solved exactly and fast.

With every arm live and free (weak motors included) the prioritized problem of prioritized.py
splits: only the c_0 (vertical thrust) components act on Z, L, M and only the tilt components
(c_alpha, c_beta) act on X, Y, N, and every Z/L/M level comes before every X/Y/N level. So:
Z, L, M are solved exactly as a three-variable box problem over the c_0; then X, Y, N exactly within
the disks each arm's thrust leaves it (yaw in closed form; the rest closed-form candidates and a
short smoothed Newton solve on the dual). benchmarks/bench_allocation.py measures it against
scipy's SLSQP on the same prioritized problem (within 1 % of its error at the median, ~60x faster);
tests/test_allocation_optimum.py checks it against the optimiser. Plain floats per call; numpy only
in build().
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import product
from typing import NamedTuple

import numpy as np

from autopilot.allocation.arm_sets import HALF_BALL, ArmSet


class _Arm(NamedTuple):
    """One live arm in a structure: its variables v (k of them) give c = sum_j v_j basis_j."""

    rotor: int
    set: ArmSet
    basis: tuple[tuple[float, float, float], ...]  # k vectors in (c_alpha, c_beta, c_0)
    offset: int  # of its variables in v
    fixed_tilts: tuple[float, float] | None  # a fixed thrust direction's (alpha, beta)
    alpha: float  # a stuck alpha (SECTOR arms), NaN otherwise


# --- step 4 on paper 000's own structure ----------------------------------------------------------------

VERTICAL = (2, 3, 4)  # z l m: on this geometry the c_0 components alone act on them
HORIZONTAL = (0, 1, 5)  # x y n: the tilt components (c_alpha, c_beta) alone act on them
SECOND_LEVEL = 1e-6  # weight of the second vertical level (thrust) against the first (roll, pitch)
PIN = 1e-6  # Lam^-1 of the horizontal rows above the level being solved (prioritized.py's PIN)
BELOW = 1e-5  # weight of the horizontal rows below it (prioritized.py's BELOW)
NEWTON_TOL = 1e-8  # dual gradient (the residual it leaves, normalised units) per unit of request
NEWTON_BUDGET = 40  # Newton steps per solve of the horizontal part
WARM_STEPS = 4  # Newton steps from the previous call's dual before the continuation
CONTINUATION = 4  # decades of eps the continuation starts from
STAGE = 0.01  # eps from one stage of the continuation to the next
SHORT = 1e-3  # a horizontal level missing its rows by more than this (per unit of request) is short
MET = 1e-3  # m/s^2 or rad/s^2 on every axis: the request is met (and polished to exact)
APPROXIMATE = 0.05  # a smoothed answer missing by less than this is not taken as proof the request is short
RIM_STEPS = 12  # Newton steps of the exact solve with every arm on its rim
SMOOTH_START = 1e-3  # mu of the first smoothing stage, in units of the largest |A_i' y| at the start
SMOOTH_STAGE = 0.01  # mu from one stage to the next
SMOOTH_END = 1e-7  # mu of the last stage (units as SMOOTH_START)
SMOOTH_STEPS = 8  # Newton steps per smoothing stage
MU_FLOOR = 1e-12  # smallest smoothing (normalised units): below it |A_i' y| ~ 0 divides by zero
INSIDE = 0.99  # an arm of the smoothed solution below this of its disk's radius is inside it at the optimum
FREE, LOW, HIGH = 0, 1, 2
MET_STATE, SHORT_STATE, UNDECIDED = 0, 1, 2  # what DecoupledPrioritized.solve found


class DecoupledPrioritized:
    """Step 4 when every arm is live and free (a half ball each) on a geometry where the vertical
    components c_0 alone produce Z, L, M and the tilt components (c_alpha, c_beta) alone X, Y, N (paper
    000's: every d0 vertical, every arm in the plane of the centre of mass), and every level of Z, L, M
    comes before every level of X, Y, N (the default priorities). The lexicographic problem then splits:

    1. Z, L, M over c_0 alone, c_0,i in [0, R_i] (the projection of the half ball onto its axis, tilt
       components zero): a bounded least squares in three variables, roll and pitch at weight 1 and
       thrust at SECOND_LEVEL (two levels at most), strictly convex, so solved exactly by its KKT
       conditions: active-set steps over the faces of the box from the face of the clamped
       unconstrained solution (the inverse of every face's Hessian precomputed), all 27 if they cycle.
    2. X, Y, N over the tilt components, each arm's in the disk of radius sqrt(R_i^2 - c_0,i^2) that the
       c_0 of step 1 leaves. A request these cannot meet (the case that matters: it is what the old
       path spent its null-space search and prioritized.py's solver on) is solved exactly, without the
       tie-break, through the dual D0(y) = y'u - 1/2 y' Lam^-1 y - sum_i rho_i |A_i' y| in three numbers
       (yaw first: met or not is a closed form, then X, Y with yaw held as an equality, Lam^-1 = 0):
       at the optimum at most one arm is inside its disk (two would need a zero residual), so
       (a) each arm in turn as the inside one: A_j' y = 0 puts y on a line, t in closed form, valid if
       arm j fits in its disk; (b) else every arm on its rim, where D0 is smooth: one stage of an
       interior-point path (rho |s| smoothed to rho sqrt(|s|^2 + mu^2)) brings y near the optimum, Newton
       on D0 finishes; (c) if an arm stays inside, the path down to mu = SMOOTH_END (the answer ~mu off,
       kept only if it misses by more than APPROXIMATE). What is met, or not found, takes the general
       route: the minimum-norm tilt components if they fit, else prioritized.py's dual semismooth
       Newton, level by level, on disks in three dual variables, with its eps tie-break and continuation.
    The split is exact: the rows of step 2 do not see c_0, those of step 1 do not see the tilts, and
    a smaller c_0 only widens the disks, so the tie-break of step 1 (towards small thrust) is the one
    the lower levels want. Checked against SLSQP on the unsplit 9-variable problem
    (tests/test_allocation_optimum.py, benchmarks/bench_allocation.py). Plain floats per call.
    """

    def __init__(self, a: np.ndarray, arms: list[_Arm], f_max: float, row_scale: Sequence[float],
                 levels: tuple[int, ...]) -> None:
        scaled = np.diag(row_scale) @ a * f_max  # rows in accelerations, variables in units of f_max
        self.f_max = f_max
        self.row_scale = tuple(row_scale)
        self.n = n = len(arms)
        self.offsets = [arm.offset for arm in arms]
        top = min(levels[r] for r in VERTICAL)
        w = [1.0 if levels[r] == top else SECOND_LEVEL for r in VERTICAL]
        m_v = scaled[list(VERTICAL)][:, [o + 2 for o in self.offsets]]  # 3 x n
        hess = m_v.T @ np.diag(w) @ m_v
        hess = hess + 1e-12 * float(np.trace(hess)) * np.eye(n)  # tie-break towards small c_0
        self.v_hess = [[float(x) for x in row] for row in hess]
        self.v_grad_rows = [tuple(float(x) for x in row) for row in m_v.T @ np.diag(w)]  # g = these . u_v
        self.v_rows = [tuple(float(x) for x in row) for row in m_v]
        self.face_inverse: dict[int, list[list[float]]] = {}
        for mask in range(1, 1 << n):  # bit j: variable j free
            free = [j for j in range(n) if mask >> j & 1]
            self.face_inverse[mask] = [[float(x) for x in row] for row in np.linalg.inv(hess[np.ix_(free, free)])]
        self.faces = list(product((FREE, LOW, HIGH), repeat=n))
        self.h_levels = [levels[r] for r in HORIZONTAL]
        self.h_order = sorted(set(self.h_levels))
        h = scaled[list(HORIZONTAL)]
        self.cols = [((float(h[0, o]), float(h[1, o]), float(h[2, o])),
                      (float(h[0, o + 1]), float(h[1, o + 1]), float(h[2, o + 1]))) for o in self.offsets]
        grams = [h[:, [o, o + 1]] @ h[:, [o, o + 1]].T for o in self.offsets]
        self.grams = [[float(x) for x in g.ravel()] for g in grams]
        trace = sum(float(np.trace(g)) for g in grams)
        self.eps = 1e-6 * trace / 3.0 if trace > 0.0 else 1.0
        tilt_cols = [o + j for o in self.offsets for j in (0, 1)]
        pinv = np.linalg.pinv(h[:, tilt_cols])  # 2n x 3: the minimum-norm tilt components for X, Y, N
        self.h_pinv = [tuple(float(x) for x in row) for row in pinv]

    @staticmethod
    def build(a: np.ndarray, arms: list[_Arm], n_arms: int, f_max: float, row_scale: Sequence[float],
              levels: tuple[int, ...]) -> DecoupledPrioritized | None:
        """The split solver of this structure, or None where it does not split (then prioritized.py)."""
        if len(arms) != n_arms or any(arm.set.kind != HALF_BALL for arm in arms):
            return None
        if max(levels[r] for r in VERTICAL) >= min(levels[r] for r in HORIZONTAL):
            return None
        if len({levels[r] for r in VERTICAL}) > 2:
            return None
        scaled = np.diag(row_scale) @ a
        tilt_cols = [o + j for arm in arms for o in (arm.offset,) for j in (0, 1)]
        c0_cols = [arm.offset + 2 for arm in arms]
        size = float(np.max(np.abs(scaled)))
        if (np.max(np.abs(scaled[list(VERTICAL)][:, tilt_cols])) > 1e-9 * size
                or np.max(np.abs(scaled[list(HORIZONTAL)][:, c0_cols])) > 1e-9 * size):
            return None
        if np.linalg.matrix_rank(scaled[list(VERTICAL)][:, c0_cols]) < min(3, len(arms)):
            return None
        return DecoupledPrioritized(a, arms, f_max, row_scale, levels)

    # --- step 1: Z, L, M over the box of c_0 ------------------------------------------------------------

    def _face(self, face: tuple[int, ...], g: list[float], hi: list[float], tol: float
              ) -> tuple[list[float], tuple[int, ...] | None, float]:
        """The minimiser on one face of the box (its free variables unconstrained, the others at their
        bound), clipped into the box; None if it satisfies the KKT conditions (the unique minimiser),
        else the face an active-set step goes to; and 1/2 c'Hc - g'c."""
        n = self.n
        hess = self.v_hess
        c = [hi[j] if kind == HIGH else 0.0 for j, kind in enumerate(face)]
        free = [j for j in range(n) if face[j] == FREE]
        if free:
            mask = 0
            for j in free:
                mask |= 1 << j
            rhs = [g[j] - sum(hess[j][k] * c[k] for k in range(n) if face[k] != FREE) for j in free]
            inv = self.face_inverse[mask]
            for r, j in enumerate(free):
                c[j] = sum(inv[r][q] * rhs[q] for q in range(len(free)))
        nxt = list(face)
        kkt = True
        for j in free:
            if c[j] < -tol or c[j] > hi[j] + tol:
                kkt = False
                nxt[j] = LOW if c[j] < 0.0 else HIGH
            c[j] = min(max(c[j], 0.0), hi[j])
        grad = [sum(hess[j][k] * c[k] for k in range(n)) - g[j] for j in range(n)]
        if kkt:
            for j, kind in enumerate(face):
                if (kind == LOW and grad[j] < -tol) or (kind == HIGH and grad[j] > tol):
                    kkt = False
                    nxt[j] = FREE
        f = sum(c[j] * (0.5 * (grad[j] + g[j]) - g[j]) for j in range(n))
        return c, None if kkt else tuple(nxt), f

    def _vertical(self, un: list[float], hi: list[float]) -> list[float]:
        n = self.n
        g = [r[0] * un[2] + r[1] * un[3] + r[2] * un[4] for r in self.v_grad_rows]
        tol = 1e-9 * (1.0 + max(abs(x) for x in g))
        inv_all = self.face_inverse[(1 << n) - 1]
        c_u = [sum(row[k] * g[k] for k in range(n)) for row in inv_all]
        face = tuple(LOW if c < 0.0 else HIGH if c > h else FREE for c, h in zip(c_u, hi, strict=True))
        if face == (FREE,) * n:
            return c_u
        seen = set()
        while face not in seen:  # active-set steps from the face of the clamped unconstrained solution
            seen.add(face)
            c, nxt, _ = self._face(face, g, hi, tol)
            if nxt is None:
                return c
            face = nxt
        best, best_f = c, math.inf  # a cycle: every face (27), the KKT one or the best
        for face in self.faces:
            c, nxt, f = self._face(face, g, hi, tol)
            if nxt is None:
                return c
            if f < best_f:
                best, best_f = c, f
        return best

    # --- step 2: X, Y, N over the disks -----------------------------------------------------------------

    def _primal(self, y: list[float], rho: list[float], frozen: list[list[float] | None], eps: float
                ) -> tuple[list[list[float]], list[tuple[float, tuple[float, float] | None]], float]:
        """v_i(y) = proj_disk_i(A_i' y / eps); per arm (k, q): k = 1 inside its disk (q None), k = rho / |p|
        on its rim (q the unit direction), k = 0 frozen; and sum_i h_i(A_i' y)."""
        inv_eps = 1.0 / eps
        y0, y1, y2 = y
        vs = []
        jacs: list[tuple[float, tuple[float, float] | None]] = []
        h = 0.0
        for (c0, c1), r, fix in zip(self.cols, rho, frozen, strict=True):
            s0 = c0[0] * y0 + c0[1] * y1 + c0[2] * y2
            s1 = c1[0] * y0 + c1[1] * y1 + c1[2] * y2
            if fix is not None:
                v0, v1 = fix
                jacs.append((0.0, None))
            else:
                p0, p1 = s0 * inv_eps, s1 * inv_eps
                nrm = math.hypot(p0, p1)
                if nrm <= r:
                    v0, v1 = p0, p1
                    jacs.append((1.0, None))
                else:
                    k = r / nrm
                    v0, v1 = p0 * k, p1 * k
                    jacs.append((k, (p0 / nrm, p1 / nrm)))
            h += s0 * v0 + s1 * v1 - 0.5 * eps * (v0 * v0 + v1 * v1)
            vs.append([v0, v1])
        return vs, jacs, h

    def _wrench(self, vs: list[list[float]]) -> list[float]:
        a0 = a1 = a2 = 0.0
        for (c0, c1), (v0, v1) in zip(self.cols, vs, strict=True):
            a0 += c0[0] * v0 + c1[0] * v1
            a1 += c0[1] * v0 + c1[1] * v1
            a2 += c0[2] * v0 + c1[2] * v1
        return [a0, a1, a2]

    def _hessian(self, jacs: list[tuple[float, tuple[float, float] | None]], inv_lam: list[float], eps: float
                 ) -> list[float]:
        """Lam^-1 + sum_i A_i J_i A_i' / eps (3 x 3, row-major); J_i = I or k (I - q q')."""
        hess = [0.0] * 9
        for (k, q), gram, (c0, c1) in zip(jacs, self.grams, self.cols, strict=True):
            if k == 0.0:
                continue
            if q is None:
                for a in range(9):
                    hess[a] += gram[a]
            else:
                w = (q[0] * c0[0] + q[1] * c1[0], q[0] * c0[1] + q[1] * c1[1], q[0] * c0[2] + q[1] * c1[2])
                for a in range(3):
                    for b in range(3):
                        hess[3 * a + b] += k * (gram[3 * a + b] - w[a] * w[b])
        inv_eps = 1.0 / eps
        for a in range(9):
            hess[a] *= inv_eps
        for a in range(3):
            hess[4 * a] += inv_lam[a]
        return hess

    @staticmethod
    def _solve3(h: list[float], g: list[float]) -> list[float]:
        """h x = g for a symmetric positive definite 3 x 3 h (Cholesky)."""
        l00 = math.sqrt(max(h[0], 1e-300))
        l10 = h[3] / l00
        l20 = h[6] / l00
        l11 = math.sqrt(max(h[4] - l10 * l10, 1e-300))
        l21 = (h[7] - l20 * l10) / l11
        l22 = math.sqrt(max(h[8] - l20 * l20 - l21 * l21, 1e-300))
        z0 = g[0] / l00
        z1 = (g[1] - l10 * z0) / l11
        z2 = (g[2] - l20 * z0 - l21 * z1) / l22
        x2 = z2 / l22
        x1 = (z1 - l21 * x2) / l11
        x0 = (z0 - l10 * x1 - l20 * x2) / l00
        return [x0, x1, x2]

    def _dual(self, y: list[float], un: list[float], inv_lam: list[float], h: float) -> float:
        return sum(y[a] * (un[a] - 0.5 * inv_lam[a] * y[a]) for a in range(3)) - h

    def _newton(self, un: list[float], inv_lam: list[float], y: list[float], rho: list[float],
                frozen: list[list[float] | None], eps: float, max_it: int
                ) -> tuple[list[float], list[list[float]], list[tuple[float, tuple[float, float] | None]], int, bool]:
        """Maximise one level's dual D(y) = y'u - 1/2 y' Lam^-1 y - sum_i h_i(A_i' y) (prioritized.py)."""
        vs, jacs, h = self._primal(y, rho, frozen, eps)
        d_val = self._dual(y, un, inv_lam, h)
        tol = NEWTON_TOL * (1.0 + max(abs(x) for x in un))
        it = 0
        converged = False
        while it < max_it:
            av = self._wrench(vs)
            g = [un[a] - av[a] - inv_lam[a] * y[a] for a in range(3)]
            if max(abs(x) for x in g) <= tol:
                converged = True
                break
            it += 1
            step = self._solve3(self._hessian(jacs, inv_lam, eps), g)
            slope = g[0] * step[0] + g[1] * step[1] + g[2] * step[2]
            if not slope > 0.0:
                break
            t = 1.0
            accepted = False
            for _ in range(5):
                yt = [y[a] + t * step[a] for a in range(3)]
                vs_t, jacs_t, h_t = self._primal(yt, rho, frozen, eps)
                d_t = self._dual(yt, un, inv_lam, h_t)
                if d_t >= d_val + 1e-4 * t * slope:
                    accepted = True
                    break
                t *= 0.5
            if not accepted:  # the upper curvature (every J = I): its model lies below D, so it ascends
                upper = self._hessian([(1.0, None)] * self.n, inv_lam, eps)
                step = self._solve3(upper, g)
                yt = [y[a] + step[a] for a in range(3)]
                vs_t, jacs_t, h_t = self._primal(yt, rho, frozen, eps)
                d_t = self._dual(yt, un, inv_lam, h_t)
            if not d_t > d_val:
                break
            y, vs, jacs, d_val = yt, vs_t, jacs_t, d_t
        return y, vs, jacs, it, converged

    def _level(self, un: list[float], inv_lam: list[float], y_warm: list[float] | None, y_cold: list[float],
               rho: list[float], frozen: list[list[float] | None], budget: int
               ) -> tuple[list[float], list[list[float]], list[tuple[float, tuple[float, float] | None]], int]:
        """One level: Newton from the previous call's dual; failing that, by continuation in eps from
        CONTINUATION decades above it. A tiny eps makes an arm inside its disk a slab of width ~eps of the
        dual space, which Newton from outside overshoots; from a larger eps each stage starts close."""
        total = 0
        if y_warm is not None:
            y, vs, jacs, it, ok = self._newton(un, inv_lam, y_warm, rho, frozen, self.eps, min(WARM_STEPS, budget))
            total += it
            if ok or total >= budget:
                return y, vs, jacs, total
        scale = 10.0 ** CONTINUATION
        y = y_cold
        while True:
            y, vs, jacs, it, ok = self._newton(un, inv_lam, y, rho, frozen, self.eps * scale, budget - total)
            total += it
            if scale <= 1.0 or total >= budget:
                return y, vs, jacs, total
            step = max(STAGE, 1.0 / scale)
            scale *= step
            y = [x * step for x in y]  # the same A' y / eps: every arm where the stage above left it

    def _horizontal(self, un: list[float], rho: list[float], warm: list[list[float]] | None
                    ) -> tuple[list[list[float]], list[list[float]], int]:
        targets = list(un)
        frozen: list[list[float] | None] = [None] * self.n
        vs: list[list[float]] = [[0.0, 0.0] for _ in range(self.n)]
        duals: list[list[float]] = []
        tol = SHORT * (1.0 + max(abs(x) for x in un))
        total = 0
        levels = self.h_levels
        y_prev = [0.0, 0.0, 0.0]
        for k, lev in enumerate(self.h_order):
            inv_lam = [PIN if levels[a] < lev else 1.0 if levels[a] == lev else 1.0 / BELOW for a in range(3)]
            y_warm = list(warm[k]) if warm is not None and len(warm) > k else None
            y, vs_new, jacs, it = self._level(targets, inv_lam, y_warm, list(y_prev), rho, frozen,
                                              NEWTON_BUDGET - total)
            total += it
            av = self._wrench(vs_new)
            if k > 0 and any(abs(targets[a] - av[a]) > tol for a in range(3) if levels[a] < lev):
                duals.append(y_prev)  # the levels above lost what they had: keep their solution
                break
            vs = vs_new
            duals.append(y)
            y_prev = y
            short = False
            for a in range(3):
                if levels[a] == lev:
                    short = short or abs(targets[a] - av[a]) > tol
                    targets[a] = av[a]
            if total >= NEWTON_BUDGET:
                break
            if not short and all(abs(targets[a] - av[a]) <= tol for a in range(3) if levels[a] > lev):
                break  # the levels below are met as well
            if short:  # what the level left on the rims stays there for the levels below
                for i, (_, q) in enumerate(jacs):
                    if q is not None and frozen[i] is None:
                        frozen[i] = vs[i]
        return vs, duals, total

    # --- step 2 without the tie-break, for a request that cannot be met -------------------------------------

    def _support(self, y: list[float], inv_lam: list[float], un: list[float], rho: list[float]
                 ) -> tuple[float, list[tuple[float, float]], list[float]]:
        """D0(y) = y'u - 1/2 y' Lam^-1 y - sum_i rho_i |A_i' y| (the dual without eps), each arm's A_i' y."""
        y0, y1, y2 = y
        d = y0 * un[0] + y1 * un[1] + y2 * un[2] - 0.5 * (inv_lam[0] * y0 * y0 + inv_lam[1] * y1 * y1
                                                         + inv_lam[2] * y2 * y2)
        ss = []
        nrm = []
        for (c0, c1), r in zip(self.cols, rho, strict=True):
            s0 = c0[0] * y0 + c0[1] * y1 + c0[2] * y2
            s1 = c1[0] * y0 + c1[1] * y1 + c1[2] * y2
            n = math.hypot(s0, s1)
            d -= r * n
            ss.append((s0, s1))
            nrm.append(n)
        return d, ss, nrm

    def _candidate(self, j: int, inv_lam: list[float], un: list[float], rho: list[float], size: float
                   ) -> tuple[list[float], list[list[float]] | None]:
        """The optimum if arm j is the one inside its disk: then A_j' y = 0, y = t z on a line, and D0 along
        it is a concave quadratic with a kink at 0: t in closed form; arm j takes what the rims leave,
        which is valid when it fits in its disk. Returns (y, arm variables or None)."""
        (a0, a1) = self.cols[j]
        z = [a0[1] * a1[2] - a0[2] * a1[1], a0[2] * a1[0] - a0[0] * a1[2], a0[0] * a1[1] - a0[1] * a1[0]]
        zn = math.sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2])
        curv = inv_lam[0] * z[0] * z[0] + inv_lam[1] * z[1] * z[1] + inv_lam[2] * z[2] * z[2]
        if zn == 0.0 or curv <= 1e-12 * zn * zn:
            return [0.0, 0.0, 0.0], None
        zu = z[0] * un[0] + z[1] * un[1] + z[2] * un[2]
        others = 0.0
        for i, ((c0, c1), r) in enumerate(zip(self.cols, rho, strict=True)):
            if i != j:
                others += r * math.hypot(c0[0] * z[0] + c0[1] * z[1] + c0[2] * z[2],
                                         c1[0] * z[0] + c1[1] * z[1] + c1[2] * z[2])
        t = max(abs(zu) - others, 0.0) / curv
        if t == 0.0:
            return [0.0, 0.0, 0.0], None
        t = math.copysign(t, zu)
        y = [t * z[0], t * z[1], t * z[2]]
        rest = [un[a] - inv_lam[a] * y[a] for a in range(3)]
        vs: list[list[float]] = []
        for i, ((c0, c1), r) in enumerate(zip(self.cols, rho, strict=True)):
            if i == j or r == 0.0:
                vs.append([0.0, 0.0])
                continue
            s0 = c0[0] * y[0] + c0[1] * y[1] + c0[2] * y[2]
            s1 = c1[0] * y[0] + c1[1] * y[1] + c1[2] * y[2]
            n = math.hypot(s0, s1)
            if n <= 1e-12 * abs(t) * zn:
                return y, None  # a second arm inside: not this case
            v = [r * s0 / n, r * s1 / n]
            vs.append(v)
            for a in range(3):
                rest[a] -= c0[a] * v[0] + c1[a] * v[1]
        # arm j: A_j v = rest (consistent at the optimal t), by its 2 x 2 normal equations
        g00 = a0[0] * a0[0] + a0[1] * a0[1] + a0[2] * a0[2]
        g01 = a0[0] * a1[0] + a0[1] * a1[1] + a0[2] * a1[2]
        g11 = a1[0] * a1[0] + a1[1] * a1[1] + a1[2] * a1[2]
        b0 = a0[0] * rest[0] + a0[1] * rest[1] + a0[2] * rest[2]
        b1 = a1[0] * rest[0] + a1[1] * rest[1] + a1[2] * rest[2]
        det = g00 * g11 - g01 * g01
        if det <= 1e-12 * g00 * g11:
            return y, None
        v0 = (g11 * b0 - g01 * b1) / det
        v1 = (g00 * b1 - g01 * b0) / det
        miss = max(abs(a0[a] * v0 + a1[a] * v1 - rest[a]) for a in range(3))
        if miss > 1e-9 * size or math.hypot(v0, v1) > rho[j] * (1.0 + 1e-9):
            return y, None
        vs[j] = [v0, v1]
        return y, vs

    def _rims(self, inv_lam: list[float], un: list[float], rho: list[float], y: list[float], size: float
              ) -> list[list[float]] | None:
        """The optimum with every arm on its rim: Newton on D0, smooth where no A_i' y vanishes, from y
        (the best of the candidates). None when it does not converge there."""
        d_val, ss, nrm = self._support(y, inv_lam, un, rho)
        tol = 1e-10 * size
        for _ in range(RIM_STEPS):
            if any(n <= 0.0 < r for r, n in zip(rho, nrm, strict=True)):
                return None
            g0, g1, g2 = un[0] - inv_lam[0] * y[0], un[1] - inv_lam[1] * y[1], un[2] - inv_lam[2] * y[2]
            h00 = h01 = h02 = h11 = h12 = h22 = 0.0
            for (c0, c1), r, (s0, s1), n in zip(self.cols, rho, ss, nrm, strict=True):
                if r == 0.0:
                    continue
                q0, q1 = s0 / n, s1 / n
                g0 -= r * (c0[0] * q0 + c1[0] * q1)
                g1 -= r * (c0[1] * q0 + c1[1] * q1)
                g2 -= r * (c0[2] * q0 + c1[2] * q1)
                k = r / n  # the curvature of rho |s| across the direction of s
                w0, w1, w2 = c1[0] * q0 - c0[0] * q1, c1[1] * q0 - c0[1] * q1, c1[2] * q0 - c0[2] * q1
                h00 += k * w0 * w0
                h01 += k * w0 * w1
                h02 += k * w0 * w2
                h11 += k * w1 * w1
                h12 += k * w1 * w2
                h22 += k * w2 * w2
            g = [g0, g1, g2]
            if max(abs(g0), abs(g1), abs(g2)) <= tol:
                return [[r * s0 / n, r * s1 / n] if r > 0.0 else [0.0, 0.0]
                        for r, (s0, s1), n in zip(rho, ss, nrm, strict=True)]
            ridge = 1e-12 * (h00 + h11 + h22) + 1e-300
            hess = [h00 + inv_lam[0] + ridge, h01, h02, h01, h11 + inv_lam[1] + ridge, h12, h02, h12,
                    h22 + inv_lam[2] + ridge]
            step = self._solve3(hess, g)
            cap = 2.0 * (math.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]) + size)
            norm = math.sqrt(step[0] * step[0] + step[1] * step[1] + step[2] * step[2])
            if norm > cap:  # a nearly flat direction (yaw held exactly): a trust region of the size of y
                step = [x * cap / norm for x in step]
            slope = g[0] * step[0] + g[1] * step[1] + g[2] * step[2]
            if not slope > 0.0:
                return None
            t = 1.0
            for _ in range(10):
                yt = [y[a] + t * step[a] for a in range(3)]
                d_t, ss_t, nrm_t = self._support(yt, inv_lam, un, rho)
                if d_t >= d_val + 1e-4 * t * slope:
                    break
                t *= 0.5
            else:
                return None
            y, d_val, ss, nrm = yt, d_t, ss_t, nrm_t
        return None

    def _smoothed(self, inv_lam: list[float], un: list[float], rho: list[float], y: list[float], mu: float
                  ) -> list[float]:
        """Newton on D_mu(y) = y'u - 1/2 y' Lam^-1 y - sum_i rho_i sqrt(|A_i' y|^2 + mu^2), smooth and
        strictly concave, from y; a few steps (the next stage or the exact Newton finishes)."""
        mu2 = max(mu * mu, MU_FLOOR * MU_FLOOR)  # a request of 1e-200 would make mu 0 and |A' y| 0: no 0 / 0
        arms = [(c0, c1, r) for (c0, c1), r in zip(self.cols, rho, strict=True) if r > 0.0]
        u0, u1, u2 = un
        l0, l1, l2 = inv_lam
        sqrt = math.sqrt

        def value(y0: float, y1: float, y2: float) -> float:
            d = y0 * (u0 - 0.5 * l0 * y0) + y1 * (u1 - 0.5 * l1 * y1) + y2 * (u2 - 0.5 * l2 * y2)
            for c0, c1, r in arms:
                s0 = c0[0] * y0 + c0[1] * y1 + c0[2] * y2
                s1 = c1[0] * y0 + c1[1] * y1 + c1[2] * y2
                d -= r * sqrt(s0 * s0 + s1 * s1 + mu2)
            return d

        d_val = value(*y)
        for _ in range(SMOOTH_STEPS):
            y0, y1, y2 = y
            g0, g1, g2 = u0 - l0 * y0, u1 - l1 * y1, u2 - l2 * y2
            h00, h01, h02, h11, h12, h22 = l0, 0.0, 0.0, l1, 0.0, l2
            for c0, c1, r in arms:
                a0, a1, a2 = c0
                b0, b1, b2 = c1
                s0 = a0 * y0 + a1 * y1 + a2 * y2
                s1 = b0 * y0 + b1 * y1 + b2 * y2
                q2 = s0 * s0 + s1 * s1 + mu2
                k = r / sqrt(q2)
                g0 -= k * (a0 * s0 + b0 * s1)
                g1 -= k * (a1 * s0 + b1 * s1)
                g2 -= k * (a2 * s0 + b2 * s1)
                # k A (I - s s' / q2) A' = k (A A' - (A s)(A s)' / q2)
                w0, w1, w2 = a0 * s0 + b0 * s1, a1 * s0 + b1 * s1, a2 * s0 + b2 * s1
                kq = k / q2
                h00 += k * (a0 * a0 + b0 * b0) - kq * w0 * w0
                h01 += k * (a0 * a1 + b0 * b1) - kq * w0 * w1
                h02 += k * (a0 * a2 + b0 * b2) - kq * w0 * w2
                h11 += k * (a1 * a1 + b1 * b1) - kq * w1 * w1
                h12 += k * (a1 * a2 + b1 * b2) - kq * w1 * w2
                h22 += k * (a2 * a2 + b2 * b2) - kq * w2 * w2
            g = [g0, g1, g2]
            hess = [h00, h01, h02, h01, h11, h12, h02, h12, h22]
            step = self._solve3(hess, g)
            slope = g[0] * step[0] + g[1] * step[1] + g[2] * step[2]
            if not slope > 1e-30:
                break
            t = 1.0
            for _ in range(20):
                yt = [y[0] + t * step[0], y[1] + t * step[1], y[2] + t * step[2]]
                d_t = value(*yt)
                if d_t >= d_val + 1e-4 * t * slope:
                    break
                t *= 0.5
            else:
                break
            y, d_val = yt, d_t
            if t == 1.0 and slope <= 1e-6 * abs(d_val):
                break  # converged for this stage
        return y

    def _smoothed_point(self, inv_lam: list[float], un: list[float], rho: list[float], y: list[float], mu: float,
                        size: float) -> list[list[float]] | None:
        """The arm variables rho_i s_i / sqrt(|s_i|^2 + mu^2) of a smoothed stage's dual, if its gradient
        (the residual it leaves beyond Lam^-1 y) is below SHORT of the request's size."""
        vs = []
        g = [un[a] - inv_lam[a] * y[a] for a in range(3)]
        for (c0, c1), r in zip(self.cols, rho, strict=True):
            s0 = c0[0] * y[0] + c0[1] * y[1] + c0[2] * y[2]
            s1 = c1[0] * y[0] + c1[1] * y[1] + c1[2] * y[2]
            k = r / math.sqrt(s0 * s0 + s1 * s1 + mu * mu)
            v = [k * s0, k * s1]
            vs.append(v)
            for a in range(3):
                g[a] -= c0[a] * v[0] + c1[a] * v[1]
        return vs if max(abs(x) for x in g) <= 1e-6 * size else None

    def _short_level(self, inv_lam: list[float], un: list[float], rho: list[float]
                     ) -> tuple[list[list[float]] | None, bool]:
        """The exact optimum of one level whose request cannot be met (no tie-break needed: every arm on
        its rim but at most one), or None (met, or not found: the caller takes the eps path); and whether
        it is exact (False: a smoothed stage's interior point, ~mu off)."""
        size = 1.0 + max(abs(x) for x in un)
        best_y: list[float] | None = None
        best_d = -math.inf
        for j in range(self.n):
            y, vs = self._candidate(j, inv_lam, un, rho, size)
            if vs is not None:
                return vs, True
            d, _, _ = self._support(y, inv_lam, un, rho)
            if y != [0.0, 0.0, 0.0] and d > best_d:
                best_y, best_d = y, d
        if best_y is None:  # every line through 0: nothing pulls any arm off 0 enough (met, or nearly)
            best_y = [un[a] / max(inv_lam[a], 1.0) for a in range(3)]
        if not best_d > 0.0 and best_d != -math.inf:
            return None, False  # D0 <= 0 = D0(0) along every line: most likely met
        # a path to it that Newton can follow: D0 with each arm's rho |s| smoothed to rho sqrt(|s|^2 + mu^2)
        # (an interior-point path: every arm strictly inside its disk). One stage brings y near the
        # optimum; if there every arm is on its rim, Newton on D0 itself finishes (exact); otherwise mu goes
        # down by SMOOTH_STAGE a stage to SMOOTH_END and the interior point is the answer, ~mu off.
        scale = max((math.hypot(sum(a * b for a, b in zip(c0, best_y, strict=True)),
                                sum(a * b for a, b in zip(c1, best_y, strict=True)))
                     for (c0, c1), r in zip(self.cols, rho, strict=True) if r > 0.0), default=0.0)
        scale = scale if scale > 0.0 else size
        mu = SMOOTH_START * scale
        best_y = self._smoothed(inv_lam, un, rho, best_y, mu)
        point = self._smoothed_point(inv_lam, un, rho, best_y, mu, size)
        if point is None or all(math.hypot(v[0], v[1]) >= INSIDE * r for v, r in zip(point, rho, strict=True)):
            vs = self._rims(inv_lam, un, rho, best_y, size)  # every arm on its rim: the exact optimum
            if vs is not None:
                return vs, True
        while mu > SMOOTH_END * scale:
            mu *= SMOOTH_STAGE
            best_y = self._smoothed(inv_lam, un, rho, best_y, mu)
        return self._smoothed_point(inv_lam, un, rho, best_y, mu, size), False

    def _horizontal_short(self, un: list[float], rho: list[float]) -> tuple[list[list[float]] | None, bool]:
        """Step 2 for a request it cannot meet, without eps (exact), where the horizontal levels are N
        above X, Y (the default) or X, Y, N together; None: met, or another layout (the eps path)."""
        lx, ly, ln = self.h_levels
        if lx != ly or ln > lx:
            return None, False
        if ln == lx:
            return self._short_level([1.0, 1.0, 1.0], un, rho)
        n_max = 0.0
        for (c0, c1), r in zip(self.cols, rho, strict=True):
            n_max += r * math.hypot(c0[2], c1[2])
        if abs(un[2]) > n_max:  # yaw cannot be met: every arm on its rim, at full yaw moment
            out = []
            for (c0, c1), r in zip(self.cols, rho, strict=True):
                n = math.hypot(c0[2], c1[2])
                if n == 0.0:
                    return None, False  # an arm with no yaw moment is free for X, Y: the eps path
                out.append([math.copysign(r, un[2]) * c0[2] / n, math.copysign(r, un[2]) * c1[2] / n])
            return out, True
        return self._short_level([1.0, 1.0, 0.0], un, rho)  # yaw held exactly (an equality: Lam^-1 = 0)

    # --- contract ---------------------------------------------------------------------------------------

    def solve(self, u: tuple[float, ...], radii: list[float], warm: list[list[float]] | None, quick: bool = False
              ) -> tuple[list[float], list[list[float]] | None, int, int]:
        """Arm variables v (physical units, the plan's order) for the request u; the horizontal duals to
        warm-start the next call with; Newton steps; MET (v meets the request within MET), SHORT (v is the
        prioritized optimum of a request that cannot be met) or, with ``quick`` (no eps path),
        UNDECIDED: the request may be met, and v is not the answer."""
        s = self.row_scale
        f = self.f_max
        un = [x * k for x, k in zip(u, s, strict=True)]
        hi = [r / f for r in radii]
        c0 = self._vertical(un, hi)
        rho = [math.sqrt(max(h * h - c * c, 0.0)) for h, c in zip(hi, c0, strict=True)]
        un_h = [un[0], un[1], un[5]]
        vs, exact = self._horizontal_short(un_h, rho)
        if vs is not None and not exact and self._miss(vs, c0, un) <= APPROXIMATE:
            vs = None  # an interior point this close to meeting the request may be ~mu from meeting it
        if vs is None:  # met, perhaps: the minimum-norm tilt components, if they fit, are the answer
            p = [r[0] * un_h[0] + r[1] * un_h[1] + r[2] * un_h[2] for r in self.h_pinv]
            if all(math.hypot(p[2 * i], p[2 * i + 1]) <= r for i, r in enumerate(rho)):
                vs = [[p[2 * i], p[2 * i + 1]] for i in range(self.n)]
        steps = 0
        if vs is not None:
            state = MET_STATE if self._miss(vs, c0, un) <= MET else SHORT_STATE
            if quick and state == MET_STATE:
                return [], warm, 0, UNDECIDED  # met: the caller's null-space search first
        else:
            vertical_met = max(abs(sum(x * y for x, y in zip(row, c0, strict=True)) - un[r])
                               for r, row in zip((2, 3, 4), self.v_rows, strict=True)) <= MET
            if quick and vertical_met:
                return [], warm, 0, UNDECIDED
            if warm is not None and not all(len(y) == 3 and all(math.isfinite(x) for x in y) for y in warm):
                warm = None
            vs, warm, steps = self._horizontal(un_h, rho, warm)
            state = MET_STATE if self._miss(vs, c0, un) <= MET else SHORT_STATE
        v = [0.0] * (3 * self.n)
        for o, (ca, cb), c in zip(self.offsets, vs, c0, strict=True):
            v[o], v[o + 1], v[o + 2] = ca * f, cb * f, c * f
        return v, warm, steps, state

    def _miss(self, vs: list[list[float]], c0: list[float], un: list[float]) -> float:
        """The largest error of the allocation on any axis (normalised: m/s^2, rad/s^2)."""
        av = self._wrench(vs)
        miss = max(abs(av[0] - un[0]), abs(av[1] - un[1]), abs(av[2] - un[5]))
        for r, row in zip((2, 3, 4), self.v_rows, strict=True):
            miss = max(miss, abs(sum(x * y for x, y in zip(row, c0, strict=True)) - un[r]))
        return miss
