"""Glover–McFarlane H∞ loop-shaping synthesis, design time only (numpy/scipy; paper 001 §IV).

Procedure (McFarlane & Glover 1990; Skogestad & Postlethwaite, *Multivariable Feedback Control*,
§9.4.1, eqs. 9.66-9.67 for the Riccati equations):

1. Shape the plant: Gs = W2 G W1 (W1 pre-, W2 post-compensator).
2. For Gs = (A, B, C, D), S = I + DᵀD, R = I + DDᵀ, Ā = A − B S⁻¹ DᵀC, solve
       Z:  Ā Z + Z Āᵀ − Z Cᵀ R⁻¹ C Z + B S⁻¹ Bᵀ = 0      (generalised filter ARE)
       X:  Āᵀ X + X Ā − X B S⁻¹ Bᵀ X + Cᵀ R⁻¹ C = 0      (generalised control ARE)
   (stabilising solutions, scipy.linalg.solve_continuous_are). The largest achievable
   normalised-coprime-factor margin is ε_max = 1/γ_min = 1/√(1 + ρ(XZ)).
3. For γ > γ_min the central controller, in POSITIVE feedback u = K_∞ y, is
       F = −S⁻¹(DᵀC + BᵀX),   L = (1 − γ²) I + XZ,
       A_K = A + BF + γ² (Lᵀ)⁻¹ Z Cᵀ (C + DF),  B_K = γ² (Lᵀ)⁻¹ Z Cᵀ,  C_K = BᵀX,  D_K = −Dᵀ,
   and guarantees b(Gs, K_∞) ≥ 1/γ. (Sign checked numerically: with these matrices the
   positive-feedback loop is stable, the negative-feedback one is not.)
4. The controller of the real plant is W1 K_∞ W2. This module returns it for the tracking error
   e = r − y in NEGATIVE-feedback form, K = −W1 K_∞ W2, so that θ = K(r − y) (at r = 0 that is
   θ = W1 K_∞ W2 y, the positive loop that was synthesised).

Choices where the paper is silent:
* γ = γ_min / margin_fraction (0.95 by default): the optimal γ_min makes L singular; 5 % of the
  margin buys a well-conditioned controller of the same order as Gs.
* b(P, K) = 1/‖[I; K](I − PK)⁻¹[I, P]‖∞ is computed from the closed loop alone, never from the
  Riccati solutions, by the Bruinsma–Steinbuch level-set method: a logarithmic frequency sweep
  gives a lower bound, then the Hamiltonian's imaginary eigenvalues at (1 + 2 rtol)·bound show
  where the gain is higher; their midpoints raise the bound until none remain.
* discretise(): Tustin (bilinear) by default, optionally prewarped. The controller is
  emulated, not redesigned: Tustin maps the imaginary axis onto the unit circle, so a stable K
  stays stable and |K| and ∠K are kept exactly up to the frequency warp ω → (2/T) tan(ωT/2)
  (0.1 % at 100 rad/s and 1 kHz; prewarping makes one frequency exact). ZOH is offered too; it
  adds up to half a sample of extra lag to a controller that already sits behind a hold.

Units: time in s, frequencies in rad/s. Arrays are 2-D float64; signals are column vectors.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.linalg as sla

FloatArray = npt.NDArray[Any]  # float64 after StateSpace's conversion
ComplexArray = npt.NDArray[Any]
Matrix = tuple[tuple[float, ...], ...]
DiscreteMatrices = tuple[Matrix, Matrix, Matrix, Matrix]  # (Ad, Bd, Cd, Dd)


@dataclass(frozen=True, eq=False)
class StateSpace:
    """Continuous LTI system x' = A x + B u, y = C x + D u (shapes checked at construction)."""

    a: FloatArray
    b: FloatArray
    c: FloatArray
    d: FloatArray

    def __post_init__(self) -> None:
        d = np.atleast_2d(np.asarray(self.d, dtype=float))
        n_out, n_in = d.shape
        a = np.asarray(self.a, dtype=float)
        a = np.zeros((0, 0)) if a.size == 0 else np.atleast_2d(a)
        n = a.shape[0]
        b = np.asarray(self.b, dtype=float).reshape(n, n_in)
        c = np.asarray(self.c, dtype=float).reshape(n_out, n)
        if a.shape != (n, n):
            raise ValueError(f"A must be square, got {a.shape}")
        for name, value in (("a", a), ("b", b), ("c", c), ("d", d)):
            if not np.all(np.isfinite(value)):
                raise ValueError(f"{name} has non-finite entries")
            object.__setattr__(self, name, value)

    @property
    def n_states(self) -> int:
        return int(self.a.shape[0])

    @property
    def n_inputs(self) -> int:
        return int(self.d.shape[1])

    @property
    def n_outputs(self) -> int:
        return int(self.d.shape[0])

    def poles(self) -> ComplexArray:
        return np.linalg.eigvals(self.a).astype(complex)

    def freq_response(self, w: npt.ArrayLike) -> ComplexArray:
        """G(jω) for each ω in w [rad/s], shape (n_out, n_in, len(w))."""
        w = np.atleast_1d(np.asarray(w, dtype=float))
        n = self.n_states
        resp = np.broadcast_to(self.d.astype(complex), (len(w), self.n_outputs, self.n_inputs)).copy()
        if n:
            pencil = 1j * w[:, None, None] * np.eye(n) - self.a
            resp += self.c @ np.linalg.solve(pencil, np.broadcast_to(self.b, (len(w), n, self.n_inputs)))
        return np.moveaxis(resp, 0, -1)

    def negated(self) -> StateSpace:
        return StateSpace(self.a, self.b, -self.c, -self.d)


def tf(num: Sequence[float], den: Sequence[float]) -> StateSpace:
    """SISO transfer function num(s)/den(s), coefficients highest power first (proper only)."""
    num_arr = np.trim_zeros(np.asarray(num, dtype=float), "f")
    den_arr = np.trim_zeros(np.asarray(den, dtype=float), "f")
    if den_arr.size == 0 or num_arr.size > den_arr.size:
        raise ValueError("transfer function must be proper with a non-zero denominator")
    if den_arr.size == 1:  # a static gain: tf2ss would add a spurious mode at s = 0
        gain = (num_arr[0] if num_arr.size else 0.0) / den_arr[0]
        return StateSpace(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[gain]]))
    return StateSpace(*controllable_canonical(num_arr if num_arr.size else np.zeros(1), den_arr))


def controllable_canonical(num: FloatArray, den: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(A, B, C, D) of num/den in controllable canonical form, the realisation scipy.signal.tf2ss
    gives (tests/test_loop_shaping.py compares them): written out because importing scipy.signal
    costs 0.7 s at every start of tri-autopilot."""
    num = np.concatenate([np.zeros(den.size - num.size), num]) / den[0]
    den = den / den[0]
    n = den.size - 1
    d0 = num[0]
    a = np.zeros((n, n))
    a[0, :] = -den[1:]
    a[1:, :-1] = np.eye(n - 1)
    b = np.zeros((n, 1))
    b[0, 0] = 1.0
    c = (num[1:] - d0 * den[1:]).reshape(1, n)
    return a, b, c, np.array([[d0]])


def first_order_low_pass(corner_rad_s: float) -> StateSpace:
    """wc / (s + wc): unit DC gain, the pre-compensator W1 of our paper-001 design."""
    if corner_rad_s <= 0.0:
        raise ValueError("corner frequency must be positive")
    return tf([corner_rad_s], [1.0, corner_rad_s])


def series(first: StateSpace, second: StateSpace) -> StateSpace:
    """y = second(first(u)); state is [x_first; x_second]."""
    if first.n_outputs != second.n_inputs:
        raise ValueError(f"cannot connect {first.n_outputs} outputs to {second.n_inputs} inputs")
    n1, n2 = first.n_states, second.n_states
    a = np.zeros((n1 + n2, n1 + n2))
    a[:n1, :n1] = first.a
    a[n1:, :n1] = second.b @ first.c
    a[n1:, n1:] = second.a
    b = np.vstack([first.b, second.b @ first.d])
    c = np.hstack([second.d @ first.c, second.c])
    return StateSpace(a, b, c, second.d @ first.d)


def block_diag_copies(g: StateSpace, n: int) -> StateSpace:
    """g ⊗ I_n: n identical decoupled channels; the state is grouped channel by channel."""
    if n < 1:
        raise ValueError("need at least one channel")
    eye = np.eye(n)
    return StateSpace(np.kron(eye, g.a), np.kron(eye, g.b), np.kron(eye, g.c), np.kron(eye, g.d))


def double_integrator(n: int = 1) -> StateSpace:
    """I_n / s²: the feedback-linearised plant of paper 001 (eqs. 36-37), one per channel."""
    one = StateSpace(
        np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1))
    )
    return block_diag_copies(one, n)


# --- Glover–McFarlane synthesis -------------------------------------------------------------


def _coprime_riccati(gs: StateSpace) -> tuple[FloatArray, FloatArray]:
    """Stabilising solutions (X, Z) of the GCARE and GFARE of step 2 in the module docstring."""
    a, b, c, d = gs.a, gs.b, gs.c, gs.d
    s_mat = np.eye(gs.n_inputs) + d.T @ d
    r_mat = np.eye(gs.n_outputs) + d @ d.T
    a_bar = a - b @ np.linalg.solve(s_mat, d.T @ c)
    z = sla.solve_continuous_are(a_bar.T, c.T, b @ np.linalg.solve(s_mat, b.T), r_mat)
    x = sla.solve_continuous_are(a_bar, b, c.T @ np.linalg.solve(r_mat, c), s_mat)
    return (x + x.T) / 2.0, (z + z.T) / 2.0


def gm_epsilon_max(gs: StateSpace) -> tuple[float, FloatArray, FloatArray]:
    """(ε_max, X, Z) of the shaped plant: ε_max = 1/√(1 + ρ(XZ)); any D allowed."""
    if gs.n_states == 0:
        raise ValueError("the shaped plant has no dynamics")
    x, z = _coprime_riccati(gs)
    rho = float(np.max(np.abs(np.linalg.eigvals(x @ z))))
    return 1.0 / math.sqrt(1.0 + rho), x, z


def gm_central_controller(gs: StateSpace, gamma: float) -> StateSpace:
    """Central controller K_∞ for γ > γ_min, POSITIVE feedback u = K_∞ y (step 3 above)."""
    eps_max, x, z = gm_epsilon_max(gs)
    gamma_min = 1.0 / eps_max
    if not gamma > gamma_min * (1.0 + 1e-9):
        raise ValueError(f"gamma = {gamma} must exceed gamma_min = {gamma_min}")
    a, b, c, d = gs.a, gs.b, gs.c, gs.d
    s_mat = np.eye(gs.n_inputs) + d.T @ d
    f = -np.linalg.solve(s_mat, d.T @ c + b.T @ x)
    l_mat = (1.0 - gamma**2) * np.eye(gs.n_states) + x @ z
    b_k = gamma**2 * np.linalg.solve(l_mat.T, z @ c.T)
    a_k = a + b @ f + b_k @ (c + d @ f)
    return StateSpace(a_k, b_k, b.T @ x, -d.T)


# --- analysis, independent of the synthesis ---------------------------------------------------


def _sigma_max(g: StateSpace, w: FloatArray) -> FloatArray:
    resp = np.moveaxis(g.freq_response(w), -1, 0)
    return np.linalg.svd(resp, compute_uv=False)[:, 0]


def _hamiltonian_crossings(g: StateSpace, gamma: float) -> FloatArray:
    """Frequencies ω ≥ 0 where γ is a singular value of G(jω): imaginary eigenvalues of
    H(γ) = [[A + B R⁻¹DᵀC, B R⁻¹Bᵀ], [−Cᵀ(I + D R⁻¹Dᵀ)C, −(A + B R⁻¹DᵀC)ᵀ]], R = γ²I − DᵀD."""
    a, b, c, d = g.a, g.b, g.c, g.d
    r_inv = np.linalg.inv(gamma**2 * np.eye(g.n_inputs) - d.T @ d)
    a_h = a + b @ r_inv @ d.T @ c
    ham = np.block([[a_h, b @ r_inv @ b.T], [-c.T @ (np.eye(g.n_outputs) + d @ r_inv @ d.T) @ c, -a_h.T]])
    lam = np.linalg.eigvals(ham)
    on_axis = np.abs(lam.real) <= 1e-8 * np.maximum(1.0, np.abs(lam))
    return np.unique(np.abs(lam[on_axis].imag))


def hinf_norm(g: StateSpace, rtol: float = 1e-9) -> tuple[float, float]:
    """(‖G‖∞, peak frequency) of a stable G; inf if G has a pole in the closed right half plane."""
    sigma_inf = float(np.linalg.norm(g.d, 2)) if g.d.size else 0.0
    if g.n_states == 0:
        return sigma_inf, math.inf
    poles = g.poles()
    if np.any(poles.real >= 0.0):
        return math.inf, 0.0
    scale = np.abs(poles)
    lo, hi = max(float(scale.min()), 1e-6) / 100.0, max(float(scale.max()), 1e-6) * 100.0
    grid = np.concatenate([[0.0], np.logspace(np.log10(lo), np.log10(hi), 400), scale, np.abs(poles.imag)])
    sig_grid = _sigma_max(g, grid)
    best = int(np.argmax(sig_grid))
    gamma_lb, w_peak = float(sig_grid[best]), float(grid[best])
    if sigma_inf > gamma_lb:
        gamma_lb, w_peak = sigma_inf, math.inf
    if gamma_lb == 0.0:
        return 0.0, 0.0
    for _ in range(50):
        crossings = _hamiltonian_crossings(g, (1.0 + 2.0 * rtol) * gamma_lb)
        if crossings.size == 0:
            break
        mids = np.concatenate([crossings, (crossings[:-1] + crossings[1:]) / 2.0])
        sig_mid = _sigma_max(g, mids)
        best = int(np.argmax(sig_mid))
        if sig_mid[best] <= gamma_lb:
            break  # eigenvalues near the axis but no higher gain: numerical, the bound stands
        gamma_lb, w_peak = float(sig_mid[best]), float(mids[best])
    return gamma_lb, w_peak


def positive_feedback_loop(p: StateSpace, k: StateSpace) -> StateSpace:
    """[I; K](I − PK)⁻¹[I, P]: inputs (w1 at P's output, w2 at P's input), outputs (e, u),
    for the loop e = w1 + P(w2 + u), u = K e. State [x_P; x_K]."""
    if (p.n_outputs, p.n_inputs) != (k.n_inputs, k.n_outputs):
        raise ValueError("P and K dimensions do not close a loop")
    ny, nu, npl = p.n_outputs, p.n_inputs, p.n_states
    e_gain = np.linalg.inv(np.eye(ny) - p.d @ k.d)
    c_e = e_gain @ np.hstack([p.c, p.d @ k.c])
    d_e = e_gain @ np.hstack([np.eye(ny), p.d])
    c_u = k.d @ c_e + np.hstack([np.zeros((nu, npl)), k.c])
    d_u = k.d @ d_e
    c_z, d_z = np.vstack([c_e, c_u]), np.vstack([d_e, d_u])
    n = npl + k.n_states
    a_open = np.zeros((n, n))
    a_open[:npl, :npl], a_open[npl:, npl:] = p.a, k.a
    b_w = np.vstack([np.hstack([np.zeros((npl, ny)), p.b]), np.zeros((k.n_states, ny + nu))])
    m_z = np.vstack([np.hstack([np.zeros((npl, ny)), p.b]), np.hstack([k.b, np.zeros((k.n_states, nu))])])
    return StateSpace(a_open + m_z @ c_z, b_w + m_z @ d_z, c_z, d_z)


def closed_loop_poles(p: StateSpace, k: StateSpace) -> ComplexArray:
    """Poles of the positive-feedback loop u = K y (for negative feedback pass k.negated())."""
    return positive_feedback_loop(p, k).poles()


def stability_margin(p: StateSpace, k: StateSpace) -> float:
    """b(P, K) = 1/‖[I; K](I − PK)⁻¹[I, P]‖∞ for positive feedback; 0 if the loop is unstable.
    (MATLAB's ncfmargin(P, C) with its default negative feedback equals b(P, −C).)"""
    norm, _ = hinf_norm(positive_feedback_loop(p, k))
    return 0.0 if not math.isfinite(norm) else 1.0 / norm


def singular_values(g: StateSpace, w: npt.ArrayLike) -> FloatArray:
    """σ_i(G(jω)), largest first, shape (min(n_out, n_in), len(w)), for Fig.-6 style plots."""
    resp = np.moveaxis(g.freq_response(w), -1, 0)
    return np.linalg.svd(resp, compute_uv=False).T


# --- the design -----------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class LoopShapingDesign:
    """Result of design_loop_shaping; see the module docstring for the sign conventions."""

    g: StateSpace  # plant
    w1: StateSpace  # pre-compensator
    w2: StateSpace  # post-compensator
    gs: StateSpace  # shaped plant W2 G W1
    k_inf: StateSpace  # central controller of gs, positive feedback u_s = K_∞ y_s
    k: StateSpace  # tracking controller θ = K(r − y), negative feedback: K = −W1 K_∞ W2
    eps_max: float  # 1/√(1 + ρ(XZ))
    gamma: float  # γ used for K_∞ = γ_min / margin_fraction
    margin: float  # b(gs, k_inf) from stability_margin, ≥ 1/γ


def design_loop_shaping(
    g: StateSpace, w1: StateSpace, w2: StateSpace, margin_fraction: float = 0.95
) -> LoopShapingDesign:
    """Glover–McFarlane design for Gs = W2 G W1 with γ = γ_min / margin_fraction."""
    if not 0.0 < margin_fraction < 1.0:
        raise ValueError("margin_fraction must lie in (0, 1)")
    gs = series(series(w1, g), w2)
    eps_max, _, _ = gm_epsilon_max(gs)
    gamma = 1.0 / (eps_max * margin_fraction)
    k_inf = gm_central_controller(gs, gamma)
    margin = stability_margin(gs, k_inf)
    if margin <= 0.0:
        raise RuntimeError("central controller does not stabilise the shaped plant")
    k = series(series(w2, k_inf), w1).negated()
    return LoopShapingDesign(g, w1, w2, gs, k_inf, k, eps_max, gamma, margin)


def discretise(
    k: StateSpace, dt: float, method: str = "bilinear", prewarp_rad_s: float | None = None
) -> DiscreteMatrices:
    """(Ad, Bd, Cd, Dd) of K at sample time dt [s], as nested tuples of floats.

    method "bilinear" (Tustin, default; with prewarp_rad_s the response is exact at that
    frequency) or "zoh". Why Tustin: see the module docstring."""
    if dt <= 0.0:
        raise ValueError("dt must be positive")
    if method not in ("bilinear", "zoh"):
        raise ValueError(f"unsupported method {method!r}")
    dt_eff = dt
    if prewarp_rad_s is not None:
        if method != "bilinear" or not 0.0 < prewarp_rad_s * dt < math.pi:
            raise ValueError("prewarping needs the bilinear method and 0 < ω dt < π")
        dt_eff = 2.0 * math.tan(prewarp_rad_s * dt / 2.0) / prewarp_rad_s  # s = (2/dt_eff)(z−1)/(z+1)
    ad, bd, cd, dd = discretized(k, dt_eff, method)
    return _nested(ad), _nested(bd), _nested(cd), _nested(dd)


def discretized(k: StateSpace, dt: float, method: str) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(Ad, Bd, Cd, Dd) as scipy.signal.cont2discrete gives them (tests/test_loop_shaping.py compares):
    bilinear, the generalised bilinear transform with alpha 1/2; zoh, the exponential of the
    augmented matrix [[A, B], [0, 0]] dt."""
    n, m = k.b.shape
    if method == "zoh":
        aug = np.zeros((n + m, n + m))
        aug[:n, :n], aug[:n, n:] = k.a * dt, k.b * dt
        e = sla.expm(aug)
        return e[:n, :n], e[:n, n:], k.c.copy(), k.d.copy()
    ima = np.eye(n) - 0.5 * dt * k.a
    ad = np.linalg.solve(ima, np.eye(n) + 0.5 * dt * k.a)
    bd = np.linalg.solve(ima, dt * k.b)
    cd = np.linalg.solve(ima.T, k.c.T).T
    return ad, bd, cd, k.d + 0.5 * k.c @ bd


def _nested(m: FloatArray) -> Matrix:
    return tuple(tuple(float(v) for v in row) for row in np.atleast_2d(m))


def discrete_freq_response(kd: DiscreteMatrices, dt: float, w: npt.ArrayLike) -> ComplexArray:
    """Kd(e^{jωdt}) of discretise()'s output, shape (n_out, n_in, len(w))."""
    ad, bd, cd, dd = (np.array(m, dtype=float) for m in kd)
    w = np.atleast_1d(np.asarray(w, dtype=float))
    z = np.exp(1j * w * dt)
    n = ad.shape[0]
    resp = cd @ np.linalg.solve(z[:, None, None] * np.eye(n) - ad, np.broadcast_to(bd, (len(w), *bd.shape))) + dd
    return np.moveaxis(resp, 0, -1)
