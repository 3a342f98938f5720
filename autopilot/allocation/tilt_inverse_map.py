"""Allocation for one tilt joint per arm (paper 001): rho = E^-1 U, then the inverse map per arm; health-aware.

1. rho = E^-1 U: E (single_tilt.py) is square and invertible on this geometry (six inputs for six
   degrees of freedom), so the wrench fixes rho uniquely; there is no null space to redistribute in.
2. Per arm, the inverse map of ERRATA: w^2 = hypot(rho_t, rho_v), alpha = atan2(rho_t, rho_v).
   Its feasible set is a circular sector of the (rho_v, rho_t) plane: alpha within the servo's
   travel (rho_v >= 0 for +-90 deg) and w^2 <= w_max^2. A request outside it is infeasible, and
   what is given up is decided by the prioritized bounded least squares of prioritized.py (roll and
   pitch before vertical thrust before yaw before horizontal force, errors in accelerations): with no
   null space, once the horizontal force is given up four equations are left for six inputs, and
   the solve redistributes in what that frees.
3. The servo rate limit: alpha moves at most rate * dt from the angle commanded on the previous
   tick (the servo follows that sequence exactly), and the arm's thrust is then the best one along
   the direction it can reach, w^2 = clip(rho_i . d(alpha), 0, w_max^2) (least squares per arm).
4. Below ``low_speed_rad_s`` the tilt keeps its last value (the angle of a near-zero vector is
   undefined), as paper 000's allocator does.

Actuator health (``set_health``, once per tick):
* a weak motor (efficiency e reaches sqrt(e) of its speed setpoint): the arm's w^2 limit is e w_max^2
  (what it delivers), and the speed commanded is the delivered one over sqrt(e);
* a dead motor: the arm leaves the allocation;
* a stuck servo: the arm's thrust direction is fixed at the stuck angle, rho_i = w^2 (sin a, cos a)
  with w^2 in [0, e w_max^2]: five inputs for six axes, so the unconstrained lexicographic solution
  (prioritized.lexicographic_inverse, built when the structure changes) already gives up a
  combination of the lowest level, horizontal force: the vehicle holds its attitude and height but
  cannot push sideways in one direction.
``set_health`` answers whether the level hover wrench can still be produced (the health monitor's
``uncontrollable``).
The achieved wrench is E rho_achieved; ``feasible`` is false whenever it differs from the request.
Plain floats per step; numpy only at construction and when the health changes.
"""

from __future__ import annotations

import math

import numpy as np

from airframes import Airframe
from autopilot.allocation.arm_sets import INTERVAL, SECTOR, ArmSet, contains, project
from autopilot.allocation.common import finite_request, largest_magnitude, largest_miss, rows6, rows_times
from autopilot.allocation.health_report import HealthAware, axes_not_achieved
from autopilot.allocation.prioritized import (
    PrioritizedLeastSquares,
    acceleration_scale,
    lexicographic_inverse,
    priority_levels,
)
from autopilot.allocation.single_tilt import effectiveness_matrix, tilt_arms
from autopilot.health.types import CONTROLLABLE, ActuatorHealth, nominal_health
from autopilot.registry import ALLOCATORS
from autopilot.types import ActuatorSetpoint, AllocationResult, Wrench

SAT_TOL = 1e-6


def project_sector(rv: float, rt: float, a_lo: float, a_hi: float, radius: float) -> tuple[float, float]:
    """Nearest point of {r <= radius, a_lo <= atan2(rt, rv) <= a_hi} (convex: a_hi - a_lo <= pi)."""
    rt, rv = project(ArmSet(SECTOR, a_lo, a_hi), radius, [rt, rv])
    return rv, rt


class _Plan:
    """The matrices of one structure: which arms are live, which have a fixed direction."""

    def __init__(self, live: list[int], sets: list[ArmSet], stuck: list[float], t: np.ndarray,
                 solver: PrioritizedLeastSquares, n_arms: int) -> None:
        self.live = live  # rotor of each arm in the allocation
        self.sets = sets
        self.stuck = stuck  # the fixed angle of an INTERVAL arm, NaN otherwise
        self.offsets = [sum(s.k for s in sets[:j]) for j in range(len(sets))]
        self.t_rows = rows6(t)
        self.solver = solver
        # every arm live and free to tilt (every tick of a healthy flight): v is (rho_t, rho_v) of arm i at 2 i
        self.free_arms = live == list(range(n_arms)) and all(s.kind == SECTOR for s in sets)


class TiltInverseMapAllocator(HealthAware):
    def __init__(self, airframe: Airframe, config: dict[str, object]) -> None:
        if airframe.servo is None:
            raise ValueError("tilt_inverse_map: the airframe has no servos")
        arms = tilt_arms(airframe)
        self.airframe = airframe
        self.n_arms = len(arms)
        e = effectiveness_matrix(airframe)
        if e.shape != (6, 6) or abs(np.linalg.det(e)) < 1e-12 * np.linalg.norm(e) ** 6:
            raise ValueError("tilt_inverse_map needs three single-joint arms with an invertible effectiveness")
        self.E = e
        self._e_rows = rows6(e)
        self._einv = np.linalg.inv(e)
        self.n_props = [a.n_props for a in arms]
        self.k_f = airframe.motor.thrust_coefficient
        self.w2_max = self.full_limit = airframe.motor.max_speed_rad_s ** 2  # set_health scales it per arm
        self.a_lo, self.a_hi = airframe.servo.min_rad, airframe.servo.max_rad
        self.max_step = airframe.servo.rate_limit_rad_s / airframe.autopilot.loop_rate_hz
        self.low_speed = float(config.get("low_speed_rad_s", 30.0))  # type: ignore[arg-type]
        self.levels = priority_levels(config)
        self.row_scale = acceleration_scale(airframe.vehicle.mass_kg, airframe.vehicle.inertia_kgm2)
        self._last_tilts = [0.0] * self.n_arms
        self._motor_bit = [0] * self.n_arms
        self._tilt_bit = [0] * self.n_arms
        for o in airframe.outputs:
            if o.kind == "motor":
                self._motor_bit[o.rotor] = 1 << o.channel
            else:
                self._tilt_bit[o.rotor] = 1 << o.channel
        self.health = nominal_health((1,) * self.n_arms)
        self._plan = self._build_plan(self.health)
        self._radius = [self.w2_max] * self.n_arms
        self._duals: list[list[float]] | None = None
        self.assessment = CONTROLLABLE
        self.axes_given_up = 0

    def reset(self) -> None:
        self._last_tilts = [0.0] * self.n_arms
        self._duals = None
        self.axes_given_up = 0

    # --- health -------------------------------------------------------------------------------

    def _build_plan(self, health: ActuatorHealth) -> _Plan:
        n = self.n_arms
        live, sets, stuck, blocks = [], [], [], []
        for i in range(n):
            if health.dead(i):
                continue
            block = self.E[:, [i, n + i]]  # (rho_t, rho_v) of arm i
            a_s = health.stuck_angle[i][0]
            live.append(i)
            stuck.append(a_s)
            if math.isfinite(a_s):
                sets.append(ArmSet(INTERVAL))
                blocks.append(block @ np.array([[math.sin(a_s)], [math.cos(a_s)]]))
            else:
                sets.append(ArmSet(SECTOR, self.a_lo, self.a_hi))
                blocks.append(block)
        a = np.hstack(blocks) if blocks else np.zeros((6, 0))
        if len(live) == n and all(s.kind == SECTOR for s in sets):
            t = self._einv[[k for i in range(n) for k in (i, n + i)]]  # E^-1, in the arms' order
        elif blocks:
            t = lexicographic_inverse(a, self.levels, self.row_scale, np.eye(a.shape[1]))
        else:
            t = np.zeros((0, 6))
        solver = PrioritizedLeastSquares(blocks, sets, [self.w2_max] * len(live), self.row_scale, self.levels)
        return _Plan(live, sets, stuck, t, solver, n)

    def _balance_achieved(self, wrench: tuple[float, ...]) -> list[float]:
        rho, _, _ = self._solve(wrench, None)
        return rows_times(self._e_rows, rho)

    # --- pieces ------------------------------------------------------------------------------

    def _inside(self, v: list[float], radii: list[float]) -> bool:
        """Whether the pseudo-inverse's v lies in every arm's set (arm_sets.contains of each arm)."""
        plan = self._plan
        if not plan.free_arms:
            return all(contains(s, r, v[o:o + s.k]) for s, r, o in zip(plan.sets, radii, plan.offsets, strict=True))
        # contains() of a SECTOR written out for the arms at 2 i: no slice, no generator (half this call's time)
        lo, hi = self.a_lo - 1e-12, self.a_hi + 1e-12
        for i in range(len(radii)):
            rt, rv = v[2 * i], v[2 * i + 1]
            r = radii[i]
            if rt * rt + rv * rv > r * r:
                return False
            if rt == 0.0 and rv == 0.0:
                continue  # no thrust: in every sector (its apex)
            ang = math.atan2(rt, rv)
            if not lo <= ang <= hi:  # (NaN fails too)
                return False
        return True

    def _solve(self, u: tuple[float, ...], duals: list[list[float]] | None
               ) -> tuple[list[float], bool, list[list[float]] | None]:
        """rho (all arms, 2n: rho_t of each arm, then rho_v) for the request; exact; the solver's duals."""
        plan = self._plan
        n = self.n_arms
        v = rows_times(plan.t_rows, u)
        radii = [self._radius[i] for i in plan.live]
        inside = self._inside(v, radii)
        if not inside:
            parts, duals, _ = plan.solver.solve(u, radii, duals)
            v = [x for part in parts for x in part]
        if plan.free_arms:  # v is (rho_t, rho_v) of each arm in turn: every rho_t, then every rho_v
            return v[0::2] + v[1::2], inside, duals
        rho = [0.0] * (2 * n)
        for i, s, o, a_s in zip(plan.live, plan.sets, plan.offsets, plan.stuck, strict=True):
            if s.kind == SECTOR:
                rho[i], rho[n + i] = v[o], v[o + 1]
            else:
                rho[i], rho[n + i] = v[o] * math.sin(a_s), v[o] * math.cos(a_s)
        return rho, inside, duals

    # --- contract ------------------------------------------------------------------------------

    def allocate(self, wrench: Wrench, state: object = None) -> AllocationResult:
        wrench = finite_request(wrench)
        rho, exact, self._duals = self._solve(tuple(wrench), self._duals)
        n = self.n_arms
        health = self.health
        sat = 0
        thrust = []
        tilts = []
        achieved_rho = [0.0] * (2 * n)
        low2 = self.low_speed * self.low_speed
        for i in range(n):
            rt, rv = rho[i], rho[n + i]
            prev = self._last_tilts[i]
            stuck = health.stuck_angle[i][0]
            r_max = self._radius[i]
            if math.isfinite(stuck):
                alpha = stuck
                sat |= self._tilt_bit[i]
            else:
                # no direction to follow at (near) zero thrust: keep the tilt
                alpha = prev if rv * rv + rt * rt < low2 * low2 else math.atan2(rt, rv)
                lo, hi = prev - self.max_step, prev + self.max_step
                if alpha < lo:
                    alpha = lo
                    sat |= self._tilt_bit[i]
                elif alpha > hi:
                    alpha = hi
                    sat |= self._tilt_bit[i]
            ca, sa = math.cos(alpha), math.sin(alpha)
            w2 = rv * ca + rt * sa  # the best thrust along the direction this arm can reach
            if w2 < 0.0:
                w2 = 0.0
            if w2 >= r_max:
                w2 = r_max
            if w2 >= r_max * (1.0 - SAT_TOL) or w2 <= 0.0:
                sat |= self._motor_bit[i]
            if alpha <= self.a_lo + SAT_TOL or alpha >= self.a_hi - SAT_TOL:
                sat |= self._tilt_bit[i]
            self._last_tilts[i] = alpha
            achieved_rho[i], achieved_rho[n + i] = w2 * sa, w2 * ca
            if abs(achieved_rho[i] - rt) > 1e-6 * (1.0 + abs(rt)) or \
                    abs(achieved_rho[n + i] - rv) > 1e-6 * (1.0 + abs(rv)):
                exact = False
            e = health.motor_efficiency[i]
            w2_cmd = min(w2 / e, self.w2_max) if 0.0 < e < 1.0 else w2
            thrust.append(self.n_props[i] * self.k_f * w2_cmd)
            tilts.append((alpha,))
        ach = rows_times(self._e_rows, achieved_rho)
        achieved = Wrench(ach[0], ach[1], ach[2], ach[3], ach[4], ach[5])
        u = tuple(wrench)
        if exact and largest_miss(ach, u) > 1e-6 * (1.0 + largest_magnitude(u)):
            exact = False  # a structure with fewer inputs than axes: the lexicographic solution gave some up
        self.axes_given_up = 0 if exact else axes_not_achieved(u, ach, self.row_scale)
        return AllocationResult(ActuatorSetpoint(tuple(thrust), tuple(tilts)), wrench, achieved, sat, exact, 0)


ALLOCATORS.register("tilt_inverse_map")(TiltInverseMapAllocator)
