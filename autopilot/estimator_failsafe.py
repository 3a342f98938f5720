"""What the commander does when the state estimate degrades: PX4's preflight estimator check and a
navigation-loss failsafe, on any estimator (the ground-truth one never degrades).

Arming is refused with the estimator's reason until it is healthy (``healthy`` /
``unhealthy_reason``: aligned, GPS-aided and settled, no sensor rejected; PX4's "Preflight Fail:
ekf2 ..." checks).

In the air (armed and flying), per tick:

* **GPS lost** (``gps_lost_s`` > 0: no usable fix for the EKF's gps_timeout_s): announced
  (CRITICAL, "GPS lost: dead reckoning"), and the vehicle holds where it believes it is
  (AUTO.LOITER, or a circle where the airframe cannot hover), unless it is landing or returning:
  a mission leg or an offboard stream is not followed on dead reckoning. PX4 keeps flying the
  mission on dead reckoning and ArduPilot lands at once; a hold is the middle: nothing moves the
  vehicle while the estimate drifts, and the ground station decides when GPS returns.
* **Position estimate lost** (``valid`` False: dead reckoning longer than the EKF's
  noaid_timeout_s, PX4's EKF2_NOAID_TOUT of 5 s): announced (EMERGENCY, "position estimate lost:
  landing") and AUTO.LAND, PX4's navigation-loss action (COM_POSCTL_NAVL / NAV_RCL_ACT land) without
  a pilot: the descent holds the estimated position, which the filter keeps constant
  (CONST_POS_MODE), on the barometer's height.
* **GPS regained** (``gps_lost_s`` back to 0): announced (INFO, "GPS regained: <mode> continues");
  the mode stays, as after every failsafe here. The filter blends the returning fix in.

* **Compass or barometer rejected** (the EKF's ``mag_fault`` / ``baro_fault``: three rejections in a
  row) for 1 s: WARNING "compass rejected …" / "barometer rejected …", INFO when fused again (a
  touchdown gives the barometer a short streak: no announcement). No mode
  change: the filter holds the heading on the gyros, the height on GPS and the IMU.

Each is taken once per loss, and only after the estimate was valid once (alignment is no
loss). Reading is defensive: an estimator without ``gps_lost_s`` never loses GPS; one without
``healthy`` is healthy when ``valid``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from autopilot.modes import FlightMode
from autopilot.types import VehicleState

if TYPE_CHECKING:
    from autopilot.commander import Commander

EMERGENCY, CRITICAL, WARNING, INFO = 0, 2, 4, 6  # MAV_SEVERITY

# a rejection streak this long before it is announced: a touchdown's brief baro streak is no fault
SENSOR_FAULT_ANNOUNCE_S = 1.0
# sensor faults the estimator reports (attribute, announced when it starts, when it ends): the
# vehicle flies on, the filter holds that quantity on its other sources
SENSOR_FAULTS = (
    ("mag_fault", "compass rejected (magnetic disturbance?): heading held on the gyros", "compass fused again"),
    ("baro_fault", "barometer rejected (a step?): height held on GPS and the IMU", "barometer fused again"),
)


def unhealthy_reason(estimator: Any) -> str:
    """Why the estimate is not good enough to arm on ("" if it is)."""
    if estimator is None:
        return ""
    if bool(getattr(estimator, "healthy", getattr(estimator, "valid", True))):
        return ""
    return str(getattr(estimator, "unhealthy_reason", "") or "state estimate not valid")


class EstimatorFailsafe:
    def __init__(self, commander: Commander) -> None:
        self.c = commander
        self.gps_lost = False
        self.position_lost = False
        self._was_valid = False  # before the first valid estimate (alignment) nothing is "lost"
        self._sensor_fault = {attr: False for attr, _, _ in SENSOR_FAULTS}
        self._fault_since: dict[str, float | None] = {attr: None for attr, _, _ in SENSOR_FAULTS}

    def arming_refusal(self) -> str:
        why = unhealthy_reason(self.c.estimator)
        return f"arming refused: {why}" if why else ""

    def update(self, t: float, state: VehicleState) -> None:
        est = self.c.estimator
        if est is None:
            return
        c, st = self.c, self.c.status
        lost = float(getattr(est, "gps_lost_s", 0.0)) > 0.0
        valid = bool(getattr(est, "valid", True))
        flying = st.armed and st.flying
        if not self._was_valid:
            self._was_valid = valid
            return
        for attr, started, ended in SENSOR_FAULTS:
            bad = bool(getattr(est, attr, False))
            since = self._fault_since[attr]
            if bad and since is None:
                since = t
            self._fault_since[attr] = since if bad else None
            if bad and since is not None and not self._sensor_fault[attr] and t - since >= SENSOR_FAULT_ANNOUNCE_S:
                self._sensor_fault[attr] = True
                c.notify(WARNING, started)
            elif not bad and self._sensor_fault[attr]:
                self._sensor_fault[attr] = False
                c.notify(INFO, ended)
        if lost and not self.gps_lost:
            self.gps_lost = True
            c.notify(CRITICAL, "GPS lost: dead reckoning" + (f", {self._hold(t)}" if flying else ""))
        elif not lost and self.gps_lost:
            self.gps_lost = False
            c.notify(INFO, "GPS regained" + (f": {st.mode.label} continues" if st.armed else ""))
        if not valid and not self.position_lost:
            self.position_lost = True
            if flying:
                if not (c.landing or st.mode == FlightMode.AUTO_LAND):
                    c.set_mode(FlightMode.AUTO_LAND, t)
                c.notify(EMERGENCY, "position estimate lost: landing")
            else:
                c.notify(CRITICAL, "position estimate lost")
        elif valid and self.position_lost:
            self.position_lost = False
            c.notify(INFO, "position estimate valid again")

    def _hold(self, t: float) -> str:
        c, mode = self.c, self.c.status.mode
        if c.landing or mode in (FlightMode.AUTO_LAND, FlightMode.AUTO_RTL, FlightMode.AUTO_LOITER, FlightMode.ORBIT):
            return f"{mode.label} continues"
        c.hold(t)
        return "holding position" if c.capabilities.hover else "circling"
