"""Metrics of a scenario run, computed from telemetry samples against the reference formula.

All times are scenario times (vehicle time minus t0, the moment the reference started).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from gcs_tools.scenarios.references import Reference

SETTLE_S = 10.0  # the paper's transient: metrics start here

Vec3 = tuple[float, float, float]


def wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def pos_error(ref: Callable[[float], Reference], t: float, p: Vec3) -> float:
    r = ref(t).pos
    return math.sqrt(sum((a - b) ** 2 for a, b in zip(p, r, strict=True)))


def att_error(ref: Callable[[float], Reference], t: float, e: Vec3) -> float:
    r = ref(t).euler
    return math.sqrt(sum(wrap(a - b) ** 2 for a, b in zip(e, r, strict=True)))


def rms(xs: Sequence[float]) -> float:
    return math.sqrt(sum(x * x for x in xs) / len(xs)) if xs else math.nan


def compute(ref: Callable[[float], Reference], duration_s: float, window: tuple[float, float] | None,
            pos: Sequence[tuple[float, Vec3]], att: Sequence[tuple[float, Vec3]],
            saturated: Sequence[tuple[float, int]]) -> dict[str, float]:
    """pos / att: (scenario time, value); saturated: (scenario time, bitmask)."""

    def outside(t: float) -> bool:
        return SETTLE_S <= t <= duration_s and not (window and window[0] <= t <= window[1])

    def inside(t: float) -> bool:
        return bool(window) and window[0] <= t <= window[1]  # type: ignore[index]

    e_pos_out = [pos_error(ref, t, p) for t, p in pos if outside(t)]
    e_att_out = [att_error(ref, t, a) for t, a in att if outside(t)]
    e_pos_in = [pos_error(ref, t, p) for t, p in pos if inside(t)]
    e_all = [pos_error(ref, t, p) for t, p in pos if SETTLE_S <= t <= duration_s]
    sat = [m for t, m in saturated if 0.0 <= t <= duration_s]
    return {
        "rms_pos_err_m": rms(e_pos_out),
        "rms_att_err_rad": rms(e_att_out),
        "max_pos_err_disturbance_m": max(e_pos_in) if e_pos_in else math.nan,
        "rms_integrated_err_m": rms(e_all),
        "max_integrated_err_m": max(e_all) if e_all else math.nan,
        "saturated_fraction": sum(1 for m in sat if m) / len(sat) if sat else math.nan,
        "samples": float(len(e_all)),
    }
