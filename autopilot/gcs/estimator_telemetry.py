"""The estimator on MAVLink: ESTIMATOR_STATUS and ODOMETRY (as PX4 streams them from EKF2), and the
simulator's truth relayed beside them (TRI_LOCAL_TRUTH), so a ground station or a test compares
the estimate it flies on (LOCAL_POSITION_NED, ATTITUDE, ODOMETRY) with what really happened.

An estimator without ``status()`` / ``odometry()`` (the ground-truth one) sends neither: it has
no test ratios or covariances to report.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from autopilot.gcs.telemetry import stream
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot


@stream("ESTIMATOR_STATUS", 2.0)
def estimator_status(ap: Autopilot) -> Any:
    status = getattr(ap.estimator, "status", None)
    if status is None:
        return None
    return ml.MAVLink_estimator_status_message(ap.time_usec, *status())


@stream("ODOMETRY", 10.0)
def odometry(ap: Autopilot) -> Any:
    odo = getattr(ap.estimator, "odometry", None)
    if odo is None:
        return None
    return ml.MAVLink_odometry_message(ap.time_usec, ml.MAV_FRAME_LOCAL_NED, ml.MAV_FRAME_BODY_FRD, *odo())


@stream("TRI_LOCAL_TRUTH", 10.0)
def local_truth(ap: Autopilot) -> Any:
    return ap.last_truth  # the simulator's, as it came (None before the first)
