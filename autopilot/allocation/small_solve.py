"""Cholesky solve of a small symmetric positive definite system in plain floats (the allocators' Newton
steps: at most 6 x 6 per tick, where a numpy call would cost more than the arithmetic)."""

from __future__ import annotations

import math


def solve_spd(h: list[float], g: list[float]) -> list[float]:
    """x with H x = g, H n x n row-major in ``h`` (n = len(g)); a pivot that rounding made non-positive
    is replaced by a tiny one (the systems here are positive definite by construction: a Gram matrix
    plus a positive diagonal)."""
    n = len(g)
    low = [0.0] * (n * n)  # row-major, lower triangle
    for i in range(n):
        oi = i * n
        for j in range(i + 1):
            oj = j * n
            s = h[oi + j]
            for k in range(j):
                s -= low[oi + k] * low[oj + k]
            if i == j:
                low[oi + i] = math.sqrt(s) if s > 1e-300 else 1e-150
            else:
                low[oi + j] = s / low[oj + j]
    z = [0.0] * n
    for i in range(n):
        oi = i * n
        s = g[i]
        for k in range(i):
            s -= low[oi + k] * z[k]
        z[i] = s / low[oi + i]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        s = z[i]
        for k in range(i + 1, n):
            s -= low[k * n + i] * x[k]
        x[i] = s / low[i * n + i]
    return x
