"""PID baseline of paper 000, eq. (42): U_i = s_i1 e_i + s_i2 int(e_i) + s_i3 de_i/dt.

e = y_d - y for y = (x, y, z, roll, pitch, yaw). The paper applies it to the virtual control
U directly and says nothing of gravity; our reading (stated in the README):

* the position terms form a force in NED, gravity m g is added as feed-forward, and the sum
  is rotated into the body frame (U1..U3) — with a level attitude this is the paper's law;
* the attitude terms are the body moments U4..U6 as printed (Euler-angle errors, yaw wrapped);
* the derivative acts on the error rate (setpoint rates from the reference minus measured).
No disturbance compensation: the NDOB estimate is ignored (the paper compares it bare).
"""

from __future__ import annotations

from typing import ClassVar

from airframes import Airframe
from autopilot.control.base import Disturbance
from autopilot.control.feedback_linearization import require_full_wrench
from autopilot.mathutil import euler_rates, euler_to_rotation, mat_t_vec, wrap_pi
from autopilot.registry import CONTROLLERS
from autopilot.types import TrajectorySetpoint, VehicleState, Wrench

PAPER_GAINS = {  # eq. (42) as tuned in the paper, order x y z roll pitch yaw
    "pid_kp": [7500.0, 7500.0, 20.0, 5.7, 5.7, 7.0],
    "pid_ki": [0.0, 0.0, 3.0, 1.0, 1.0, 1.01],
    "pid_kd": [1000.0, 1000.0, 20.0, 0.1, 0.1, 0.15],
}
INTEGRATOR_LIMIT = 5.0  # on the integral of each error (m s or rad s): no wind-up beyond it


def _gains(config: dict[str, object], key: str) -> tuple[float, ...]:
    raw = config.get(key, PAPER_GAINS[key])
    if not isinstance(raw, list | tuple) or len(raw) != 6:
        raise ValueError(f"autopilot.controller.{key}: expected 6 numbers, got {raw!r}")
    vals = tuple(float(v) for v in raw)
    if not all(0.0 <= v < 1e6 for v in vals):
        raise ValueError(f"autopilot.controller.{key}: every gain must be >= 0 and finite")
    return vals


class PaperPid:
    type_id: ClassVar[int] = 2
    # Flown on the EKF (the default estimator) this baseline climbs away at take-off, on every loop
    # rate tried (250 Hz, 1 kHz), while feedback linearization flies the same estimate; not yet
    # understood (issue 12's note). Until then it refuses any estimator but the truth.
    truth_only: ClassVar[str] = (
        "the PID baseline (paper 000's exp3 comparison) flies on the ground-truth estimator only "
        "(EST_TYPE 0, --estimator ground_truth): on the EKF it climbs away at take-off")

    def __init__(self, airframe: Airframe, config: dict[str, object]) -> None:
        require_full_wrench(airframe, "the PID baseline")
        self.mass = airframe.vehicle.mass_kg
        self.g = airframe.vehicle.gravity_mps2
        self.kp = _gains(config, "pid_kp")
        self.ki = _gains(config, "pid_ki")
        self.kd = _gains(config, "pid_kd")
        self._integral = [0.0] * 6
        self._t_last: float | None = None

    def reset(self) -> None:
        self._integral = [0.0] * 6
        self._t_last = None

    def update(self, t: float, state: VehicleState, sp: TrajectorySetpoint, disturbance: Disturbance) -> Wrench:
        dt = 0.0 if self._t_last is None else max(0.0, min(t - self._t_last, 0.1))
        self._t_last = t
        eta_dot = euler_rates(state.euler, state.omega_frd)
        e = (
            sp.pos_ned[0] - state.pos_ned[0], sp.pos_ned[1] - state.pos_ned[1], sp.pos_ned[2] - state.pos_ned[2],
            sp.euler[0] - state.euler[0], sp.euler[1] - state.euler[1], wrap_pi(sp.euler[2] - state.euler[2]),
        )
        de = (
            sp.vel_ned[0] - state.vel_ned[0], sp.vel_ned[1] - state.vel_ned[1], sp.vel_ned[2] - state.vel_ned[2],
            sp.euler_rate[0] - eta_dot[0], sp.euler_rate[1] - eta_dot[1], sp.euler_rate[2] - eta_dot[2],
        )
        u = []
        for i in range(6):
            acc = self._integral[i] + e[i] * dt
            self._integral[i] = max(-INTEGRATOR_LIMIT, min(INTEGRATOR_LIMIT, acc))
            u.append(self.kp[i] * e[i] + self.ki[i] * self._integral[i] + self.kd[i] * de[i])
        roll, pitch, yaw = state.euler
        r = euler_to_rotation(roll, pitch, yaw)
        fb = mat_t_vec(r, (u[0], u[1], u[2] - self.mass * self.g))  # NED: hovering needs -m g
        return Wrench(fb[0], fb[1], fb[2], u[3], u[4], u[5])


CONTROLLERS.register("pid")(PaperPid)
