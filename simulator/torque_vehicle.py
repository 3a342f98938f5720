"""The simulated vehicle for torque-driven rotors on fixed axes (paper 002's skew tri-rotor).

Same shell as ``Vehicle`` (ground, disturbance, wind, sensors, snapshot); the drive differs:
the channels command motor torques (``TorqueMotorBank``: -1..1 of max_torque, slew-limited,
bidirectional) and the rotor speeds are states of the coupled body (``RotorBody``), so thrust,
the motors' reaction on the body and the rotors' gyroscopic moment come out of one RK4 step.
One physics step: the motor torques slew (held over the step), then either the ground holds the
body (the rotors still spin up or down) or the body and rotors advance together.
"""

from __future__ import annotations

from collections.abc import Sequence

from airframes.schema import Airframe
from simulator.actuators import TorqueMotorBank
from simulator.rigid_body import Quat, RigidBodyState, Vec3
from simulator.rotor_body import RotorBody
from simulator.rotor_kinematics import Wrench
from simulator.vehicle import NAN, Vehicle


class TorqueVehicle(Vehicle):
    def _build_drive(self, airframe: Airframe) -> None:
        v = airframe.vehicle
        m = airframe.motor
        # typed handles on the drive parts, as Vehicle's _bank / _rigid (motors / body hold both drives' types)
        self._torque_bank = TorqueMotorBank(m, self.n_arms)
        self.motors = self._torque_bank
        self._rotor_body = RotorBody(v.mass_kg, v.inertia_kgm2, [r.position_frd_m for r in airframe.rotors],
                                     [r.thrust_axis_frd for r in airframe.rotors], m.thrust_coefficient,
                                     m.rotor_inertia_kgm2, m.rotor_viscosity_nms, v.angular_damping_nms)
        self.body = self._rotor_body
        self._motor_channels = [(o.channel, o.rotor) for o in airframe.outputs if o.kind == "motor"]
        self._servo_channels = []
        self.servo_slot_of_channel = {}

    @property
    def rotor_body(self) -> RotorBody:
        return self._rotor_body

    @property
    def torque_motors(self) -> TorqueMotorBank:
        return self._torque_bank

    # --- set-up ----------------------------------------------------------------------------

    def reset(self, initial_position_ned: Vec3 | None = None, q: Quat = (1.0, 0.0, 0.0, 0.0),
              v_ned: Vec3 = (0.0, 0.0, 0.0), omega_frd: Vec3 = (0.0, 0.0, 0.0)) -> None:
        body = self.rotor_body
        z_rest = self.ground.z_rest
        p = (0.0, 0.0, z_rest) if initial_position_ned is None else tuple(float(c) for c in initial_position_ned)
        s = RigidBodyState((p[0], p[1], p[2]), v_ned, q, omega_frd)
        body.px, body.py, body.pz = s.p_ned
        body.vx, body.vy, body.vz = s.v_ned
        body.qw, body.qx, body.qy, body.qz = s.q
        body.wx, body.wy, body.wz = s.omega_frd
        self._placed(body)

    def set_hover_speed(self, speed_rad_s: float) -> None:
        self.set_rotor_speeds([speed_rad_s] * self.n_arms)

    def rotor_thrust_axes(self) -> list[Vec3]:
        return list(self.rotor_body.d)  # type: ignore[arg-type]

    def set_rotor_speeds(self, speeds_rad_s: Sequence[float]) -> None:
        """Start the rotors at these (signed) speeds, the motors at the torque that holds them."""
        body = self.rotor_body
        motors = self.torque_motors
        for i, w in enumerate(speeds_rad_s):
            body.rotor_speed[i] = float(w)
            motors.torque[i] = motors.setpoint[i] = body.d_p * float(w)

    # --- inputs ----------------------------------------------------------------------------

    def apply_controls(self, controls16: Sequence[float], armed: bool) -> None:
        """Disarmed, every torque setpoint is 0: the rotors coast down on their drag."""
        self.armed = bool(armed)
        motors = self.torque_motors
        for ch, i in self._motor_channels:
            motors.command(i, controls16[ch] if armed else 0.0)

    def set_servo_stuck(self, channel: int, stuck: bool) -> None:
        raise KeyError(channel)  # no servos (faults.py checks servo_slot_of_channel first)

    def clear_faults(self) -> None:
        for i in range(self.n_arms):
            self.torque_motors.set_efficiency(i, 1.0)
        self.wind.set_wind((0.0, 0.0, 0.0))
        self.disturbance.switched_on = False
        self.sensors.clear_faults()

    # --- dynamics --------------------------------------------------------------------------

    def step(self, dt: float) -> None:
        body = self.rotor_body
        f_extra: Vec3 = (0.0, 0.0, 0.0)
        m_extra: Vec3 = (0.0, 0.0, 0.0)
        extra = self.disturbance_wrench()
        if extra is not None:
            f_extra, m_extra = extra[:3], extra[3:]
        g = self.gravity
        if self.wind.drag:
            im = 1.0 / self.mass
            wx, wy, wz = self.wind.force_ned(body.vx, body.vy, body.vz)
            a_world = (wx * im, wy * im, wz * im + g)
        else:
            a_world = (0.0, 0.0, g)
        motors = self.torque_motors
        motors.step(dt)
        if self.ground.on_ground:
            (fx, fy, fz), _ = body.force_moment(body.rotor_speed)
            fx, fy, fz = fx + f_extra[0], fy + f_extra[1], fz + f_extra[2]
            qw, qx, qy, qz = body.q
            f_down = 2.0 * (qx * qz - qw * qy) * fx + 2.0 * (qy * qz + qw * qx) * fy
            f_down += (1.0 - 2.0 * (qx * qx + qy * qy)) * fz + self.mass * (a_world[2] - g)
            if self.ground.holds(-f_down):
                body.step_rotors_only(dt, motors.torque)
                self.time_s += dt
                return
        body.step(dt, motors.torque, a_world, f_extra, m_extra)
        self.ground.settle(body)
        self.time_s += dt

    # --- outputs ---------------------------------------------------------------------------

    def _rotor_wrench(self) -> Wrench:
        """Thrust force and moment of the rotors, plus the motors' reaction -sum u_i d_i."""
        body = self.rotor_body
        fx, fy, fz, mx, my, mz = body.wrench()
        for u, (dx, dy, dz) in zip(self.torque_motors.torque, body.d, strict=True):
            mx -= u * dx
            my -= u * dy
            mz -= u * dz
        return (fx, fy, fz, mx, my, mz)

    def _actuator_fields(self) -> dict[str, tuple[float, ...]]:
        body = self.rotor_body
        n = self.n_arms
        nan = (NAN,) * n
        return {
            "rotor_speed_cmd": nan,  # a torque motor is not commanded a speed
            "rotor_speed": tuple(body.rotor_speed),
            "thrust_cmd": nan,
            "thrust": tuple(body.thrusts(body.rotor_speed)),
            "tilt_a_cmd": nan,
            "tilt_a": nan,
            "tilt_b_cmd": nan,
            "tilt_b": nan,
            "motor_torque_cmd": tuple(self.torque_motors.setpoint),
        }

    @property
    def nonfinite_commands(self) -> int:
        return self.torque_motors.nonfinite_commands

    @property
    def faults_active(self) -> dict[str, bool]:
        return {
            "disturbance": self.disturbance.switched_on,
            "motor_efficiency": any(e != 1.0 for e in self.torque_motors.efficiency),
            "servo_stuck": False,
            "wind": any(c != 0.0 for c in self.wind.wind_ned),
            **self.sensors.faults_active,
        }


def build_vehicle(airframe: Airframe, seed: int = 0, initial_position_ned: Vec3 | None = None, **kw: object) -> Vehicle:
    """The simulated vehicle the airframe's motor kind calls for."""
    cls = TorqueVehicle if airframe.motor.torque_driven else Vehicle
    return cls(airframe, seed, initial_position_ned, **kw)  # type: ignore[arg-type]
