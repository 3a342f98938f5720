"""Nonlinear disturbance observer (paper 000, eqs. 32-35) on the body velocities.

With p(x) = [0; I6] and lambda(x) = Lambda nu (nu = body velocities u v w p q r), eq. (33)
becomes per channel  z_dot = -L (z + L nu + f_nu + g_nu U),  d_hat = z + L nu, so that
d_hat_dot = L (d - d_hat): first-order convergence at rate L for a slowly varying d.
f_nu + g_nu U are eqs. (3)-(4): gravity and Coriolis terms plus U/m, I^-1 (M - w x I w).
Discretised by forward Euler at the loop rate (L dt = 0.04 at the defaults).
"""

from __future__ import annotations

from typing import ClassVar

from airframes import Airframe
from autopilot.control.base import NO_DISTURBANCE, Disturbance, six_floats
from autopilot.mathutil import mat_t_vec, quat_to_rotation
from autopilot.registry import OBSERVERS
from autopilot.types import VehicleState, Wrench


def body_velocities(state: VehicleState) -> tuple[float, float, float, float, float, float]:
    r = quat_to_rotation(state.quat)
    u, v, w = mat_t_vec(r, state.vel_ned)
    p, q, rr = state.omega_frd
    return (u, v, w, p, q, rr)


class NonlinearDisturbanceObserver:
    def __init__(self, airframe: Airframe, config: dict[str, object]) -> None:
        self.mass = airframe.vehicle.mass_kg
        self.inertia = airframe.vehicle.inertia_kgm2
        self.g = airframe.vehicle.gravity_mps2
        self.gains = six_floats(config.get("gains"), "autopilot.observer.gains")
        self.limit = six_floats(config.get("max_estimate", [1e5] * 6), "autopilot.observer.max_estimate")
        self.enabled = bool(config.get("enabled", True))
        self._z: list[float] = [0.0] * 6
        self._t_last: float | None = None
        self.estimate: Disturbance = NO_DISTURBANCE

    def reset(self, state: VehicleState | None = None) -> None:
        """Start from d_hat = 0 at this state (z = -L nu)."""
        self._t_last = None
        self.estimate = NO_DISTURBANCE
        if state is None:
            self._z = [0.0] * 6
        else:
            nu = body_velocities(state)
            self._z = [-k * n for k, n in zip(self.gains, nu, strict=True)]

    def set_gain(self, i: int, k: float, state: VehicleState) -> None:
        """Change lambda_i in flight without a jump in d_hat_i: keep d = z + L nu by moving z."""
        if not 0.0 < k < 1e6:
            raise ValueError(f"observer gain must be positive and finite, got {k}")
        gains = list(self.gains)
        gains[i] = k
        self.gains = (gains[0], gains[1], gains[2], gains[3], gains[4], gains[5])
        if self._t_last is not None:
            self._z[i] = self.estimate[i] - k * body_velocities(state)[i]

    def nominal_accel(self, state: VehicleState, applied: Wrench) -> list[float]:
        """f_nu + g_nu U: body-velocity derivatives of eqs. (3)-(4) without disturbance."""
        r = quat_to_rotation(state.quat)
        u, v, w = mat_t_vec(r, state.vel_ned)
        gx, gy, gz = r[2][0] * self.g, r[2][1] * self.g, r[2][2] * self.g  # R^T (0, 0, g)
        p, q, rr = state.omega_frd
        ix, iy, iz = self.inertia
        m = self.mass
        return [
            gx + rr * v - q * w + applied.x / m,
            gy + p * w - rr * u + applied.y / m,
            gz + q * u - p * v + applied.z / m,
            ((iy - iz) * q * rr + applied.l) / ix,
            ((iz - ix) * rr * p + applied.m) / iy,
            ((ix - iy) * p * q + applied.n) / iz,
        ]

    def update(self, t: float, state: VehicleState, applied: Wrench) -> Disturbance:
        if not self.enabled:
            self.estimate = NO_DISTURBANCE
            return NO_DISTURBANCE
        if self._t_last is None:
            self.reset(state)
            self._t_last = t
            return self.estimate
        dt = t - self._t_last
        self._t_last = t
        if dt <= 0.0 or dt > 0.1:  # a gap in the clock: restart rather than integrate a jump
            self.reset(state)
            self._t_last = t
            return self.estimate
        nu = body_velocities(state)
        fg = self.nominal_accel(state, applied)
        z = self._z
        est = []
        for i in range(6):
            k = self.gains[i]
            z[i] += dt * (-k * (z[i] + k * nu[i] + fg[i]))
            d = z[i] + k * nu[i]
            lim = self.limit[i]
            if d > lim or d < -lim:  # clamp the estimate, not just its use, so it cannot wind up
                d = lim if d > 0 else -lim
                z[i] = d - k * nu[i]
            est.append(d)
        self.estimate = (est[0], est[1], est[2], est[3], est[4], est[5])
        return self.estimate


OBSERVERS.register("ndob")(NonlinearDisturbanceObserver)


class NoObserver:
    enabled: ClassVar[bool] = False

    def __init__(self, airframe: Airframe, config: dict[str, object]) -> None:
        self.estimate: Disturbance = NO_DISTURBANCE

    def reset(self, state: VehicleState | None = None) -> None:
        """Nothing to reset."""

    def update(self, t: float, state: VehicleState, applied: Wrench) -> Disturbance:
        return NO_DISTURBANCE


OBSERVERS.register("none")(NoObserver)
