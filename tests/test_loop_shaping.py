"""Glover–McFarlane loop shaping (loop_shaping.py) and its runtime filter (lti_runtime.py).

Each check is against a published number or an independent computation:
* γ_min of Skogestad & Postlethwaite's Example 9.3; MATLAB's ncfmargin documentation example;
  margins of the JuliaControl reference implementation's own test.
* ε_max of paper 001's shaped plant (0.51; ERRATA: 0.510, 0.506 at 100 rad/s, 0.490 at 20 rad/s).
* The H∞ norm against a dense sweep refined by a scalar optimiser; Riccati residuals; the
  Riccati ε_max against the frequency-domain margin b(Gs, K) of a near-optimal controller.
* Closed-loop poles against the roots of the characteristic polynomial; the discretised
  controller against the continuous one and against the exact ZOH double integrator.
* SisoFilterBank against scipy.signal.dlsim of the untransformed matrices.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest
import scipy.linalg as sla
import scipy.signal as sig
from scipy.optimize import minimize_scalar

from autopilot.control.loop_shaping import (
    DiscreteMatrices,
    StateSpace,
    block_diag_copies,
    closed_loop_poles,
    design_loop_shaping,
    discrete_freq_response,
    discretise,
    double_integrator,
    first_order_low_pass,
    gm_central_controller,
    gm_epsilon_max,
    hinf_norm,
    series,
    singular_values,
    stability_margin,
    tf,
)
from autopilot.control.lti_runtime import SisoFilterBank, modal_blocks

PAPER_W2 = tf([105.0, 105.0 * 0.6], [1.0, 16.0, 64.0])  # w2 = 105 (s + 0.6)/(s + 8)², paper 001 §IV
UNITY = tf([1.0], [1.0])
SKOGESTAD_G = tf([200.0], np.polymul([10.0, 1.0], np.polymul([0.05, 1.0], [0.05, 1.0])).tolist())
SKOGESTAD_W1 = tf([1.0, 2.0], [1.0, 0.0])


def paper_design(corner_rad_s: float | None, margin_fraction: float = 0.95):
    w1 = UNITY if corner_rad_s is None else first_order_low_pass(corner_rad_s)
    return design_loop_shaping(double_integrator(), w1, PAPER_W2, margin_fraction)


def random_stable(rng: np.random.Generator, n: int, m: int, p: int, d_scale: float = 0.5) -> StateSpace:
    a = rng.standard_normal((n, n))
    a -= (np.max(np.linalg.eigvals(a).real) + rng.uniform(0.1, 1.0)) * np.eye(n)
    return StateSpace(
        a, rng.standard_normal((n, m)), rng.standard_normal((p, n)), d_scale * rng.standard_normal((p, m))
    )


# --- published numbers ------------------------------------------------------------------------


def test_skogestad_example_9_3_gamma_min():
    """Skogestad & Postlethwaite, *Multivariable Feedback Control* (2nd ed., Wiley 2005), §9.4.1,
    Example 9.3: Glover–McFarlane design for the disturbance process G = 200/((10s+1)(0.05s+1)²)
    with W1 = (s+2)/s, W2 = 1, reported γ_min = 2.34 (then γ = 1.1 γ_min). Example and value as
    reproduced by JuliaControl/RobustAndOptimalControl.jl (glover_mcfarlane docstring, "Example 9.3
    from the reference", and test/test_glover_mcfarlane.jl: `@test γmin ≈ 2.34 atol=0.005`)."""
    design = design_loop_shaping(SKOGESTAD_G, SKOGESTAD_W1, UNITY, margin_fraction=1.0 / 1.1)
    gamma_min = 1.0 / design.eps_max
    assert round(gamma_min, 2) == 2.34
    assert design.gamma == pytest.approx(1.1 * gamma_min)
    assert np.all(closed_loop_poles(design.gs, design.k_inf).real < 0.0)
    assert 1.0 / design.gamma - 1e-6 <= design.margin <= design.eps_max + 1e-9


def test_ncfmargin_documentation_example():
    """MathWorks Robust Control Toolbox, ncfmargin reference page: P = 4/(s − 0.001) with the
    low-gain controller C = 1 gives 0.7069, with C = 10 gives 0.0995. ncfmargin assumes negative
    feedback, so in our positive-feedback convention these are b(P, −C)."""
    plant = tf([4.0], [1.0, -0.001])
    assert stability_margin(plant, tf([-1.0], [1.0])) == pytest.approx(0.7069, abs=5e-5)
    assert stability_margin(plant, tf([-10.0], [1.0])) == pytest.approx(0.0995, abs=5e-5)
    assert stability_margin(plant, tf([1.0], [1.0])) == 0.0  # positive feedback: unstable loop


def test_reference_implementation_margins():
    """JuliaControl/RobustAndOptimalControl.jl, test/test_glover_mcfarlane.jl: P = (s+5)/(s²+2s+10),
    W1 = 1/s, γ = 1.1 γ_min: b(Gs, K_s) ≈ 0.6325 and ncfmargin(P, W1 K_s) ≈ 0.4472 (atol 1e-3)."""
    plant = tf([1.0, 5.0], [1.0, 2.0, 10.0])
    design = design_loop_shaping(plant, tf([1.0], [1.0, 0.0]), UNITY, margin_fraction=1.0 / 1.1)
    assert design.margin == pytest.approx(0.6325, abs=1e-3)
    assert stability_margin(plant, design.k.negated()) == pytest.approx(0.4472, abs=1e-3)


# --- paper 001 ------------------------------------------------------------------------------------


def test_paper_shaped_plant_eps_max():
    """Paper 001 reports a robust stability margin of 0.51; with W1 = 1, Gs = w2/s² (ERRATA: 0.510)."""
    eps_max, _, _ = gm_epsilon_max(series(double_integrator(), PAPER_W2))
    assert round(eps_max, 2) == 0.51
    assert eps_max == pytest.approx(0.510, abs=5e-4)


@pytest.mark.parametrize(("corner", "expected"), [(100.0, 0.506), (50.0, 0.502), (20.0, 0.490)])
def test_low_pass_pre_compensator_eps_max(corner, expected):
    """ERRATA: low-pass W1 at 100 rad/s gives 0.506, at 20 rad/s 0.490; 50 rad/s is ours (0.502)."""
    assert paper_design(corner).eps_max == pytest.approx(expected, abs=5e-4)


def test_eps_max_falls_as_the_low_pass_corner_comes_down():
    eps = [paper_design(c).eps_max for c in (1000.0, 100.0, 20.0, 5.0)]
    assert eps == sorted(eps, reverse=True)
    assert eps[0] == pytest.approx(paper_design(None).eps_max, abs=1e-3)


# --- Riccati equations and the central controller ---------------------------------------------------


SHAPED_PLANTS = {
    "paper_unity": series(double_integrator(), PAPER_W2),
    "paper_lp100": series(series(first_order_low_pass(100.0), double_integrator()), PAPER_W2),
    "paper_lp20": series(series(first_order_low_pass(20.0), double_integrator()), PAPER_W2),
    "skogestad": series(SKOGESTAD_W1, SKOGESTAD_G),
    "mimo_with_d": random_stable(np.random.default_rng(7), 4, 2, 3, d_scale=0.7),
}


@pytest.mark.parametrize("name", sorted(SHAPED_PLANTS))
def test_riccati_residuals_and_gamma_min(name):
    gs = SHAPED_PLANTS[name]
    a, b, c, d = gs.a, gs.b, gs.c, gs.d
    eps_max, x, z = gm_epsilon_max(gs)
    s_inv = np.linalg.inv(np.eye(gs.n_inputs) + d.T @ d)
    r_inv = np.linalg.inv(np.eye(gs.n_outputs) + d @ d.T)
    a_bar = a - b @ s_inv @ d.T @ c
    res_z = a_bar @ z + z @ a_bar.T - z @ c.T @ r_inv @ c @ z + b @ s_inv @ b.T
    res_x = a_bar.T @ x + x @ a_bar - x @ b @ s_inv @ b.T @ x + c.T @ r_inv @ c
    norm_a = float(np.linalg.norm(a))
    assert np.linalg.norm(res_z) <= 1e-8 * max(1.0, float(np.linalg.norm(z)) * norm_a)
    assert np.linalg.norm(res_x) <= 1e-8 * max(1.0, float(np.linalg.norm(x)) * norm_a)
    for sol in (x, z):  # symmetric positive semidefinite
        assert np.allclose(sol, sol.T, atol=1e-9 * np.linalg.norm(sol))
        assert np.min(np.linalg.eigvalsh(sol)) >= -1e-9 * np.linalg.norm(sol)
    # stabilising: the closed-loop Hamiltonian matrices are Hurwitz
    assert np.all(np.linalg.eigvals(a_bar - b @ s_inv @ b.T @ x).real < 0.0)
    assert np.all(np.linalg.eigvals(a_bar - z @ c.T @ r_inv @ c).real < 0.0)
    eig_xz = np.linalg.eigvals(x @ z)
    assert np.max(np.abs(eig_xz.imag)) <= 1e-8 * np.max(np.abs(eig_xz))  # XZ ~ product of PSD: real spectrum
    assert 1.0 / eps_max == pytest.approx(math.sqrt(1.0 + np.max(eig_xz.real)), rel=1e-12)


@pytest.mark.parametrize("name", sorted(SHAPED_PLANTS))
def test_central_controller_stabilises_with_guaranteed_margin(name):
    gs = SHAPED_PLANTS[name]
    eps_max, _, _ = gm_epsilon_max(gs)
    gamma = 1.0 / (0.95 * eps_max)
    k_inf = gm_central_controller(gs, gamma)
    assert k_inf.n_states == gs.n_states
    assert np.all(closed_loop_poles(gs, k_inf).real < 0.0)  # positive feedback, as synthesised
    assert np.any(closed_loop_poles(gs, k_inf.negated()).real > 0.0)  # the other sign fails
    margin = stability_margin(gs, k_inf)
    assert margin >= 0.9 * eps_max
    assert margin >= 1.0 / gamma - 1e-6
    assert margin <= eps_max * (1.0 + 1e-6)  # no controller beats the optimum


@pytest.mark.parametrize("name", sorted(SHAPED_PLANTS))
def test_near_optimal_controller_attains_eps_max(name):
    """The frequency-domain margin of a γ = 1.001 γ_min controller brackets the Riccati ε_max."""
    gs = SHAPED_PLANTS[name]
    eps_max, _, _ = gm_epsilon_max(gs)
    margin = stability_margin(gs, gm_central_controller(gs, 1.0 / (0.999 * eps_max)))
    assert 0.999 * eps_max - 1e-6 <= margin <= eps_max * (1.0 + 1e-6)


def test_central_controller_rejects_gamma_at_or_below_gamma_min():
    gs = SHAPED_PLANTS["paper_unity"]
    eps_max, _, _ = gm_epsilon_max(gs)
    with pytest.raises(ValueError):
        gm_central_controller(gs, 1.0 / eps_max)


# --- H∞ norm, singular values ------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_hinf_norm_against_refined_sweep(seed):
    g = random_stable(np.random.default_rng(seed), 5, 2, 3)
    w = np.logspace(-3, 3, 20000)
    sv = singular_values(g, w)[0]
    i = int(np.argmax(sv))
    lo, hi = math.log(w[max(i - 1, 0)]), math.log(w[min(i + 1, len(w) - 1)])
    refined = minimize_scalar(
        lambda lw: -singular_values(g, [math.exp(lw)])[0, 0],
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-12},
    )
    oracle = max(sv[i], -refined.fun, np.linalg.norm(g.d, 2), singular_values(g, [0.0])[0, 0])
    norm, w_peak = hinf_norm(g)
    assert norm == pytest.approx(oracle, rel=1e-7)
    if math.isfinite(w_peak):
        assert singular_values(g, [w_peak])[0, 0] == pytest.approx(norm, rel=1e-12)


def test_hinf_norm_of_unstable_system_is_infinite():
    assert hinf_norm(tf([1.0], [1.0, -1.0]))[0] == math.inf


def test_singular_values_diagonal_system():
    g = StateSpace(np.diag([-1.0, -10.0]), np.eye(2), np.eye(2), np.zeros((2, 2)))
    w = np.array([0.0, 1.0, 10.0])
    expected = np.vstack([1.0 / np.abs(1j * w + 1.0), 1.0 / np.abs(1j * w + 10.0)])
    expected = np.sort(expected, axis=0)[::-1]
    assert np.allclose(singular_values(g, w), expected, rtol=1e-12)


# --- the tracking controller ------------------------------------------------------------------------


@pytest.mark.parametrize("corner", [None, 100.0, 20.0])
def test_tracking_controller_convention_and_negative_feedback_stability(corner):
    design = paper_design(corner)
    w = np.logspace(-2, 3, 200)
    expected = -(
        design.w1.freq_response(w)[0, 0] * design.k_inf.freq_response(w)[0, 0] * design.w2.freq_response(w)[0, 0]
    )
    assert np.allclose(design.k.freq_response(w)[0, 0], expected, rtol=1e-9)
    # negative feedback e = r − y: poles of the loop against the characteristic polynomial
    num_k, den_k = sig.ss2tf(design.k.a, design.k.b, design.k.c, design.k.d)
    char_poly = np.polyadd(np.polymul([1.0, 0.0, 0.0], den_k), np.polymul([1.0], num_k[0]))
    roots = np.sort_complex(np.roots(np.trim_zeros(char_poly, "f")))
    poles = np.sort_complex(closed_loop_poles(design.g, design.k.negated()))
    assert np.all(poles.real < 0.0)
    assert np.allclose(roots, poles, rtol=1e-5, atol=1e-6)
    assert design.margin >= 1.0 / design.gamma - 1e-6
    assert stability_margin(design.g, design.k.negated()) > 0.0


def test_mimo_six_channels_match_the_siso_design():
    siso = paper_design(100.0)
    mimo = design_loop_shaping(
        double_integrator(6), block_diag_copies(first_order_low_pass(100.0), 6), block_diag_copies(PAPER_W2, 6)
    )
    assert mimo.eps_max == pytest.approx(siso.eps_max, rel=1e-9)
    assert mimo.margin == pytest.approx(siso.margin, rel=1e-6)
    w = np.logspace(-2, 3, 60)
    k_mimo, k_siso = mimo.k.freq_response(w), siso.k.freq_response(w)[0, 0]
    scale = np.max(np.abs(k_siso))
    for i in range(6):
        for j in range(6):
            target = k_siso if i == j else 0.0
            assert np.max(np.abs(k_mimo[i, j] - target)) <= 1e-7 * scale


# --- discretisation ------------------------------------------------------------------------------------


def loop_crossover(design) -> float:
    w = np.logspace(-2, 3, 20000)
    loop = np.abs(design.g.freq_response(w)[0, 0] * design.k.freq_response(w)[0, 0])
    return float(w[np.argmax(loop < 1.0)])


@pytest.mark.parametrize("rate_hz", [250.0, 1000.0])
@pytest.mark.parametrize("corner", [100.0, 20.0])
def test_discretised_controller_matches_below_crossover(rate_hz, corner):
    design = paper_design(corner)
    dt = 1.0 / rate_hz
    w_c = loop_crossover(design)
    assert 0.5 < w_c < 5.0  # the paper's ~3 s settling
    w = np.logspace(-2, math.log10(w_c), 60)
    k_d = discrete_freq_response(discretise(design.k, dt), dt, w)[0, 0]
    k_c = design.k.freq_response(w)[0, 0]
    assert np.max(np.abs(k_d - k_c) / np.abs(k_c)) < 0.02


def test_prewarped_tustin_is_exact_at_the_prewarp_frequency():
    design = paper_design(100.0)
    dt, w0 = 1.0 / 250.0, 100.0
    k_d = discrete_freq_response(discretise(design.k, dt, prewarp_rad_s=w0), dt, [w0])[0, 0, 0]
    assert k_d == pytest.approx(design.k.freq_response([w0])[0, 0, 0], rel=1e-9)


@pytest.mark.parametrize("method", ["bilinear", "zoh"])
@pytest.mark.parametrize("rate_hz", [250.0, 1000.0])
@pytest.mark.parametrize("delay_samples", [0, 1])
def test_discrete_loop_with_zoh_double_integrator_is_stable(method, rate_hz, delay_samples):
    """Exact ZOH model of 1/s²: x⁺ = [[1, T], [0, 1]] x + [T²/2, T] u, y = x₁; u = Kd(−y), with
    and without one sample of computation delay."""
    design = paper_design(100.0)
    dt = 1.0 / rate_hz
    ad, bd, cd, dd = (np.array(m, dtype=float) for m in discretise(design.k, dt, method))
    phi, gam, c_p = np.array([[1.0, dt], [0.0, 1.0]]), np.array([[dt * dt / 2.0], [dt]]), np.array([[1.0, 0.0]])
    n = ad.shape[0]
    if delay_samples == 0:  # u_k = Cd xk + Dd (−y_k)
        a_cl = np.block([[phi - gam @ dd @ c_p, gam @ cd], [-bd @ c_p, ad]])
    else:  # u_k = held output computed at k − 1 (one extra state)
        a_cl = np.block(
            [
                [phi, np.zeros((2, n)), gam],
                [-bd @ c_p, ad, np.zeros((n, 1))],
                [-dd @ c_p, cd, np.zeros((1, 1))],
            ]
        )
    assert np.max(np.abs(np.linalg.eigvals(a_cl))) < 1.0


# --- runtime filter bank -----------------------------------------------------------------------------


def as_discrete(*mats: npt.ArrayLike) -> DiscreteMatrices:
    ad, bd, cd, dd = (tuple(tuple(float(v) for v in row) for row in np.atleast_2d(m)) for m in mats)
    return ad, bd, cd, dd


def run_bank(bank: SisoFilterBank, inputs: np.ndarray) -> np.ndarray:
    return np.array([bank.step(list(row)) for row in inputs])


def dlsim_reference(kd: DiscreteMatrices, dt: float, inputs: np.ndarray) -> np.ndarray:
    mats = tuple(np.array(m, dtype=float) for m in kd)
    return np.column_stack([sig.dlsim((*mats, dt), inputs[:, i])[1][:, 0] for i in range(inputs.shape[1])])


def assert_matches_dlsim(kd: DiscreteMatrices, n_channels: int, n_steps: int = 3000, seed: int = 0) -> SisoFilterBank:
    inputs = np.random.default_rng(seed).standard_normal((n_steps, n_channels))
    bank = SisoFilterBank(*kd, n_channels)
    out = run_bank(bank, inputs)
    ref = dlsim_reference(kd, 1.0, inputs)
    assert np.max(np.abs(out - ref)) <= 1e-9 * np.max(np.abs(ref))
    return bank


@pytest.mark.parametrize("rate_hz", [250.0, 1000.0])
@pytest.mark.parametrize("corner", [None, 100.0, 20.0])
def test_filter_bank_matches_dlsim_on_paper_controllers(rate_hz, corner):
    kd = discretise(paper_design(corner).k, 1.0 / rate_hz)
    bank = assert_matches_dlsim(kd, n_channels=6)
    assert bank.n_states == len(kd[0])


@pytest.mark.parametrize("seed", range(6))
def test_filter_bank_matches_dlsim_on_random_filters(seed):
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(1, 8))
    a = rng.standard_normal((n, n))
    a *= rng.uniform(0.5, 0.999) / np.max(np.abs(np.linalg.eigvals(a)))
    kd = as_discrete(a, rng.standard_normal((n, 1)), rng.standard_normal((1, n)), rng.standard_normal((1, 1)))
    assert_matches_dlsim(kd, n_channels=3, n_steps=1000, seed=seed)


def test_filter_bank_repeated_poles_use_a_merged_block():
    """A triple pole (Jordan block) cannot be diagonalised: it stays one 3 × 3 block."""
    jordan = np.array([[0.9, 1.0, 0.0], [0.0, 0.9, 1.0], [0.0, 0.0, 0.9]])
    t = sla.expm(np.random.default_rng(5).standard_normal((3, 3)))  # hide the structure
    a = t @ jordan @ np.linalg.inv(t)
    b, c = t @ np.array([[0.0], [0.0], [1.0]]), np.array([[1.0, 0.5, 0.2]]) @ np.linalg.inv(t)
    kd = as_discrete(a, b, c, [[0.3]])
    assert [len(blk) for blk, _ in modal_blocks(kd[0], kd[1], kd[2])] == [3]
    assert_matches_dlsim(kd, n_channels=2, n_steps=500)


def test_filter_bank_reset_and_channel_independence():
    kd = discretise(paper_design(100.0).k, 1.0 / 250.0)
    inputs = np.random.default_rng(3).standard_normal((400, 6))
    bank = SisoFilterBank(*kd, 6)
    first = run_bank(bank, inputs)
    bank.reset()
    assert bank.step([0.0] * 6) == [0.0] * 6  # zero state, zero input: zero output
    bank.reset()
    assert np.array_equal(run_bank(bank, inputs), first)
    single = SisoFilterBank(*kd, 1)
    assert np.array_equal(run_bank(single, inputs[:, 2:3])[:, 0], first[:, 2])


def test_filter_bank_pure_gain_and_shape_checks():
    bank = SisoFilterBank((), (), ((),), ((2.5,),), 2)
    assert bank.step([1.0, -2.0]) == [2.5, -5.0]
    with pytest.raises(ValueError):
        SisoFilterBank(((1.0, 0.0),), ((1.0,),), ((1.0,),), ((0.0,),), 1)  # Ad not square
    with pytest.raises(ValueError):
        SisoFilterBank(((0.5,),), ((1.0, 1.0),), ((1.0,),), ((0.0,),), 1)  # two inputs
    with pytest.raises(ValueError):
        SisoFilterBank(((0.5,),), ((1.0,),), ((1.0,),), ((0.0,),), 0)
    with pytest.raises(ValueError):
        SisoFilterBank(((math.nan,),), ((1.0,),), ((1.0,),), ((0.0,),), 1)


@pytest.mark.parametrize("num, den", [([1.0], [1.0, 2.0]), ([2.0, 3.0], [4.0, 1.0, 5.0]),
                                      ([1.0, 0.5, 2.0], [2.0, 3.0, 1.0]), ([0.3], [1.0, 0.0, 0.0]),
                                      ([1.0, -1.0, 0.2, 7.0], [3.0, 1.0, 2.0, 0.5])])
def test_realisation_and_discretisation_are_scipy_signals(num, den):
    """tf() and discretise() write out tf2ss and cont2discrete (scipy.signal costs 0.7 s to import at every
    start): the same matrices as scipy.signal's, for both methods and a prewarped Tustin."""
    from autopilot.control.loop_shaping import controllable_canonical, discretized

    ours = controllable_canonical(np.asarray(num, float), np.asarray(den, float))
    for a, b in zip(ours, sig.tf2ss(num, den), strict=True):
        np.testing.assert_allclose(a, np.atleast_2d(b), rtol=1e-12, atol=1e-12)
    k = StateSpace(*ours)
    for method in ("bilinear", "zoh"):
        theirs = sig.cont2discrete((k.a, k.b, k.c, k.d), 0.004, method=method)[:4]
        for a, b in zip(discretized(k, 0.004, method), theirs, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)
