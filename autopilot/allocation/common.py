"""What every allocator does first: refuse a non-finite request (it becomes the zero wrench, so no
NaN ever reaches an actuator) and multiply a constant matrix, kept as rows of floats, by it (by a
6-vector, a wrench; or by a 9-vector, three arms' C)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from autopilot.types import ZERO_WRENCH, Wrench


def finite_request(wrench: Wrench) -> Wrench:
    """The wrench, or the zero wrench when any component is not finite (NaN and inf propagate through a
    sum; a sum that overflows is refused too: no actuator gives 1e308 N)."""
    return wrench if math.isfinite(sum(wrench)) else ZERO_WRENCH


def rows_times(rows: Sequence[Sequence[float]], u: Sequence[float]) -> list[float]:
    """M u for M given by its rows (plain floats: numpy costs more than this for a 6-vector)."""
    u0, u1, u2, u3, u4, u5 = u
    return [a * u0 + b * u1 + c * u2 + d * u3 + e * u4 + f * u5 for a, b, c, d, e, f in rows]


def rows_times9(rows: Sequence[Sequence[float]], c: Sequence[float]) -> list[float]:
    """M c for a 9-vector (three arms' C): written out, half the time of sum(map(mul, row, c)) per row."""
    c0, c1, c2, c3, c4, c5, c6, c7, c8 = c
    return [a * c0 + b * c1 + d * c2 + e * c3 + f * c4 + g * c5 + h * c6 + i * c7 + j * c8
            for a, b, d, e, f, g, h, i, j in rows]
