"""The autopilot's actuator-effectiveness model of the 2-DOF tilting tri-rotor (paper 000).

Each arm i carries thrust F_i along d_i = R(a1, alpha) R(a2, beta) d0. When the joint axes
satisfy a1 _|_ d0, a2 _|_ d0, a2 x d0 || a1 (true for paper 000), the direction expands as
    d = s(alpha) c(beta) e_alpha + s(beta) e_beta + c(alpha) c(beta) d0,
    e_alpha = a1 x d0,  e_beta = a2 x d0,
which is the reversible mapping C = Theta(tau) of eq. (24): per arm
    c = (F s(alpha) c(beta), F s(beta), F c(alpha) c(beta))
and U = B C is linear (eq. 28, whose printed K is twice B: ERRATA). B's columns are the
force e and moment r x e of each basis direction, built here from the airframe geometry.
"""

from __future__ import annotations

import math

import numpy as np

from airframes import Airframe
from autopilot.types import Wrench


class ArmBasis:
    """Per-arm basis (e_alpha, e_beta, d0) and position, in body FRD."""

    def __init__(self, position: np.ndarray, e_alpha: np.ndarray, e_beta: np.ndarray, d0: np.ndarray):
        self.position = position
        self.e_alpha = e_alpha
        self.e_beta = e_beta
        self.d0 = d0


def arm_bases(airframe: Airframe) -> list[ArmBasis]:
    """Check that every arm fits the reversible mapping and return its basis."""
    bases = []
    for rotor in airframe.rotors:
        if len(rotor.tilt_joints) != 2:
            raise ValueError(f"rotor {rotor.name}: the reversible mapping needs two tilt joints")
        d0 = np.array(rotor.thrust_axis_frd)
        a1 = np.array(rotor.tilt_joints[0].axis_frd)
        a2 = np.array(rotor.tilt_joints[1].axis_frd)
        e_a = np.cross(a1, d0)
        e_b = np.cross(a2, d0)
        ok = (
            abs(a1 @ d0) < 1e-6
            and abs(a2 @ d0) < 1e-6
            and abs(a1 @ a2) < 1e-6
            and np.linalg.norm(np.cross(e_b, a1)) < 1e-6
        )
        if not ok:
            raise ValueError(f"rotor {rotor.name}: joint axes do not fit the reversible mapping of eq. (24)")
        bases.append(ArmBasis(np.array(rotor.position_frd_m), e_a, e_b, d0))
    return bases


def effectiveness_matrix(airframe: Airframe) -> np.ndarray:
    """B (6 x 3n): U = B C with C = (c_alpha, c_beta, c_0) of each arm in turn."""
    cols = []
    for arm in arm_bases(airframe):
        for e in (arm.e_alpha, arm.e_beta, arm.d0):
            cols.append(np.concatenate([e, np.cross(arm.position, e)]))
    return np.array(cols).T


def theta_map(thrust: tuple[float, ...], tilts: tuple[tuple[float, ...], ...]) -> list[float]:
    """C = Theta(tau), eq. (24)."""
    c = []
    for f, (alpha, beta) in zip(thrust, tilts, strict=True):
        cb = math.cos(beta)
        c += [f * math.sin(alpha) * cb, f * math.sin(beta), f * math.cos(alpha) * cb]
    return c


def theta_inverse(c_alpha: float, c_beta: float, c_0: float) -> tuple[float, float, float]:
    """tau = Theta^-1(C) for one arm, eqs. (25)-(27) with atan2 (valid for c_0 >= 0)."""
    horiz = math.hypot(c_alpha, c_0)
    return (math.sqrt(c_alpha * c_alpha + c_beta * c_beta + c_0 * c_0),
            math.atan2(c_alpha, c_0), math.atan2(c_beta, horiz))


def paper000_wrench(tau: list[float] | tuple[float, ...], arm_length: float) -> Wrench:
    """Eq. (23) of paper 000 transcribed, tau = (F1, F2, F3, a1, a2, a3, b1, b2, b3)."""
    f1, f2, f3, a1, a2, a3, b1, b2, b3 = tau
    s, c, r3, ln = math.sin, math.cos, math.sqrt(3.0), arm_length
    return Wrench(
        f1 * s(a1) * c(b1) - r3 / 2 * f2 * s(b2) - 0.5 * f2 * s(a2) * c(b2)
        + r3 / 2 * f3 * s(b3) - 0.5 * f3 * s(a3) * c(b3),
        f1 * s(b1) - 0.5 * f2 * s(b2) + r3 / 2 * f2 * s(a2) * c(b2)
        - 0.5 * f3 * s(b3) - r3 / 2 * f3 * s(a3) * c(b3),
        -f1 * c(a1) * c(b1) - f2 * c(a2) * c(b2) - f3 * c(a3) * c(b3),
        -r3 / 2 * f2 * ln * c(a2) * c(b2) + r3 / 2 * f3 * ln * c(a3) * c(b3),
        f1 * ln * c(a1) * c(b1) - 0.5 * f2 * ln * c(a2) * c(b2) - 0.5 * f3 * ln * c(a3) * c(b3),
        f1 * ln * s(b1) + f2 * ln * s(b2) + f3 * ln * s(b3),
    )
