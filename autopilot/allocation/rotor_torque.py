"""Allocation for torque-driven rotors on fixed axes (paper 002's skew tri-rotor).

The body moment is affine in the motor torques (docs/models/skew_tri_3in.md):
    N = sum r_i x F_i(w) - D u,   D = [d_1 d_2 d_3]   =>   u = D^-1 (sum r_i x F_i(w) - N)
with w the measured rotor speeds (state.rotor_speed_rad_s; empty or non-finite counts as 0). The
force is not an input of this vehicle (it follows the rotor speeds), so the requested force is
not allocated: the achieved force is F(w). D^-1 is inverted once, at construction.

Limits, owned here: |u_i| <= motor.max_torque_nm, and a slew limit |u_i - u_i,prev| <=
motor.torque_slew_nm_s * dt, with dt the time since the previous call (from state.t; no slew limit
on the first call after reset, when the time goes back, or after a gap longer than 0.1 s). The
achieved moment is the one of the limited torques; saturated_mask has the bit of the output channel
of every torque at a limit; feasible = no torque was limited. Never returns NaN: a non-finite
request keeps the previous torques (zero after reset) and is reported infeasible.

Actuator health (``set_health``): a motor at efficiency e delivers e times the torque it is
commanded, so its rotor's torque limit is e u_max and the command is the torque wanted over e (the
slew limit acts on the delivered torque, as in the simulator). Priorities: none to choose. The square
D leaves no redistribution, and each torque is mostly its own rotor's acceleration (M_u = I / J_p +
D^T J_b^-1 D, the second term ~1 % of the first here), so clipping each torque is the least-squares
solution in rotor accelerations, which is what the controller asked for (tests check it against
scipy's lsq_linear). The verdict (``Assessment``): each rotor must be able to hold the speed that
carries the weight, u >= D_p w_hover (SkewRotorModel.hover_rotor_speed); below that the vehicle
cannot stay up, whatever the controller does.
"""

from __future__ import annotations

import math

from airframes import Airframe
from autopilot.allocation.health_report import describe
from autopilot.control.skew_model import SkewRotorModel
from autopilot.health.types import CONTROLLABLE, ActuatorHealth, Assessment, nominal_health
from autopilot.registry import ALLOCATORS
from autopilot.types import ActuatorSetpoint, AllocationResult, Wrench

SAT_TOL = 1e-9
MAX_SLEW_GAP_S = 0.1


class RotorTorqueAllocator:
    def __init__(self, airframe: Airframe, config: dict[str, object]) -> None:
        self.model = SkewRotorModel(airframe)
        self.u_max = float(airframe.motor.max_torque_nm)
        self.slew = float(airframe.motor.torque_slew_nm_s)
        if not (self.u_max > 0.0 and self.slew > 0.0):
            raise ValueError("motor.max_torque_nm and motor.torque_slew_nm_s must be > 0")
        self.use_slew = bool(config.get("slew_limit", True))
        bits = [1 << i for i in range(3)]
        for o in airframe.outputs:
            if o.kind == "motor":
                bits[o.rotor] = 1 << o.channel
        self._bits = tuple(bits)
        self._empty_tilts: tuple[tuple[float, ...], ...] = ((),) * 3
        self.airframe = airframe
        self.health = nominal_health((0, 0, 0))
        self._limit = (self.u_max,) * 3  # torque each rotor can deliver
        self._gain = (1.0, 1.0, 1.0)  # efficiency: delivered / commanded
        self.assessment = CONTROLLABLE
        self.hover_torque = self.model.d_p * self.model.hover_rotor_speed()  # holds the speed that carries the weight
        self.reset()

    def reset(self) -> None:
        self._u_prev = (0.0, 0.0, 0.0)
        self._t_prev: float | None = None
        self.axes_given_up = 0  # bits l m n (3..5) of the moment axes the last allocation missed

    def set_health(self, health: ActuatorHealth) -> Assessment:
        if health.version == self.health.version and health == self.health:
            return self.assessment
        self.health = health
        eff = tuple(min(max(e, 0.0), 1.0) for e in health.motor_efficiency[:3])
        self._gain = eff  # type: ignore[assignment]
        self._limit = tuple(e * self.u_max for e in eff)  # type: ignore[assignment]
        short = [i for i in range(3) if self._limit[i] < self.hover_torque]
        if not short:
            self.assessment = CONTROLLABLE if health.nominal else Assessment(True, "", 0)
        else:
            names = ", ".join(f"rotor {i + 1} ({self.airframe.rotors[i].name}) {self._limit[i]:.3f}" for i in short)
            self.assessment = Assessment(
                False, f"{describe(self.airframe, health)}: torque limit below the {self.hover_torque:.3f} N m that "
                       f"holds a rotor at the speed carrying the weight ({names} N m)", 0b111000)
        return self.assessment

    def allocate(self, wrench: Wrench, state: object = None) -> AllocationResult:
        model = self.model
        speeds: tuple[float, ...] = tuple(getattr(state, "rotor_speed_rad_s", ()))
        w = (speeds[0], speeds[1], speeds[2]) if len(speeds) == 3 else (0.0, 0.0, 0.0)
        if not math.isfinite(w[0] + w[1] + w[2]):
            w = (0.0, 0.0, 0.0)
        thrust = model.thrusts(w)
        force = model.force_body(thrust)
        t = getattr(state, "t", None)
        t = float(t) if isinstance(t, int | float) and math.isfinite(t) else None

        finite = math.isfinite(sum(wrench))  # NaN and inf propagate through a sum
        # a non-finite request keeps the previous torques
        u_req = model.torques_from_moment(thrust, (wrench.l, wrench.m, wrench.n)) if finite else self._u_prev
        step = math.inf
        if self.use_slew and t is not None and self._t_prev is not None and 0.0 < t - self._t_prev <= MAX_SLEW_GAP_S:
            step = self.slew * (t - self._t_prev)
        u_out = []
        sat = 0
        for i in range(3):
            lim = self._limit[i]
            lo = max(-lim, self._u_prev[i] - step)
            hi = min(lim, self._u_prev[i] + step)
            ui = min(max(u_req[i], lo), hi)
            if ui != u_req[i] or abs(ui) >= lim * (1.0 - SAT_TOL):
                sat |= self._bits[i]
            u_out.append(ui)
        u = (u_out[0], u_out[1], u_out[2])  # delivered
        g = self._gain
        u_cmd = u if g == (1.0, 1.0, 1.0) else tuple(  # what the weak motors must be asked for
            min(max(x / e, -self.u_max), self.u_max) if e > 0.0 else 0.0 for x, e in zip(u, g, strict=True))
        self._u_prev = u
        if t is not None:
            self._t_prev = t
        mom = model.moment_from_torques(thrust, u)
        achieved = Wrench(force[0], force[1], force[2], mom[0], mom[1], mom[2])
        requested = wrench if finite else achieved
        clipped = any(u_out[i] != u_req[i] for i in range(3))
        self.axes_given_up = 0
        if clipped:
            req_m = (requested.l, requested.m, requested.n)
            for a in range(3):
                if abs(mom[a] - req_m[a]) > 1e-6 * (1.0 + abs(req_m[a])):
                    self.axes_given_up |= 1 << (3 + a)
        return AllocationResult(ActuatorSetpoint(thrust, self._empty_tilts, u_cmd), requested, achieved, sat,
                                finite and not clipped, 0)


ALLOCATORS.register("rotor_torque")(RotorTorqueAllocator)
