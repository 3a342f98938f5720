"""Feedback linearization + H-infinity loop shaping (paper 001, section IV).

1. Input-output feedback linearization of y = (position NED, ZYX Euler angles), eqs. (30)-(35):
   with the wrench U as the seam, eq. (35) is  U = linearizing_wrench(theta)  (shared with paper
   000's controller; the allocator's E^-1 then gives the paper's rho = beta^-1 (theta - b), checked
   in tests/test_fl_hinf.py against eqs. 32-35 written in the paper's frame). What is left are six
   decoupled double integrators, y'' = theta (eq. 36).
2. The outer loop, synthesized at start-up from the airframe file (autopilot/control/loop_shaping.py):
   G = 1/s^2 per channel, shaped plant Gs = W2 G W1 with the paper's W2 = 105 (s + 0.6) / (s + 8)^2
   and our low-pass W1 (airframe file); Glover-McFarlane: eps_max = 1/sqrt(1 + rho(XZ)) from the two
   Riccati equations, the central controller at gamma = gamma_min / margin_fraction, and the final
   K = W1 K_inf W2 (for the tracking error, negative feedback), discretised at the loop rate and run
   in plain floats (SisoFilterBank), one identical SISO copy per output.
3. Tracking: theta = y_ref'' + K (y_ref - y). With the reference's acceleration fed forward the
   error obeys e'' = -K e: exactly the synthesized loop, whatever the reference does. The yaw error
   is wrapped to (-pi, pi]. The NDOB, when on, is subtracted inside the linearizing wrench.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import ClassVar

from airframes import Airframe
from autopilot.control.base import Disturbance
from autopilot.control.feedback_linearization import linearizing_wrench, require_full_wrench
from autopilot.control.loop_shaping import LoopShapingDesign, design_loop_shaping, discretise, double_integrator, tf
from autopilot.control.lti_runtime import SisoFilterBank
from autopilot.mathutil import euler_rates, wrap_pi
from autopilot.registry import CONTROLLERS
from autopilot.types import TrajectorySetpoint, VehicleState, Wrench


def _poly(config: dict[str, object], key: str) -> tuple[float, ...]:
    raw = config.get(key)
    if not isinstance(raw, list | tuple) or not raw or not all(isinstance(x, int | float) for x in raw):
        raise ValueError(f"autopilot.controller.{key}: expected a list of polynomial coefficients, got {raw!r}")
    vals = tuple(float(x) for x in raw)
    if not all(math.isfinite(v) for v in vals):
        raise ValueError(f"autopilot.controller.{key}: coefficients must be finite")
    return vals


@lru_cache(maxsize=8)
def synthesize(w1: tuple[tuple[float, ...], tuple[float, ...]], w2: tuple[tuple[float, ...], tuple[float, ...]],
               margin_fraction: float) -> LoopShapingDesign:
    """The loop-shaping design for these weights (cached: the parameter table probes controllers)."""
    return design_loop_shaping(double_integrator(1), tf(*w1), tf(*w2), margin_fraction)


class FeedbackLinearizationHinf:
    type_id: ClassVar[int] = 3  # TRI_CONTROLLER_HINF_LOOP_SHAPING

    def __init__(self, airframe: Airframe, config: dict[str, object]) -> None:
        require_full_wrench(airframe, "feedback linearization + H-infinity")
        self.mass = airframe.vehicle.mass_kg
        self.inertia = airframe.vehicle.inertia_kgm2
        self.g = airframe.vehicle.gravity_mps2
        w1 = (_poly(config, "w1_num"), _poly(config, "w1_den"))
        w2 = (_poly(config, "w2_num"), _poly(config, "w2_den"))
        fraction = float(config.get("margin_fraction", 0.95))  # type: ignore[arg-type]
        if not 0.5 <= fraction < 1.0:
            raise ValueError(f"autopilot.controller.margin_fraction: must lie in [0.5, 1), got {fraction}")
        self.design = synthesize(w1, w2, fraction)
        self.eps_max = float(self.design.eps_max)
        self.margin = float(self.design.margin)  # b(Gs, K_inf)
        self.gamma = float(self.design.gamma)
        self.dt = 1.0 / airframe.autopilot.loop_rate_hz
        ad, bd, cd, dd = discretise(self.design.k, self.dt)
        self.loop = SisoFilterBank(ad, bd, cd, dd, 6)

    @property
    def robust_margin(self) -> float:
        """For TRI_CONTROLLER_STATUS.robust_margin: the achieved b(P, K)."""
        return self.margin

    def describe(self) -> str:
        return (f"H-infinity loop shaping: eps_max {self.eps_max:.4f}, gamma {self.gamma:.4f}, "
                f"stability margin b(Gs, K) {self.margin:.4f}, controller order {self.design.k.n_states} "
                f"per channel, discretised at {1.0 / self.dt:.0f} Hz")

    def reset(self) -> None:
        self.loop.reset()

    def update(self, t: float, state: VehicleState, sp: TrajectorySetpoint, disturbance: Disturbance) -> Wrench:
        p, e = state.pos_ned, state.euler
        errors = (sp.pos_ned[0] - p[0], sp.pos_ned[1] - p[1], sp.pos_ned[2] - p[2],
                  sp.euler[0] - e[0], sp.euler[1] - e[1], wrap_pi(sp.euler[2] - e[2]))
        k = self.loop.step(errors)
        a = sp.acc_ned
        ea = sp.euler_acc
        theta_pos = (a[0] + k[0], a[1] + k[1], a[2] + k[2])
        theta_att = (ea[0] + k[3], ea[1] + k[4], ea[2] + k[5])
        eta_dot = euler_rates(state.euler, state.omega_frd)
        return linearizing_wrench(self.mass, self.inertia, self.g, state, theta_pos, theta_att, eta_dot, disturbance)


CONTROLLERS.register("feedback_linearization_hinf")(FeedbackLinearizationHinf)
