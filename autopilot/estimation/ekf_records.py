"""What the EKF reports, and the bookkeeping of its gates.

The records are what the lead's telemetry sends: ``EstimatorStatus`` is MAVLink ESTIMATOR_STATUS
after its time stamp, field for field; ``Odometry`` is ODOMETRY's payload (frame_id
MAV_FRAME_LOCAL_NED, child_frame_id MAV_FRAME_BODY_FRD). ``GateBook`` keeps, per aiding source,
the last test ratio, fused and rejected counts and the times a rejection streak began and ended.
"""

from __future__ import annotations

import math
from typing import Final, NamedTuple

import numpy as np

from autopilot.estimation.ekf_core import N_STATES, POS, TH, VEL
from autopilot.types import Vec3

# aiding sources: indices into GateBook's lists and SourceCounts' fields
GPS_POS, GPS_ALT, GPS_VEL, BARO, MAG, ZUPT, CONST_POS = range(7)
N_SOURCES = 7
AIDING = (GPS_POS, GPS_ALT, GPS_VEL, BARO, MAG)


class TestRatios(NamedTuple):
    """|innovation| / (gate * sigma) of each source's last attempt; > 1: rejected (0 before any)."""

    vel: float  # GPS velocity, max over the axes
    pos_horiz: float  # GPS north / east, max
    pos_vert: float  # max of baro and GPS altitude
    mag: float  # heading (pushed above 1 when the field's strength or inclination is off)
    baro: float
    gps_alt: float


class Innovations(NamedTuple):
    """Last innovations (measured - predicted) and their variances S = H P H^T + R."""

    gps_pos: Vec3  # m, NED, against the estimate of the fix's time
    gps_vel: Vec3  # m/s, NED
    baro: float  # m, altitude (up)
    mag_heading: float  # rad
    gps_pos_var: Vec3
    gps_vel_var: Vec3
    baro_var: float
    mag_heading_var: float


class SourceCounts(NamedTuple):
    gps_pos: int  # north/east pairs
    gps_alt: int
    gps_vel: int  # 3-axis groups
    baro: int
    mag: int
    zupt: int
    const_pos: int


class EstimatorStatus(NamedTuple):
    """MAVLink ESTIMATOR_STATUS after time_usec, in order (hagl, airspeed: no sensor, 0)."""

    flags: int
    vel_ratio: float
    pos_horiz_ratio: float
    pos_vert_ratio: float
    mag_ratio: float
    hagl_ratio: float
    tas_ratio: float
    pos_horiz_accuracy: float
    pos_vert_accuracy: float


class Odometry(NamedTuple):
    """MAVLink ODOMETRY after time_usec, frame_id and child_frame_id (LOCAL_NED, BODY_FRD)."""

    x: float
    y: float
    z: float
    q: tuple[float, float, float, float]
    vx: float  # body FRD, m/s
    vy: float
    vz: float
    rollspeed: float
    pitchspeed: float
    yawspeed: float
    pose_covariance: list[float]  # 21: upper triangle, row-major, of [x y z roll pitch yaw]
    velocity_covariance: list[float]  # 21: of [vx vy vz (body) rollspeed pitchspeed yawspeed]
    reset_counter: int
    estimator_type: int  # MAV_ESTIMATOR_TYPE_AUTOPILOT
    quality: int  # 100 healthy, 50 valid, 0 otherwise


FAULT_STREAK = 3  # consecutive rejections that make a fault (a lone 3-sigma outlier does not)


class GateBook:
    """Per source: last test ratio, counts, last fused / rejected time, the current rejection streak
    (its start and length) and how long a fault stays reported after its streak ends."""

    def __init__(self, fault_hold_us: int) -> None:
        self.fault_hold_us = fault_hold_us
        self.ratio = [0.0] * N_SOURCES
        self.fused = [0] * N_SOURCES
        self.rejected = [0] * N_SOURCES
        self.last_fused_us: list[int | None] = [None] * N_SOURCES
        self.last_rejected_us: list[int | None] = [None] * N_SOURCES
        self.rejecting_since_us: list[int | None] = [None] * N_SOURCES
        self.streak = [0] * N_SOURCES
        self.fault_until_us: list[int | None] = [None] * N_SOURCES

    def verdict(self, src: int, ratio: float, t_us: int) -> bool:
        """Record a gate decision; True: fuse."""
        self.ratio[src] = ratio
        if ratio <= 1.0:
            self.fused[src] += 1
            self.last_fused_us[src] = t_us
            self.rejecting_since_us[src] = None
            self.streak[src] = 0
            return True
        self.rejected[src] += 1
        self.last_rejected_us[src] = t_us
        if self.rejecting_since_us[src] is None:
            self.rejecting_since_us[src] = t_us
        self.streak[src] += 1
        if self.streak[src] >= FAULT_STREAK:
            self.fault_until_us[src] = t_us + self.fault_hold_us
        return False

    def in_fault(self, src: int, t_us: int) -> bool:
        """FAULT_STREAK or more rejections in a row, now or within the hold time."""
        until = self.fault_until_us[src]
        return until is not None and t_us <= until

    def accepted_without_gate(self, src: int, t_us: int) -> None:
        """A reset or an ungated pseudo-measurement: counts as aiding now, ends a rejection streak."""
        self.ratio[src] = 0.0
        self.last_fused_us[src] = t_us
        self.rejecting_since_us[src] = None
        self.streak[src] = 0

    def rejecting_for_us(self, src: int, t_us: int) -> int:
        since = self.rejecting_since_us[src]
        return 0 if since is None else t_us - since

    def last_of(self, a: int, b: int) -> int | None:
        """The later of two sources' last fusions (None if neither fused yet). Two named, not *sources: the
        validity checks ask it every period, and the generic form took 0.5 µs compiled."""
        ta, tb = self.last_fused_us[a], self.last_fused_us[b]
        if ta is None:
            return tb
        if tb is None:
            return ta
        return ta if ta >= tb else tb


_UPPER_6: Final = np.triu_indices(6)  # ODOMETRY's row-major upper triangle (numpy builds it anew on each call)


def odometry_covariances(P: np.ndarray, r_body_to_ned: tuple[float, ...], roll: float, pitch: float,
                         rate_var: float) -> tuple[list[float], list[float]]:
    """ODOMETRY's 21-element pose and velocity covariances from the error covariance.

    Pose [x y z roll pitch yaw]: position as is; d(euler) = W(roll, pitch) R^T dtheta for the
    NED-frame attitude error (W the body-rate -> Euler-rate map). Velocity [vx vy vz] in body FRD:
    R^T P_vv R; rates: gyro bias variance plus the rate noise of one sample (``rate_var``)."""
    r = np.array(r_body_to_ned).reshape(3, 3)
    cr, sr, tp = math.cos(roll), math.sin(roll), math.tan(pitch)
    cp = math.cos(pitch)
    cp = cp if abs(cp) > 1e-6 else 1e-6
    w = np.array([[1.0, sr * tp, cr * tp], [0.0, cr, -sr], [0.0, sr / cp, cr / cp]])
    jp = np.zeros((6, N_STATES))
    jp[0:3, POS:POS + 3] = np.eye(3)
    jp[3:6, TH:TH + 3] = w @ r.T
    pose = jp @ P @ jp.T
    twist = np.zeros((6, 6))
    twist[0:3, 0:3] = r.T @ P[VEL:VEL + 3, VEL:VEL + 3] @ r
    twist[3:6, 3:6] = P[9:12, 9:12] + np.eye(3) * rate_var
    return pose[_UPPER_6].tolist(), twist[_UPPER_6].tolist()
