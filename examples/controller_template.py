"""A controller of your own: copy this file, change ``update``, name it in an airframe file.

The airframe names it with one line (see my_tri.yaml beside this file):

    autopilot:
      controller:
        name: controller_template.py:PdController    # FILE.py:Class, relative to the airframe file

and the autopilot's registry imports it on start-up; nothing in the package changes. A class in an
installed package works the same way: ``name: mypackage.control:PdController``.

The contract (autopilot/control/base.py): ``__init__(airframe, config)`` gets the validated
airframe and the ``autopilot.controller`` section of its file (your own keys too); ``update(t,
state, setpoint, disturbance)`` runs once per control period and returns the body FRD wrench
(force N, moment N m) about the centre of mass, which the airframe's allocator turns into rotor
thrusts and tilt angles. ``state`` is local NED + attitude (autopilot/types.py); ``setpoint`` the
smoothed reference with its derivatives; ``disturbance`` the observer's estimate (six body
accelerations, zeros without an observer). Raise ValueError in ``__init__`` for a bad config: the
autopilot refuses to start and prints it.

This one is a PD law with model feed-forward: a force from the position error in NED plus m (a_ref - g),
rotated into the body; moments J (Kp e_att + Kd e_rate) + w x J w. It is a starting point, not a
tuned law: the package's feedback_linearization is the one the paper flies.
"""

from __future__ import annotations

from airframes import Airframe
from autopilot.mathutil import cross, euler_rates, euler_to_rotation, mat_t_vec, wrap_pi
from autopilot.types import TrajectorySetpoint, VehicleState, Wrench

Disturbance = tuple[float, float, float, float, float, float]


def _three(config: dict[str, object], key: str, default: tuple[float, float, float]) -> tuple[float, ...]:
    raw = config.get(key, list(default))
    if not isinstance(raw, list | tuple) or len(raw) != 3 or not all(0.0 < float(v) < 1e4 for v in raw):
        raise ValueError(f"autopilot.controller.{key}: expected 3 positive gains, got {raw!r}")
    return tuple(float(v) for v in raw)


class PdController:
    # TRI_CONTROLLER_TYPE in TRI_CONTROLLER_STATUS and the CTRL_TYPE parameter; 1-4 are the package's own
    type_id = 101

    def __init__(self, airframe: Airframe, config: dict[str, object]) -> None:
        self.mass = airframe.vehicle.mass_kg
        self.g = airframe.vehicle.gravity_mps2
        self.inertia = airframe.vehicle.inertia_kgm2  # principal moments, body FRD
        self.kp_pos = _three(config, "pd_kp_pos", (4.0, 4.0, 4.0))  # 1/s^2
        self.kd_pos = _three(config, "pd_kd_pos", (3.5, 3.5, 3.5))  # 1/s
        self.kp_att = _three(config, "pd_kp_att", (25.0, 25.0, 9.0))
        self.kd_att = _three(config, "pd_kd_att", (10.0, 10.0, 6.0))

    def reset(self) -> None:
        """Called on arming and mode changes: a law with memory (integrators) clears it here."""

    def update(self, t: float, state: VehicleState, sp: TrajectorySetpoint, disturbance: Disturbance) -> Wrench:
        acc = [sp.acc_ned[i] + self.kp_pos[i] * (sp.pos_ned[i] - state.pos_ned[i])
               + self.kd_pos[i] * (sp.vel_ned[i] - state.vel_ned[i]) for i in range(3)]
        force_ned = (self.mass * acc[0], self.mass * acc[1], self.mass * (acc[2] - self.g))  # NED: z down
        rot = euler_to_rotation(*state.euler)
        fx, fy, fz = mat_t_vec(rot, force_ned)
        eta_dot = euler_rates(state.euler, state.omega_frd)
        e_att = (sp.euler[0] - state.euler[0], sp.euler[1] - state.euler[1], wrap_pi(sp.euler[2] - state.euler[2]))
        # small-angle reading: Euler-angle errors act as body-axis errors; good to a few tens of degrees
        alpha = [sp.euler_acc[i] + self.kp_att[i] * e_att[i] + self.kd_att[i] * (sp.euler_rate[i] - eta_dot[i])
                 for i in range(3)]
        w = state.omega_frd
        gyro = cross(w, (self.inertia[0] * w[0], self.inertia[1] * w[1], self.inertia[2] * w[2]))
        return Wrench(fx, fy, fz, *(self.inertia[i] * alpha[i] + gyro[i] for i in range(3)))
