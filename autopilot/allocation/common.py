"""What every allocator does first: refuse a non-finite request (it becomes the zero wrench, so no
NaN ever reaches an actuator) and multiply a constant matrix, kept as rows of floats, by it (by a
6-vector, a wrench; or by a 9-vector, three arms' C).

The rows are fixed-length tuples (Row6, Row9), not any sequence: compiled (native/build.py), mypyc then
unpacks each row into unboxed floats and multiplies without a float object per product (a 9 x 6 product in
0.85 against 2.0 µs for the same loop over Sequence[Sequence[float]], which it runs as generic Python)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from autopilot.types import ZERO_WRENCH, Wrench

Row6 = tuple[float, float, float, float, float, float]
Row9 = tuple[float, float, float, float, float, float, float, float, float]


def finite_request(wrench: Wrench) -> Wrench:
    """The wrench, or the zero wrench when any component is not finite (NaN and inf propagate through a
    sum; a sum that overflows is refused too: no actuator gives 1e308 N)."""
    return wrench if math.isfinite(sum(wrench)) else ZERO_WRENCH


def rows6(matrix: np.ndarray) -> list[Row6]:
    """The rows of an n x 6 matrix as Row6 tuples of Python floats."""
    if matrix.ndim != 2 or matrix.shape[1] != 6:
        raise ValueError(f"expected n x 6 rows, got shape {matrix.shape}")
    return [(float(r[0]), float(r[1]), float(r[2]), float(r[3]), float(r[4]), float(r[5])) for r in matrix]


def rows9(matrix: np.ndarray) -> list[Row9]:
    """The rows of an n x 9 matrix as Row9 tuples of Python floats."""
    if matrix.ndim != 2 or matrix.shape[1] != 9:
        raise ValueError(f"expected n x 9 rows, got shape {matrix.shape}")
    return [(float(r[0]), float(r[1]), float(r[2]), float(r[3]), float(r[4]), float(r[5]), float(r[6]),
             float(r[7]), float(r[8])) for r in matrix]


def rows_times(rows: list[Row6], u: Sequence[float]) -> list[float]:
    """M u for M given by its rows (plain floats: numpy costs more than this for a 6-vector)."""
    u0, u1, u2, u3, u4, u5 = u
    out: list[float] = []
    for row in rows:
        a, b, c, d, e, f = row
        out.append(a * u0 + b * u1 + c * u2 + d * u3 + e * u4 + f * u5)
    return out


def largest_miss(achieved: Sequence[float], u: Sequence[float]) -> float:
    """max |achieved_a - u_a| over a wrench's six axes (compiled: comparisons of floats, not max over map
    objects; the first of equals kept, as max does)."""
    m = abs(achieved[0] - u[0])
    for k in range(1, 6):
        d = abs(achieved[k] - u[k])
        if d > m:
            m = d
    return m


def largest_magnitude(u: Sequence[float]) -> float:
    """max |u_a| over a wrench's six axes."""
    m = abs(u[0])
    for k in range(1, 6):
        d = abs(u[k])
        if d > m:
            m = d
    return m


def rows_times9(rows: list[Row9], c: Sequence[float]) -> list[float]:
    """M c for a 9-vector (three arms' C): written out, half the time of sum(map(mul, row, c)) per row."""
    c0, c1, c2, c3, c4, c5, c6, c7, c8 = c
    out: list[float] = []
    for row in rows:
        a, b, d, e, f, g, h, i, j = row
        out.append(a * c0 + b * c1 + d * c2 + e * c3 + f * c4 + g * c5 + h * c6 + i * c7 + j * c8)
    return out
