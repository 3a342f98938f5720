"""Reference trajectories of paper 000's experiments (section IV), in the paper's frame.

The paper's frame is NED-like (z down) with the start at its origin "in the air". We fly it
with the origin at `ORIGIN_NED` (7 m above home), so paper point p is NED p + ORIGIN_NED:
exp3's z in [1, 5] m stays between 6 and 2 m above the ground.

Each reference returns position, velocity, acceleration (m, m/s, m/s^2) and Euler angles and
their rates (rad, rad/s) at scenario time t (s), exactly differentiated.
"""

from __future__ import annotations

import math
from typing import NamedTuple

Vec3 = tuple[float, float, float]
ORIGIN_NED: Vec3 = (0.0, 0.0, -7.0)
OMEGA = 0.05 * math.pi  # rad/s, the paper's 0.05 pi t
ZERO3: Vec3 = (0.0, 0.0, 0.0)


class Reference(NamedTuple):
    pos: Vec3
    vel: Vec3
    acc: Vec3
    euler: Vec3
    euler_rate: Vec3


def to_ned(p: Vec3) -> Vec3:
    return (p[0] + ORIGIN_NED[0], p[1] + ORIGIN_NED[1], p[2] + ORIGIN_NED[2])


def exp1(t: float) -> Reference:
    """Hover at (1, 1, 1) while the attitude follows (A cos wt, A sin wt, A), A = 0.2 sqrt 2."""
    a = 0.2 * math.sqrt(2.0)
    c, s = math.cos(OMEGA * t), math.sin(OMEGA * t)
    return Reference(to_ned((1.0, 1.0, 1.0)), ZERO3, ZERO3, (a * c, a * s, a), (-a * OMEGA * s, a * OMEGA * c, 0.0))


def exp3(t: float) -> Reference:
    """Ellipse (0.5 cos wt, 0.5 sin wt, 3 - 2 cos wt), level attitude."""
    c, s = math.cos(OMEGA * t), math.sin(OMEGA * t)
    w, w2 = OMEGA, OMEGA * OMEGA
    return Reference(
        to_ned((0.5 * c, 0.5 * s, 3.0 - 2.0 * c)),
        (-0.5 * w * s, 0.5 * w * c, 2.0 * w * s),
        (-0.5 * w2 * c, -0.5 * w2 * s, 2.0 * w2 * c),
        ZERO3,
        ZERO3,
    )


# --- exp2: the zigzag of eq. (41) ----------------------------------------------------------
# Readable part of eq. (41): hold (1, 1) until 10 s; x = -0.4 t + 5 on (10, 15]; x = 0.4 t - 7,
# y = -0.4 t + 7 on (15, 20]. Continued in the same spirit (0.4 m/s along x per 5 s segment,
# y flipping sign on every other segment), z = 1 throughout: corners (1,1) (-1,1) (1,-1) (-1,-1)
# (1,1) ... every 5 s. Corners are rounded: the velocity changes by a quintic smoothstep over
# ZIGZAG_BLEND_S centred on the corner (the printed path has velocity steps, i.e. infinite
# acceleration no actuator can follow); the rounded path rejoins the printed one outside it.
ZIGZAG_BLEND_S = 1.0
ZIGZAG_CORNERS = [(10.0, (1.0, 1.0)), (15.0, (-1.0, 1.0)), (20.0, (1.0, -1.0)), (25.0, (-1.0, -1.0)),
                  (30.0, (1.0, 1.0)), (35.0, (-1.0, 1.0)), (40.0, (1.0, -1.0)), (45.0, (-1.0, -1.0))]


def _segment_velocity(k: int) -> tuple[float, float]:
    """Velocity on the segment that starts at corner k (zero before the first, after the last)."""
    if k < 0 or k >= len(ZIGZAG_CORNERS) - 1:
        return (0.0, 0.0)
    (t0, p0), (t1, p1) = ZIGZAG_CORNERS[k], ZIGZAG_CORNERS[k + 1]
    return ((p1[0] - p0[0]) / (t1 - t0), (p1[1] - p0[1]) / (t1 - t0))


def _printed_xy(t: float) -> tuple[float, float]:
    """The piecewise-linear path of eq. (41) (with its continuation)."""
    if t <= ZIGZAG_CORNERS[0][0]:
        return ZIGZAG_CORNERS[0][1]
    for (t0, p0), (t1, p1) in zip(ZIGZAG_CORNERS, ZIGZAG_CORNERS[1:], strict=False):
        if t <= t1:
            u = (t - t0) / (t1 - t0)
            return (p0[0] + u * (p1[0] - p0[0]), p0[1] + u * (p1[1] - p0[1]))
    return ZIGZAG_CORNERS[-1][1]


def exp2(t: float) -> Reference:
    x, y = _printed_xy(t)
    vx, vy = 0.0, 0.0
    ax, ay = 0.0, 0.0
    half = 0.5 * ZIGZAG_BLEND_S
    for k, (tc, _) in enumerate(ZIGZAG_CORNERS):
        v_in, v_out = _segment_velocity(k - 1), _segment_velocity(k)
        tau = t - tc
        if tau <= -half:
            continue
        if tau >= half:
            vx, vy = v_out
            continue
        s = (tau + half) / ZIGZAG_BLEND_S  # 0..1 across the blend
        step = s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
        dstep = 30.0 * s * s * (1.0 - s) * (1.0 - s) / ZIGZAG_BLEND_S
        integral = ZIGZAG_BLEND_S * s ** 4 * (2.5 + s * (-3.0 + s))  # int_0^s step, times T
        correction = integral - max(tau, 0.0)  # smoothed minus printed, per unit velocity change
        dvx, dvy = v_out[0] - v_in[0], v_out[1] - v_in[1]
        x += dvx * correction
        y += dvy * correction
        vx, vy = v_in[0] + dvx * step, v_in[1] + dvy * step
        ax, ay = dvx * dstep, dvy * dstep
    return Reference(to_ned((x, y, 1.0)), (vx, vy, 0.0), (ax, ay, 0.0), ZERO3, ZERO3)
