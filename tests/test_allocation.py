"""Reversible-mapping allocator: round trip, limits, saturation, and an optimiser as oracle."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

from airframes import load_airframe
from autopilot.allocation.effectiveness import effectiveness_matrix, paper000_wrench
from autopilot.allocation.reversible_mapping import ReversibleMappingAllocator
from autopilot.types import Wrench

AF = load_airframe("tilt_tri_2dof")
L_ARM = 0.413
F_MAX = AF.max_pair_thrust_N
HALF_PI = math.pi / 2


def new_allocator() -> ReversibleMappingAllocator:
    return ReversibleMappingAllocator(AF, AF.autopilot.allocator)


def tau_vector(result) -> list[float]:
    sp = result.setpoint
    return [*sp.thrust, *(t[0] for t in sp.tilts), *(t[1] for t in sp.tilts)]


feasible_tau = st.tuples(
    st.lists(st.floats(0.3, 0.95 * F_MAX), min_size=3, max_size=3),
    st.lists(st.floats(-1.4, 1.4), min_size=6, max_size=6),
)


@settings(max_examples=400, deadline=None)
@given(feasible_tau)
def test_round_trip_for_feasible_wrenches(tau_parts):
    forces, angles = tau_parts
    u = paper000_wrench([*forces, *angles], L_ARM)  # a wrench the actuators can produce
    res = new_allocator().allocate(u)
    assert res.feasible
    achieved_by_paper_model = paper000_wrench(tau_vector(res), L_ARM)
    assert np.allclose(achieved_by_paper_model, u, atol=1e-9, rtol=0)


finite = st.floats(-1e3, 1e3)
anything = st.one_of(finite, st.just(math.nan), st.just(math.inf), st.just(-math.inf), st.floats(-1e12, 1e12))


@settings(max_examples=400, deadline=None)
@given(st.lists(anything, min_size=6, max_size=6))
def test_any_wrench_gives_finite_outputs_within_limits(values):
    res = new_allocator().allocate(Wrench(*values))
    tau = tau_vector(res)
    assert all(math.isfinite(x) for x in tau)
    assert all(0.0 <= f <= F_MAX + 1e-9 for f in res.setpoint.thrust)
    assert all(-HALF_PI - 1e-9 <= a <= HALF_PI + 1e-9 for a in tau[3:])
    assert all(math.isfinite(x) for x in res.achieved)
    # the reported achieved wrench is what those actuator values produce
    assert np.allclose(paper000_wrench(tau, L_ARM), res.achieved, atol=1e-9)


def test_pseudo_inverse_equals_paper_eq31():
    """Eq. (31) with the ERRATA's factor: entries 2/l, 4/l, 2 sqrt3 / l over 6, reordered."""
    b = effectiveness_matrix(AF)
    # paper ordering of C: a0 b0 c0 d0 e0 f0 g0 h0 m0 ; ours per arm (c_alpha, c_beta, c_0)
    ours_of_paper = [0, 4, 3, 7, 6, 1, 2, 5, 8]
    k_half = 0.5 * np.array([
        [2, -math.sqrt(3), -1, math.sqrt(3), -1, 0, 0, 0, 0],
        [0, -1, math.sqrt(3), -1, -math.sqrt(3), 2, 0, 0, 0],
        [0, 0, 0, 0, 0, 0, -2, -2, -2],
        [0, 0, 0, 0, 0, 0, 0, -math.sqrt(3) * L_ARM, math.sqrt(3) * L_ARM],
        [0, 0, 0, 0, 0, 0, 2 * L_ARM, -L_ARM, -L_ARM],
        [0, 2 * L_ARM, 0, 2 * L_ARM, 0, 2 * L_ARM, 0, 0, 0],
    ])
    assert np.allclose(b[:, ours_of_paper], k_half, atol=1e-9)
    r3, il = math.sqrt(3), 1 / L_ARM
    eq31 = np.array([
        [2, 0, 0, 0, 0, 0], [-r3, -1, 0, 0, 0, 2 * il], [-1, r3, 0, 0, 0, 0], [r3, -1, 0, 0, 0, 2 * il],
        [-1, -r3, 0, 0, 0, 0], [0, 2, 0, 0, 0, 2 * il], [0, 0, -2, 0, 4 * il, 0],
        [0, 0, -2, -2 * r3 * il, -2 * il, 0], [0, 0, -2, 2 * r3 * il, -2 * il, 0],
    ]) / 6
    alloc = new_allocator()
    assert np.allclose(alloc.pinv[ours_of_paper, :], eq31, atol=1e-9)


def test_null_space_redistribution_beats_plain_pseudo_inverse():
    """A large yaw moment plus lateral force: the plain pseudo-inverse overloads an arm; the
    null-space search finds an exact, feasible allocation."""
    tau = [9.5, 3.0, 3.0, 0.2, -1.2, 1.2, 0.9, 0.1, 0.1]
    u = paper000_wrench(tau, L_ARM)
    alloc = new_allocator()
    c0 = alloc.pinv @ np.array(u)
    norms = [np.linalg.norm(c0[3 * i:3 * i + 3]) for i in range(3)]
    res = alloc.allocate(u)
    assert res.feasible and res.iterations >= 0
    assert np.allclose(res.achieved, u, atol=1e-9)
    if max(norms) > F_MAX:  # only meaningful when the plain solution was infeasible
        assert res.iterations > 0


def test_infeasible_request_is_saturated_and_close_to_the_optimum():
    """For an infeasible wrench the achieved one must be near the best possible: compare with
    scipy minimising ||h(tau) - U|| over the actuator box."""
    u = np.array([0.0, 0.0, -40.0, 0.0, 0.0, 0.0])  # 40 N up: more than 3 x 10 N
    res = new_allocator().allocate(Wrench(*u))
    assert not res.feasible
    assert res.saturated_mask & 0b111 == 0b111  # all three motors at their limit
    ours = np.linalg.norm(np.array(res.achieved) - u)

    def cost(x):
        return float(np.sum((np.array(paper000_wrench(x, L_ARM)) - u) ** 2))

    bounds = [(0, F_MAX)] * 3 + [(-HALF_PI, HALF_PI)] * 6
    best = minimize(cost, x0=[5, 5, 5, 0, 0, 0, 0, 0, 0], bounds=bounds, method="L-BFGS-B")
    assert ours <= math.sqrt(best.fun) + 1e-6


def test_tilts_hold_their_value_at_low_thrust():
    alloc = new_allocator()
    tau = [5.0, 5.0, 5.0, 0.3, 0.2, -0.1, 0.1, 0.0, 0.2]
    first = alloc.allocate(paper000_wrench(tau, L_ARM))
    zero = alloc.allocate(Wrench(0, 0, 0, 0, 0, 0))
    assert all(f == 0.0 for f in zero.setpoint.thrust)
    assert zero.setpoint.tilts == first.setpoint.tilts


@pytest.mark.parametrize("component", range(6))
def test_non_finite_component_yields_zero_request(component):
    values = [1.0, 0.5, -14.7, 0.1, 0.1, 0.1]
    values[component] = math.nan
    res = new_allocator().allocate(Wrench(*values))
    assert res.requested == Wrench(0, 0, 0, 0, 0, 0)
    assert all(math.isfinite(x) for x in tau_vector(res))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-40.0, 40.0), min_size=6, max_size=6), st.floats(0.3, 1.0))
def test_free_arm_outputs_equal_the_general_loop(values, efficiency):
    """allocate() writes its outputs out for the common structure (every arm live with free joints, a
    weak motor included); the general loop, forced on a twin, gives the same outputs, bit for bit."""
    from autopilot.health.types import nominal_health

    health = nominal_health((2, 2, 2))._replace(motor_efficiency=(efficiency, 1.0, 1.0))
    fast, general = new_allocator(), new_allocator()
    for a in (fast, general):
        a.set_health(health)
    assert fast._plan.free_arms
    general._plan.free_arms = False
    w = Wrench(*(v * s for v, s in zip(values, (1.0, 1.0, 1.0, 0.1, 0.1, 0.1), strict=True)))
    for _ in range(2):  # the second call starts from the first one's tilts and saturation
        rf, rg = fast.allocate(w), general.allocate(w)
        assert rf == rg
        assert fast.axes_given_up == general.axes_given_up and fast._last_tilts == general._last_tilts


def test_half_ball_levels_keep_the_duals_path():
    """Paper 000's half balls have no primal fallback: a stall within 1e-2 of the largest row is kept, as
    before the sectors' interior point came (at 1e-4 the continuation spent the whole budget here, and
    yaw and the horizontal force were left at 14.8 and 18.9 instead of 1e-4 and 6.4)."""
    from autopilot.health.types import ActuatorHealth
    af = load_airframe("tilt_tri_2dof")
    alloc = ReversibleMappingAllocator(af, af.autopilot.allocator)
    nan = math.nan
    alloc.set_health(ActuatorHealth(1, (1.0, 1.0, 1.0), ((nan, 0.3), (nan, nan), (nan, nan))))  # arm 1's beta stuck
    solver = alloc._plan.solver
    radii = [alloc._radius[a.rotor] for a in alloc._plan.arms]
    u = (-23.24152826428175, -14.210906880021808, -15.093907734449191, -1.315070536042384, 6.104262812719059,
         4.933237051333496)
    vs, _, steps = solver.solve(u, radii, None)
    av = solver.wrench_of([[x / k for x in v] for v, k in zip(vs, solver.var_scale, strict=True)])
    un = [x * k for x, k in zip(u, solver.row_scale, strict=True)]
    errors = [math.sqrt(sum((un[a] - av[a]) ** 2 for a in range(6) if solver.levels[a] == lev))
              for lev in solver.level_order]
    assert steps < solver.budget
    assert errors[2] < 1e-3 and errors[3] < 7.0, errors
