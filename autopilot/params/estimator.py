"""The EKF's tuning as parameters (PX4's EKF2_* names where PX4 has one), present on every airframe
whichever estimator its file names, since EST_TYPE can switch to the EKF at any time.

A set value goes into the airframe's estimator section (what the next EKF is built from) and, if
the EKF runs, rebuilds it: as PX4's EKF2 parameters need a reboot, a new filter starts and aligns
again (disarmed only).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from autopilot.estimation.ekf import EkfEstimator
from autopilot.estimation.ekf_tuning import EkfTuning
from autopilot.params.spec import Apply, ParamSpec
from autopilot.params.stages import spec

if TYPE_CHECKING:
    from autopilot.app import Autopilot

# name, tuning field, range, unit, description
EKF_PARAMS = (
    ("EKF2_GPS_DELAY", "gps_delay_s", 0.0, 0.3, "s", "Delay of a GPS fix after the time it describes"),
    ("EKF2_NOAID_TOUT", "noaid_timeout_s", 0.5, 10.0, "s", "Dead reckoning this long without GPS: position invalid"),
    ("EKF2_GPS_P_GATE", "gps_pos_gate", 1.0, 10.0, "SD", "Gate of the GPS position innovation"),
    ("EKF2_GPS_V_GATE", "gps_vel_gate", 1.0, 10.0, "SD", "Gate of the GPS velocity innovation"),
    ("EKF2_BARO_GATE", "baro_gate", 1.0, 10.0, "SD", "Gate of the barometer innovation"),
    ("EKF2_MAG_GATE", "mag_gate", 1.0, 10.0, "SD", "Gate of the heading innovation"),
    ("EKF2_TAU_POS", "output_tau_s", 0.0, 2.0, "s", "Time constant of the output lag the controllers fly on"),
    ("EKF2_OUT_VCONS", "output_velocity_consistent", 0.0, 1.0, "",
     "1: the output velocity is the output position's derivative; 0: the filter's velocity"),
)


def ekf_params(ap: Autopilot) -> list[ParamSpec]:
    section = ap.airframe.autopilot.estimator
    tuning = EkfTuning.from_airframe(ap.airframe, section)
    out = []
    for name, key, lo, hi, unit, text in EKF_PARAMS:
        integer = isinstance(getattr(tuning, key), int)
        out.append(spec(name, float(getattr(tuning, key)), lo, hi, f"EKF: {text} (rebuilds a running EKF)",
                        _setter(ap, key, integer), unit=unit, integer=integer, disarmed_only=True,
                        source=f"estimator.{key}"))
    return out


def _setter(ap: Autopilot, key: str, integer: bool) -> Apply:
    def apply(v: float) -> None:
        section = ap.airframe.autopilot.estimator
        value = int(v) if integer else float(v)
        if section.get(key) == value:
            return
        section[key] = value
        if isinstance(ap.estimator, EkfEstimator):
            ap.select_estimator("ekf")

    return apply
