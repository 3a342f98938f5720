"""MIMO feedback linearization of x, y, z, roll, pitch, yaw (paper 000, eqs. 20-22, 36).

With outputs y = (position NED, ZYX Euler angles), every relative degree is 2 and the
decoupling matrix is Gamma = blockdiag(R/m, W I^-1) (eq. 15-17), so the law
U = Gamma^-1 (-b + V + Upsilon d_hat) splits into two closed forms:

* force:  F_body = m R^T (a_des - g e3) - m d_lin          a_des = V_pos (eq. 22)
* moment: M = I W^-1 (V_att - Wdot omega) + omega x I omega - I d_ang

where W is the Euler-rate matrix of eq. (7) and d_hat the NDOB's body accelerations
(Upsilon reduces to subtracting m d and I d; ERRATA). Only cos(pitch) = 0 is singular.
"""

from __future__ import annotations

import math
from typing import ClassVar

from airframes import Airframe
from autopilot.control.base import Disturbance, six_floats
from autopilot.mathutil import euler_rates, euler_to_rotation, mat_t_vec, wrap_pi
from autopilot.registry import CONTROLLERS
from autopilot.types import TrajectorySetpoint, VehicleState, Wrench

MAX_ABS_PITCH = math.radians(80.0)  # keep away from the cos(pitch) = 0 singularity of W


def require_full_wrench(airframe: Airframe, what: str) -> None:
    """A controller that asks for a body wrench needs an airframe that can produce any wrench near
    hover (it then is not selectable, as a parameter or otherwise, on the others)."""
    if not (airframe.capabilities.hover and airframe.capabilities.independent_attitude):
        raise ValueError(f"{what} needs an airframe that can hover with independent attitude; "
                         f"{airframe.name} cannot")


class FeedbackLinearization:
    type_id: ClassVar[int] = 1

    def __init__(self, airframe: Airframe, config: dict[str, object]) -> None:
        require_full_wrench(airframe, "feedback linearization")
        self.mass = airframe.vehicle.mass_kg
        self.inertia = airframe.vehicle.inertia_kgm2
        self.g = airframe.vehicle.gravity_mps2
        self.sigma1 = six_floats(config.get("sigma1"), "autopilot.controller.sigma1")
        self.sigma2 = six_floats(config.get("sigma2"), "autopilot.controller.sigma2")

    def reset(self) -> None:
        """Stateless: nothing to reset."""

    def linear_accel_command(self, state: VehicleState, sp: TrajectorySetpoint) -> tuple[float, float, float]:
        """V_1..3 of eq. (22): desired NED acceleration."""
        s1, s2 = self.sigma1, self.sigma2
        p, v = state.pos_ned, state.vel_ned
        return (
            sp.acc_ned[0] - s1[0] * (v[0] - sp.vel_ned[0]) - s2[0] * (p[0] - sp.pos_ned[0]),
            sp.acc_ned[1] - s1[1] * (v[1] - sp.vel_ned[1]) - s2[1] * (p[1] - sp.pos_ned[1]),
            sp.acc_ned[2] - s1[2] * (v[2] - sp.vel_ned[2]) - s2[2] * (p[2] - sp.pos_ned[2]),
        )

    def angular_accel_command(
        self, state: VehicleState, sp: TrajectorySetpoint, eta_dot: tuple[float, float, float]
    ) -> tuple[float, float, float]:
        """V_4..6 of eq. (22): desired Euler-angle accelerations (yaw error wrapped)."""
        s1, s2 = self.sigma1, self.sigma2
        e = state.euler
        err = (e[0] - sp.euler[0], e[1] - sp.euler[1], wrap_pi(e[2] - sp.euler[2]))
        return (
            sp.euler_acc[0] - s1[3] * (eta_dot[0] - sp.euler_rate[0]) - s2[3] * err[0],
            sp.euler_acc[1] - s1[4] * (eta_dot[1] - sp.euler_rate[1]) - s2[4] * err[1],
            sp.euler_acc[2] - s1[5] * (eta_dot[2] - sp.euler_rate[2]) - s2[5] * err[2],
        )

    def update(
        self, t: float, state: VehicleState, sp: TrajectorySetpoint, disturbance: Disturbance
    ) -> Wrench:
        eta_dot = euler_rates(state.euler, state.omega_frd)
        return linearizing_wrench(self.mass, self.inertia, self.g, state, self.linear_accel_command(state, sp),
                                  self.angular_accel_command(state, sp, eta_dot), eta_dot, disturbance)


CONTROLLERS.register("feedback_linearization")(FeedbackLinearization)


def linearizing_wrench(mass: float, inertia: tuple[float, float, float], g: float, state: VehicleState,
                       a_ned: tuple[float, float, float], eta_ddot: tuple[float, float, float],
                       eta_dot: tuple[float, float, float], disturbance: Disturbance) -> Wrench:
    """The body wrench that gives the position the NED acceleration a_ned and the Euler angles the
    accelerations eta_ddot (the inverse of the decoupling matrix, eqs. 15-21), minus the observer's
    disturbance: the feedback-linearizing law shared by every controller whose outer loop asks for
    accelerations (paper 000's eq. 22, paper 001's H-infinity loop)."""
    m = mass
    ix, iy, iz = inertia
    roll, pitch, yaw = state.euler
    pitch = max(-MAX_ABS_PITCH, min(MAX_ABS_PITCH, pitch))
    r = euler_to_rotation(roll, pitch, yaw)

    fb = mat_t_vec(r, (a_ned[0], a_ned[1], a_ned[2] - g))
    fx = m * (fb[0] - disturbance[0])
    fy = m * (fb[1] - disturbance[1])
    fz = m * (fb[2] - disturbance[2])

    p, q, rr = state.omega_frd
    sf, cf = math.sin(roll), math.cos(roll)
    st, ct = math.sin(pitch), math.cos(pitch)
    tt = st / ct
    sec2 = 1.0 / (ct * ct)
    droll, dpitch = eta_dot[0], eta_dot[1]
    # Wdot omega, with dW = dW/droll * roll_dot + dW/dpitch * pitch_dot (W of eq. 7)
    wdw0 = droll * (cf * tt * q - sf * tt * rr) + dpitch * (sf * sec2 * q + cf * sec2 * rr)
    wdw1 = droll * (-sf * q - cf * rr)
    wdw2 = droll * (cf * q - sf * rr) / ct + dpitch * (sf * st * q + cf * st * rr) * sec2
    b0, b1, b2 = eta_ddot[0] - wdw0, eta_ddot[1] - wdw1, eta_ddot[2] - wdw2
    # omega_dot = W^-1 (V_att - Wdot omega)
    wd0 = b0 - st * b2
    wd1 = cf * b1 + sf * ct * b2
    wd2 = -sf * b1 + cf * ct * b2
    # M = I omega_dot + omega x I omega - I d_ang
    l_ = ix * (wd0 - disturbance[3]) + (iz - iy) * q * rr
    m_ = iy * (wd1 - disturbance[4]) + (ix - iz) * p * rr
    n_ = iz * (wd2 - disturbance[5]) + (iy - ix) * p * q
    return Wrench(fx, fy, fz, l_, m_, n_)
