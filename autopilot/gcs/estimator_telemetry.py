"""The estimator on MAVLink: ESTIMATOR_STATUS and ODOMETRY (as PX4 streams them from EKF2), and the
simulator's truth relayed beside them (TRI_LOCAL_TRUTH), so a ground station or a test compares
the estimate it flies on (LOCAL_POSITION_NED, ATTITUDE, ODOMETRY) with what really happened.
A station that speaks ArduPilot's (mode_style.py) gets EKF_STATUS_REPORT in ESTIMATOR_STATUS's place, as
ArduPilot sends it: DroneKit's ``is_armable`` waits for its predicted-position flag, MAVProxy's and Mission
Planner's EKF indicators read it.

An estimator without ``status()`` / ``odometry()`` (the ground-truth one) sends neither: it has
no test ratios or covariances to report (so an ArduPilot station gets no EKF_STATUS_REPORT either).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from autopilot.gcs.telemetry import ardupilot_variant, stream
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot


@stream("ESTIMATOR_STATUS", 2.0)
def estimator_status(ap: Autopilot) -> Any:
    status = getattr(ap.estimator, "status", None)
    if status is None:
        return None
    return ml.MAVLink_estimator_status_message(ap.time_usec, *status())


# ArduPilot's EKF_STATUS_FLAGS (ardupilotmega.xml): bits 0-9 mean what ESTIMATOR_STATUS_FLAGS' do; above them
# they differ (ESTIMATOR_GPS_GLITCH's 1024 is ArduPilot's EKF_UNINITIALIZED)
EKF_SHARED_BITS = 0x3FF
EKF_PREDICTED_POSITION = ml.ESTIMATOR_PRED_POS_HORIZ_REL | ml.ESTIMATOR_PRED_POS_HORIZ_ABS
EKF_UNINITIALIZED = 1024
EKF_GPS_GLITCHING = 32768


@ardupilot_variant("ESTIMATOR_STATUS")
def ekf_status_report(ap: Autopilot, msg: Any) -> Any:
    return ekf_report_of(msg, ap.estimator_healthy)


def ekf_report_of(msg: Any, arming_ready: bool) -> Any:
    """ESTIMATOR_STATUS as ArduPilot's EKF_STATUS_REPORT: its flags, and as the "variances" the innovation test
    ratios |innovation| / (gate sigma) as they are: what ArduPilot's EKF3 reports there (the square roots of
    its squared test ratios; ground stations warn from 0.5 and flag 0.8 or more).
    The predicted-position flags are ArduPilot's EKF pre-arm (DroneKit's ``is_armable``, after which its
    scripts send one arm request and wait): set only while the arming checks pass on the estimator
    (``arming_ready``), not from the first GPS fusion (an arm refused "estimator settling on GPS" left
    DroneKit waiting for ever)."""
    flags = int(msg.flags)
    ekf = flags & EKF_SHARED_BITS
    if not arming_ready:
        ekf &= ~EKF_PREDICTED_POSITION
    if flags & ml.ESTIMATOR_GPS_GLITCH:
        ekf |= EKF_GPS_GLITCHING
    if not flags & ml.ESTIMATOR_ATTITUDE:
        ekf |= EKF_UNINITIALIZED
    return ml.MAVLink_ekf_status_report_message(
        ekf, msg.vel_ratio, msg.pos_horiz_ratio, msg.pos_vert_ratio, msg.mag_ratio, msg.hagl_ratio, 0.0)


@stream("ODOMETRY", 10.0)
def odometry(ap: Autopilot) -> Any:
    odo = getattr(ap.estimator, "odometry", None)
    if odo is None:
        return None
    return ml.MAVLink_odometry_message(ap.time_usec, ml.MAV_FRAME_LOCAL_NED, ml.MAV_FRAME_BODY_FRD, *odo())


@stream("TRI_LOCAL_TRUTH", 10.0)
def local_truth(ap: Autopilot) -> Any:
    return ap.last_truth  # the simulator's, as it came (None before the first)
