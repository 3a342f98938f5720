"""The feasible set of one arm's allocation variables, its Euclidean projection and that projection's
Jacobian (what the prioritized solver's Newton step needs). Plain floats.

Every arm's contribution to the wrench is linear in a few variables v (k of them), which must lie in
a convex set whose only scale is the arm's thrust limit R (a weak motor: R = e R_max):

* ``HALF_BALL`` (k = 3): |v| <= R, v[2] >= 0. Paper 000's arm, v = (c_alpha, c_beta, c_0): both tilts
  within +-90 deg is c_0 >= 0 (the existing allocator's set S_i).
* ``SECTOR`` (k = 2): |v| <= R, lo <= atan2(v[0], v[1]) <= hi, hi - lo <= pi (convex). Paper 001's arm,
  v = (rho_t, rho_v) and the servo's travel; or a two-joint arm with its first joint stuck, v = the
  thrust along the second joint's two directions and the second joint's travel.
* ``INTERVAL`` (k = 1): 0 <= v <= R. An arm whose thrust direction is fixed (a stuck servo on a one-joint
  arm, a stuck second joint): v is the thrust along it.

The Jacobian of the projection is piecewise constant or a scaled tangent projector, returned in a
closed form (which the solver turns into rank-one updates of precomputed Gram matrices).
"""

from __future__ import annotations

import math
from typing import Any, Final, NamedTuple

HALF_BALL: Final = 0  # Final: inlined where compiled (a plain module global is a dict lookup)
SECTOR: Final = 1
INTERVAL: Final = 2
DIMENSION = {HALF_BALL: 3, SECTOR: 2, INTERVAL: 1}

# Restrictions of an arm's set for the levels below one that could not be met (prioritized.py): the arm
# held at a point, on the flat face of its half ball (v[2] = 0), or on a boundary ray of its sector (q).
POINT: Final = 0
FACE: Final = 1
RAY: Final = 2
Restriction = tuple[int, Any]


class ArmSet(NamedTuple):
    kind: int
    lo: float = 0.0  # SECTOR: angle limits (rad) of atan2(v0, v1)
    hi: float = 0.0

    @property
    def k(self) -> int:
        kind = self.kind  # (not DIMENSION[kind]: a dict lookup on every use in the solvers' loops)
        return 3 if kind == HALF_BALL else 2 if kind == SECTOR else 1


# Jacobian forms of the projection (what the Newton step needs of it), with s a scalar and q a unit
# vector in the arm's variables: J = 0; I; s (I - q q^T); F (the face of a half ball: drops v[2]);
# s (F - q q^T); q q^T (a ray).
J_ZERO: Final = 0
J_EYE: Final = 1
J_TANGENT: Final = 2
J_FACE: Final = 3
J_FACE_TANGENT: Final = 4
J_RAY: Final = 5
_NONE: tuple[float, ...] = ()


def project_with_jacobian(arm: ArmSet, radius: float, p: list[float]
                          ) -> tuple[list[float], int, float, tuple[float, ...]]:
    """Nearest point of the arm's set to p, and the Jacobian of that map at p as (form, s, q)."""
    kind = arm.kind
    if kind == HALF_BALL:
        p0, p1, p2 = p
        if p2 >= 0.0:
            n = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
            if n <= radius:
                return [p0, p1, p2], J_EYE, 1.0, _NONE
            k = radius / n
            return [p0 * k, p1 * k, p2 * k], J_TANGENT, k, (p0 / n, p1 / n, p2 / n)
        hn = math.hypot(p0, p1)
        if hn <= radius:
            return [p0, p1, 0.0], J_FACE, 1.0, _NONE
        k = radius / hn
        return [p0 * k, p1 * k, 0.0], J_FACE_TANGENT, k, (p0 / hn, p1 / hn, 0.0)
    if kind == SECTOR:
        p0, p1 = p
        ang = math.atan2(p0, p1)
        if arm.lo <= ang <= arm.hi:
            n = math.hypot(p0, p1)
            if n <= radius:
                return [p0, p1], J_EYE, 1.0, _NONE
            k = radius / n
            return [p0 * k, p1 * k], J_TANGENT, k, (p0 / n, p1 / n)
        best: list[float] = [0.0, 0.0]
        best_form, best_q = J_ZERO, _NONE
        best_d = math.inf
        for b in (arm.lo, arm.hi):  # the nearer boundary ray, clamped to [0, radius]
            ux, uy = math.sin(b), math.cos(b)
            t = p0 * ux + p1 * uy
            form = J_RAY if 0.0 < t < radius else J_ZERO
            t = min(max(t, 0.0), radius)
            d = (t * ux - p0) ** 2 + (t * uy - p1) ** 2
            if d < best_d:
                best, best_form, best_q, best_d = [t * ux, t * uy], form, (ux, uy), d
        return best, best_form, 1.0, best_q
    (x,) = p
    if x <= 0.0:
        return [0.0], J_ZERO, 0.0, _NONE
    if x >= radius:
        return [radius], J_ZERO, 0.0, _NONE
    return [x], J_EYE, 1.0, _NONE


def project(arm: ArmSet, radius: float, p: list[float]) -> list[float]:
    """Nearest point of the arm's set to p."""
    return project_with_jacobian(arm, radius, p)[0]


def contains(arm: ArmSet, radius: float, v: list[float] | tuple[float, ...], tol: float = 0.0) -> bool:
    kind = arm.kind
    if kind == HALF_BALL:
        return v[2] >= -tol and v[0] * v[0] + v[1] * v[1] + v[2] * v[2] <= (radius + tol) ** 2
    if kind == SECTOR:
        if v[0] * v[0] + v[1] * v[1] > (radius + tol) ** 2:
            return False
        if abs(v[0]) + abs(v[1]) <= tol:
            return True
        ang = math.atan2(v[0], v[1])
        return arm.lo - 1e-12 <= ang <= arm.hi + 1e-12
    return -tol <= v[0] <= radius + tol

