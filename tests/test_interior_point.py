"""The primal interior point of one allocation level (autopilot/allocation/interior_point.py) against
scipy's SLSQP on the same problem: random arms (sectors of any travel, intervals, arms restricted to a
ray or a point), random weights and requests far outside what the arms can give, with and without
held levels (a bound on some rows' squared miss). SLSQP is an independent solver of the same convex
problem, written out here from the problem's statement, not from the solver's flat form."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from scipy.optimize import minimize

from autopilot.allocation.arm_sets import (
    HALF_BALL,
    INTERVAL,
    J_EYE,
    J_RAY,
    J_TANGENT,
    J_ZERO,
    POINT,
    RAY,
    SECTOR,
    ArmSet,
)
from autopilot.allocation.interior_point import solve_level
from autopilot.allocation.small_solve import solve_spd

EPS = 1e-4


def random_problem(rng: random.Random, restrict: bool, n_held: int):
    sets, cols, radii, frozen, start = [], [], [], [], []
    for i in range(3):
        if rng.random() < 0.25:
            sets.append(ArmSet(INTERVAL))
            cols.append([[rng.gauss(0, 1) for _ in range(6)]])
            frozen.append(None)
            start.append([rng.uniform(0.0, 1.0)])
        else:
            lo = rng.uniform(-math.pi / 2, 0.0)
            hi = rng.choice([-lo, rng.uniform(0.2, math.pi / 2)])
            sets.append(ArmSet(SECTOR, lo, hi))
            cols.append([[rng.gauss(0, 1) for _ in range(6)] for _ in range(2)])
            mid = 0.5 * (lo + hi)
            s = rng.uniform(0.1, 0.9)
            fix = None
            if restrict and i == 0:
                fix = (RAY, (math.sin(hi), math.cos(hi)))
            elif restrict and i == 1:
                fix = (POINT, [s * math.sin(mid), s * math.cos(mid)])
            frozen.append(fix)
            start.append([s * math.sin(mid), s * math.cos(mid)] if fix is None or fix[0] == POINT
                         else [s * fix[1][0], s * fix[1][1]])
        radii.append(1.0)
    un = [rng.gauss(0, 4) for _ in range(6)]
    inv_lam = [rng.choice([1.0, 1e-2, 1e3]) for _ in range(6)]
    a = np.hstack([np.array(c).T for c in cols])  # 6 x k
    v0 = np.concatenate([np.array(s, dtype=float) for s in start])
    miss0 = np.array(un) - a @ v0
    rows = list(range(6))
    rng.shuffle(rows)
    held = []
    for h in range(n_held):
        hr = tuple(sorted(rows[2 * h:2 * h + 2]))
        held.append((hr, 1.3 * float(sum(miss0[r] ** 2 for r in hr))))  # the start strictly within
    return sets, cols, radii, frozen, start, un, inv_lam, held


def slsqp(sets, cols, radii, frozen, start, un, inv_lam, held):
    """The same problem in v (all arms' variables), each restriction an equality."""
    a = np.hstack([np.array(c).T for c in cols])
    lam = 1.0 / np.array(inv_lam)
    u = np.array(un)
    sizes = [len(c) for c in cols]
    offs = np.cumsum([0] + sizes)

    def f(v):
        r = u - a @ v
        return 0.5 * float(r @ (lam * r)) + 0.5 * EPS * float(v @ v)

    cons = []
    for i, (arm, r, fix) in enumerate(zip(sets, radii, frozen, strict=True)):
        o = offs[i]
        if arm.kind == INTERVAL:
            cons += [{"type": "ineq", "fun": lambda v, o=o: v[o]},
                     {"type": "ineq", "fun": lambda v, o=o, r=r: r - v[o]}]
            continue
        if fix is not None and fix[0] == POINT:
            point = np.array(fix[1])
            cons.append({"type": "eq", "fun": lambda v, o=o, p=point: v[o:o + 2] - p})
            continue
        cons.append({"type": "ineq", "fun": lambda v, o=o, r=r: r * r - v[o] ** 2 - v[o + 1] ** 2})
        if fix is not None:  # on the ray d: v = s d, s >= 0
            d = np.array(fix[1])
            cons.append({"type": "eq", "fun": lambda v, o=o, d=d: v[o] * d[1] - v[o + 1] * d[0]})
            cons.append({"type": "ineq", "fun": lambda v, o=o, d=d: v[o:o + 2] @ d})
            continue
        for b, sign in ((arm.lo, 1.0), (arm.hi, -1.0)):  # atan2(v0, v1) on the inner side of each ray
            cons.append({"type": "ineq", "fun": lambda v, o=o, b=b, sign=sign:
                         sign * (v[o] * math.cos(b) - v[o + 1] * math.sin(b))})
    for rows, bound in held:
        cons.append({"type": "ineq", "fun": lambda v, rows=list(rows), bound=bound:
                     bound - float(np.sum((u - a @ v)[rows] ** 2))})
    v0 = np.concatenate([np.array(s, dtype=float) for s in start])
    out = minimize(f, v0, method="SLSQP", constraints=cons, options={"ftol": 1e-14, "maxiter": 500})
    return out.x, f(out.x), f


def feasible(sets, radii, frozen, vs, held, un, cols, tol=1e-9) -> bool:
    for arm, r, fix, v in zip(sets, radii, frozen, vs, strict=True):
        if arm.kind == INTERVAL:
            if not -tol <= v[0] <= r + tol:
                return False
            continue
        if v[0] ** 2 + v[1] ** 2 > r * r * (1 + tol):
            return False
        if fix is not None and fix[0] == POINT:
            if max(abs(x - y) for x, y in zip(v, fix[1], strict=True)) > tol:
                return False
        elif fix is not None:
            if abs(v[0] * fix[1][1] - v[1] * fix[1][0]) > tol:
                return False
        elif math.hypot(*v) > tol and not arm.lo - 1e-6 <= math.atan2(v[0], v[1]) <= arm.hi + 1e-6:
            return False
    a = np.hstack([np.array(c).T for c in cols])
    res = np.array(un) - a @ np.concatenate([np.array(v) for v in vs])
    return all(float(np.sum(res[list(rows)] ** 2)) <= bound * (1 + 1e-9) for rows, bound in held)


@pytest.mark.parametrize("restrict", [False, True])
@pytest.mark.parametrize("n_held", [0, 1, 2])
def test_level_minimum_matches_slsqp(restrict, n_held):
    rng = random.Random(1000 * n_held + restrict)
    for _ in range(25):
        sets, cols, radii, frozen, start, un, inv_lam, held = random_problem(rng, restrict, n_held)
        out = solve_level(cols, sets, radii, frozen, un, inv_lam, EPS, start, held)
        assert out is not None
        vs, y, forms, steps = out.vs, out.y, out.forms, out.steps
        assert feasible(sets, radii, frozen, vs, held, un, cols)
        x_opt, f_opt, f = slsqp(sets, cols, radii, frozen, start, un, inv_lam, held)
        f_ours = f(np.concatenate([np.array(v) for v in vs]))
        # the same minimum: SLSQP ends up to ~1e-5 (relative) outside its constraints, where it finds a
        # lower F than any point inside; ours is inside every limit (above)
        assert abs(f_ours - f_opt) <= 2e-5 * (1.0 + abs(f_opt)), (f_ours, f_opt)
        a = np.hstack([np.array(c).T for c in cols])
        res = np.array(un) - a @ np.concatenate([np.array(v) for v in vs])
        assert np.allclose(y, res / np.array(inv_lam))  # the dual prioritized.py warm-starts with
        assert 0 < steps <= 60
        assert len(forms) == 3
        assert feasible(sets, radii, frozen, out.start, [(r, b * (1 + 1e-12)) for r, b in held], un, cols)


def test_start_moved_towards_a_point_within_the_older_bounds():
    """Below two short levels: the level above's answer keeps the older held level a hair within its
    bound; from there, moved towards the level above's start (strictly within it), the level is solved
    (not declined) to SLSQP's minimum within both bounds."""
    rng = random.Random(7)
    solved = 0
    for _ in range(20):
        sets, cols, radii, frozen, start, un, inv_lam, _ = random_problem(rng, False, 0)
        a = np.hstack([np.array(c).T for c in cols])
        first = solve_level(cols, sets, radii, frozen, un, [1.0, 1.0, 1e9, 1e9, 1e9, 1e9], EPS, start)
        assert first is not None
        miss = np.array(un) - a @ np.concatenate([np.array(v) for v in first.vs])
        held = [((0, 1), float(miss[0] ** 2 + miss[1] ** 2) * (1 + 1e-4))]
        second = solve_level(cols, sets, radii, frozen, un, [1e9, 1e9, 1.0, 1.0, 1e9, 1e9], EPS, first.vs, held)
        assert second is not None
        miss = np.array(un) - a @ np.concatenate([np.array(v) for v in second.vs])
        held2 = [*held, ((2, 3), float(miss[2] ** 2 + miss[3] ** 2) * (1 + 1e-4))]
        third = solve_level(cols, sets, radii, frozen, un, [1e9, 1e9, 1e9, 1e9, 1.0, 1.0], EPS, second.vs, held2,
                            second.start)
        assert third is not None
        assert feasible(sets, radii, frozen, third.vs, held2, un, cols)
        _, f_opt, _ = slsqp(sets, cols, radii, frozen, second.vs, un, [1e9, 1e9, 1e9, 1e9, 1.0, 1.0], held2)
        f_ours = 0.5 * float(np.sum((np.array(un) - a @ np.concatenate([np.array(v) for v in third.vs]))[4:] ** 2))
        assert f_ours <= f_opt * (1 + 1e-3) + 1e-6 * (1 + f_opt)
        solved += third.steps > 0
    assert solved == 20


def test_faces_of_the_minimiser():
    """A request straight along one arm's column, beyond its reach: that arm ends on its arc (the
    tangent form), a sector arm pushed against its boundary ray ends on that ray."""
    sets = [ArmSet(SECTOR, -0.5, 0.5), ArmSet(SECTOR, -0.5, 0.5), ArmSet(SECTOR, -0.5, 0.5)]
    cols = [[[1.0, 0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0, 0]],  # v -> (x, y)
            [[0, 0, 1.0, 0, 0, 0], [0, 0, 0, 1.0, 0, 0]],
            [[0, 0, 0, 0, 1.0, 0], [0, 0, 0, 0, 0, 1.0]]]
    un = [0.0, 5.0, 10.0, 0.0, 0.0, 0.3]  # arm 0: straight out (arc); arm 1: beyond its ray at 0.5 rad
    out = solve_level(cols, sets, [1.0] * 3, [None] * 3, un, [1.0] * 6, EPS, [[0.0, 0.5]] * 3)
    assert out is not None
    vs, forms = out.vs, out.forms
    assert forms[0][0] == J_TANGENT and abs(math.hypot(*vs[0]) - 1.0) < 1e-5
    assert forms[1][0] == J_ZERO  # the corner of the ray at +0.5 rad and the arc
    assert abs(math.atan2(*vs[1]) - 0.5) < 1e-4 and abs(math.hypot(*vs[1]) - 1.0) < 1e-5
    assert forms[2][0] == J_EYE  # (0, 0.3) is inside arm 2's sector: met
    assert abs(vs[2][1] - 0.3) < 1e-4
    ray = solve_level(cols, sets, [1.0] * 3, [(RAY, (math.sin(0.5), math.cos(0.5))), None, None], un, [1.0] * 6,
                      EPS, [[0.1, 0.4]] * 3)
    assert ray is not None and ray.forms[0][0] == J_ZERO  # along its ray, at full thrust: a corner
    interval = solve_level([[[1.0, 0, 0, 0, 0, 0]]], [ArmSet(INTERVAL)], [1.0], [None], [0.4, 0, 0, 0, 0, 0],
                           [1.0] * 6, EPS, [[0.9]])
    assert interval is not None and interval.forms[0][0] == J_EYE and abs(interval.vs[0][0] - 0.4) < 1e-4
    # short of full thrust, outside the sector: on the ray at +0.5 rad, at the request's projection onto it
    inner = [0.0, 0.0, 0.6 * math.sin(0.9), 0.6 * math.cos(0.9), 0.0, 0.0]
    on_ray = solve_level(cols, sets, [1.0] * 3, [None] * 3, inner, [1.0] * 6, EPS, [[0.0, 0.5]] * 3)
    assert on_ray is not None and on_ray.forms[1][0] == J_RAY
    assert on_ray.forms[1][2] == pytest.approx((math.sin(0.5), math.cos(0.5)))
    assert math.hypot(*on_ray.vs[1]) == pytest.approx(0.6 * math.cos(0.4), abs=1e-3)


def test_half_ball_arms_are_declined():
    assert solve_level([[[0.0] * 6] * 3], [ArmSet(HALF_BALL)], [1.0], [None], [0.0] * 6, [1.0] * 6, EPS,
                       [[0.0, 0.0, 0.5]]) is None


def test_small_solve_matches_numpy():
    rng = np.random.default_rng(3)
    for n in range(1, 7):
        m = rng.normal(size=(n, n))
        h = m @ m.T + 0.1 * np.eye(n)
        g = rng.normal(size=n)
        x = solve_spd([float(v) for v in h.ravel()], [float(v) for v in g])
        assert np.allclose(x, np.linalg.solve(h, g), rtol=1e-9, atol=1e-12)


def test_a_barrier_that_swamps_the_step_stops_within_the_limits():
    """A start a hair (1e-8) within a held bound, and a request 7e5 out of reach: the first barrier term
    swamps the Newton system (its step is not finite). The solve stops where it was, inside every limit,
    and says it did not converge (it had answered NaN)."""
    cols = [[[1.674247170108185, -1.4028910215167434, -0.6728170433887583, -0.08508143543031037,
              1.766137823785712, 0.4300703686391537]],
            [[0.6175623587359345, 1.8689667601117288, -0.4333590933411834, 1.6623986270422775,
              -1.2198421882954578, 0.1208809968524464]],
            [[-0.6769415609867299, -0.9106785508848674, -1.192703044834238, -0.8276615472217133,
              -1.0303014675745144, -0.7037384249735554]]]
    start = [[0.4284622198035274], [0.4999653075788446], [0.7388611371910532]]
    un = [620.7011749633856, 0.27885615386137574, -7854.605057285098, 76.59980914311252, -0.9448962005029854,
          -676348.6469433194]
    held = [((1, 4), 0.4916285530229636)]
    sets = [ArmSet(INTERVAL)] * 3
    out = solve_level(cols, sets, [1.0] * 3, [None] * 3, un, [1e9, 1e9, 1e9, 1e9, 1.0, 1e-6], EPS, start, held)
    assert out is not None and not out.converged
    assert all(math.isfinite(x) for v in out.vs for x in v)
    assert feasible(sets, [1.0] * 3, [None] * 3, out.vs, held, un, cols)


def test_arms_without_interior_are_points_or_rays():
    """An arm whose limit is zero is its one point; a sector of no width is a ray: the level is solved
    (not declined for want of a start strictly inside)."""
    cols = [[[1.0, 0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0, 0]], [[0, 0, 1.0, 0, 0, 0], [0, 0, 0, 1.0, 0, 0]]]
    sets = [ArmSet(SECTOR, -0.5, 0.5), ArmSet(SECTOR, 0.3, 0.3)]
    un = [0.2, 0.9, 2.0, 2.0, 0.0, 0.0]
    out = solve_level(cols, sets, [0.0, 1.0], [None, None], un, [1.0] * 6, EPS, [[0.0, 0.0], [0.1, 0.3]])
    assert out is not None and out.converged
    assert out.vs[0] == [0.0, 0.0]
    ray = (math.sin(0.3), math.cos(0.3))  # the best point of the ray towards (2, 2): its full length
    assert abs(out.vs[1][0] - ray[0]) < 1e-4 and abs(out.vs[1][1] - ray[1]) < 1e-4
