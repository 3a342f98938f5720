"""Every airframe's allocator against scipy's optimum of the same problem, on a few fixed wrenches.

The optimiser (benchmarks/bench_allocation.py: SLSQP over each arm's convex set of the linear
reformulation of the actuator model, lexicographic level by level for the allocator's priorities;
lsq_linear over the torque box for the torque-driven airframe) is an independent computation: it
shares with the allocators only the effectiveness matrices, which tests/test_model_consistency.py
checks against the papers' equations (and the 9-input optimum is mapped back through eq. 23 here).

* feasible wrenches (the forward map of admissible setpoints): met exactly;
* infeasible ones (setpoints beyond the limits, kept when the optimum misses them): our weighted
  wrench error within 10 % of the optimum's, and no worse on the first priority level where the two
  differ (by 10 %). No timing here: benchmarks/bench_allocation.py prints the speed ratios.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from airframes import available_airframes, load_airframe
from autopilot.allocation.effectiveness import paper000_wrench, theta_inverse
from autopilot.health.types import ActuatorHealth
from autopilot.types import Wrench
from benchmarks.bench_allocation import (
    CASES,
    INFEASIBLE_MISS,
    ArmsProblem,
    Case,
    TwoJointCase,
    lexicographically_worse,
)

MARGIN = 0.10  # our error <= (1 + MARGIN) x the optimum's
N_WRENCHES = 6
AIRFRAMES = [n for n in available_airframes() if load_airframe(n).autopilot.allocator["name"] in CASES]


def make_case(name: str) -> Case:
    af = load_airframe(name)
    return CASES[str(af.autopilot.allocator["name"])](af)


Pair = tuple[tuple[float, ...], tuple[float, ...]]


def infeasible_wrenches(case: Case, seed: int, n: int = N_WRENCHES) -> list[Pair]:
    """(request, the optimum's achieved wrench) for n requests the optimum misses by > INFEASIBLE_MISS
    (the optimum: the better of the optimiser's chains from its own start and from our setting)."""
    rng = random.Random(seed)
    out = []
    while len(out) < n:
        u = case.beyond(rng)
        best, _ = case.optimum(u, prioritized=True)
        if case.error(u, best) > INFEASIBLE_MISS:
            out.append((u, case.best_of_two_starts(u, best)))
    return out


def assert_near_optimum(case: Case, u, ours, best) -> None:
    mine, opt = case.error(u, ours), case.error(u, best)
    assert mine <= (1.0 + MARGIN) * opt + 1e-9, (case.name, u, mine, opt)
    size = 1.0 + math.sqrt(sum((u[a] * case.scale[a]) ** 2 for a in case.rows))
    assert not lexicographically_worse(case.level_errors(u, ours), case.level_errors(u, best), size, MARGIN), (
        case.name, u, case.level_errors(u, ours), case.level_errors(u, best))


@pytest.mark.parametrize("name", AIRFRAMES)
def test_feasible_wrenches_are_met_exactly(name):
    case = make_case(name)
    rng = random.Random(11)
    for _ in range(N_WRENCHES):
        u = case.feasible(rng)
        ours, _ = case.ours(u)
        best, _ = case.optimum(u, prioritized=False)
        assert case.error(u, best) < 1e-4  # the optimiser agrees that it can be met
        assert case.error(u, ours) < 1e-6, (name, u, case.error(u, ours))


@pytest.mark.parametrize("name", AIRFRAMES)
def test_infeasible_wrenches_within_the_margin_of_the_optimum(name):
    case = make_case(name)
    for u, best in infeasible_wrenches(case, seed=23):
        ours, _ = case.ours(u)
        assert_near_optimum(case, u, ours, best)


def test_six_input_arms_on_the_corners_of_their_sectors():
    """A request that leaves paper 001's arms on the arcs and corners of their sectors, where the dual
    Newton stalls (it gave the horizontal force up at 3.4x the optimum's miss, and 0.5 m/s^2 of thrust
    the optimum keeps): the level falls back on the primal interior point, and the levels below a short
    one are solved with it held within its bound (prioritized.py)."""
    case = make_case("tilt_tri_1dof")
    u = (-8.8397, 11.149, -15.0749, 0.327645, -2.18744, 2.70987)
    best, _ = case.optimum(u, prioritized=True)
    ours, _ = case.ours(u)
    assert_near_optimum(case, u, ours, best)


def test_nine_input_optimum_is_an_actuator_setting_of_the_real_model():
    """The optimiser's variables are c = Theta(tau) per arm; its optimum maps back to a tau inside the
    actuator box whose wrench by eq. (23) (the paper's nonlinear model) is the one it reports."""
    case = TwoJointCase(load_airframe("tilt_tri_2dof"))
    for u, _ in infeasible_wrenches(case, seed=5, n=3):
        x = case.problem.prioritized(u, case.levels) * case.problem.unit
        parts = [theta_inverse(*x[3 * i:3 * i + 3]) for i in range(3)]
        tau = [p[0] for p in parts] + [p[1] for p in parts] + [p[2] for p in parts]
        assert all(0.0 <= f <= case.f_max * (1 + 1e-9) for f in tau[:3])
        assert all(abs(a) <= math.pi / 2 + 1e-9 for a in tau[3:])
        assert np.allclose(paper000_wrench(tau, 0.413), case.b @ x, atol=1e-9)


def test_nine_input_with_a_weak_motor_within_the_margin_of_the_optimum():
    """A weak motor keeps every arm live and free (the split solve), with a smaller half ball."""
    af = load_airframe("tilt_tri_2dof")
    case = TwoJointCase(af)
    nan = math.nan
    case.alloc.set_health(ActuatorHealth(1, (0.6, 1.0, 1.0), ((nan, nan), (nan, nan), (nan, nan))))
    radii = [0.6 * case.f_max, case.f_max, case.f_max]
    case.problem = ArmsProblem(case.b, case.f_max, ["half_ball"] * 3, radii, case.scale)
    assert case.alloc._plan.decoupled is not None
    for u, best in infeasible_wrenches(case, seed=31):
        res = case.alloc.allocate(Wrench(*u))
        delivered = [f * e for f, e in zip(res.setpoint.thrust, (0.6, 1.0, 1.0), strict=True)]
        assert delivered[0] <= radii[0] * (1 + 1e-9)
        assert_near_optimum(case, u, tuple(res.achieved), best)
