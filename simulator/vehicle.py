"""The simulated vehicle: actuators, rotor kinematics, environment and rigid body composed.

``build_vehicle(airframe, seed, initial_position_ned)`` builds everything from the airframe file:
a ``Vehicle`` (speed-controlled BLDC motors and tilt servos) or, for torque-driven motors, a
``TorqueVehicle`` (simulator/torque_vehicle.py: rotors whose speeds are states of the body).
Per control period the sim link calls :meth:`apply_controls` with the 16 channels of
HIL_ACTUATOR_CONTROLS, then :meth:`step` once per physics substep. One step:

1. the body wrench from the actuator state at the start of the step (held over the step),
   plus the disturbance profile and wind drag at the step's start time;
2. the actuators advance by dt;
3. the rigid body advances by dt (RK4), unless the ground holds it.

:meth:`snapshot` returns an immutable :class:`VehicleRecord` of the truth for the sim link.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from airframes.schema import Airframe, ServoSpec
from simulator.actuators import MotorBank, ServoBank, TorqueMotorBank
from simulator.environment import ZERO6, Accel6, Disturbance, GroundContact, Wind
from simulator.rigid_body import Quat, RigidBody, RigidBodyState, Vec3, rotate_body_to_ned, rotate_ned_to_body
from simulator.rotor_body import RotorBody
from simulator.rotor_kinematics import MAX_FAST_JOINTS, RotorKinematics, Wrench
from simulator.sensors import Sensors

NAN = float("nan")
NO_SERVO = ServoSpec(-math.pi / 2, math.pi / 2, 1.0, 0.0)


class VehicleRecord(NamedTuple):
    """Truth at one instant. Per-arm tuples are indexed by rotor; tilt_a/b = first/second joint
    (NaN where an arm has no such joint). Units: SI, rad, NED / body FRD as named."""

    time_s: float
    p_ned: Vec3
    v_ned: Vec3
    q: Quat  # body FRD -> NED, (w, x, y, z)
    omega_frd: Vec3
    specific_force_frd: Vec3  # what an ideal accelerometer reads, m/s^2 (a touchdown: GroundContact)
    gyro_frd: Vec3  # what an ideal gyro reads, rad/s: omega_frd, and a touchdown's levelling (GroundContact)
    accel_ned: Vec3  # d v_ned / dt, m/s^2
    on_ground: bool
    rotor_speed_cmd: tuple[float, ...]  # rad/s, as commanded (before any efficiency fault)
    rotor_speed: tuple[float, ...]  # rad/s
    thrust_cmd: tuple[float, ...]  # N, n_prop k_f w_cmd^2
    thrust: tuple[float, ...]  # N, n_prop k_f w^2
    tilt_a_cmd: tuple[float, ...]
    tilt_a: tuple[float, ...]
    tilt_b_cmd: tuple[float, ...]
    tilt_b: tuple[float, ...]
    wrench_body: Wrench  # rotors only, N and N m about the CG
    disturbance_active: bool
    disturbance: Accel6  # applied, m/s^2 on u v w then rad/s^2 on p q r
    motor_torque_cmd: tuple[float, ...] = ()  # N m, torque-driven motors (NaN otherwise)


class Vehicle:
    # The drive's parts, for whoever inspects a vehicle (tests, tools): a speed-controlled bank and a
    # rigid body here, a torque-driven bank and the coupled rotor body in TorqueVehicle. Declared once
    # with both types, as a compiled class needs; this class's own methods use ``_bank`` and ``_rigid``.
    motors: MotorBank | TorqueMotorBank
    body: RigidBody | RotorBody

    def __init__(
        self,
        airframe: Airframe,
        seed: int = 0,
        initial_position_ned: Vec3 | None = None,
        *,
        extra_disturbance_windows_s: Sequence[tuple[float, float]] = (),
        linear_drag_n_per_m_s: float = 0.0,
    ) -> None:
        self.airframe = airframe
        v = airframe.vehicle
        self.mass = v.mass_kg
        self.inertia = v.inertia_kgm2
        self.gravity = v.gravity_mps2
        self.physics_dt = 1.0 / airframe.simulation.physics_rate_hz
        self.n_arms = len(airframe.rotors)
        if any(len(r.tilt_joints) > MAX_FAST_JOINTS for r in airframe.rotors):
            raise ValueError(f"the simulator models at most {MAX_FAST_JOINTS} tilt joints per arm")

        self._build_drive(airframe)

        sim = airframe.simulation
        self.disturbance = Disturbance(
            sim.disturbance_profile, list(sim.disturbance_windows_s) + list(extra_disturbance_windows_s)
        )
        self.wind = Wind(linear_drag_n_per_m_s)
        self.ground = GroundContact(v.gear_height_m, v.gravity_mps2, v.mass_kg)
        self._snapshot_t = 0.0  # sim time of the last snapshot: the interval a touchdown impulse is spread over
        self._pending_turn: Vec3 | None = None  # a touchdown's levelling, for the gyro of the next snapshot
        self.sensors = Sensors.for_airframe(airframe, seed)

        self.time_s = 0.0
        self.armed = False
        self.reset(initial_position_ned)

    # --- the drive: what turns channels into a body wrench (speed-controlled BLDC + tilt servos) ---

    def _build_drive(self, airframe: Airframe) -> None:
        v = airframe.vehicle
        self.kinematics = RotorKinematics(airframe)
        self._bank = MotorBank(airframe.motor, self.n_arms)
        self.motors = self._bank
        # servo slot 2*arm + j is joint j of arm; the slot layout is what wrench_flat reads
        active = tuple(2 * i + j for i, r in enumerate(airframe.rotors) for j in range(len(r.tilt_joints)))
        servo = airframe.servo or NO_SERVO  # no joints: every slot stays at 0 rad
        self.servos = ServoBank(servo, MAX_FAST_JOINTS * self.n_arms, self.physics_dt, active)
        self._has_joint = tuple(s in active for s in range(MAX_FAST_JOINTS * self.n_arms))
        self._joint_slots = tuple(tuple(2 * i + j if self._has_joint[2 * i + j] else None for i in range(self.n_arms))
                                  for j in range(2))

        self._motor_channels: list[tuple[int, int]] = []  # (channel, motor)
        self._servo_channels: list[tuple[int, int]] = []  # (channel, servo slot)
        for out in airframe.outputs:
            if out.kind == "motor":
                self._motor_channels.append((out.channel, out.rotor))
            else:
                names = [j.name for j in airframe.rotors[out.rotor].tilt_joints]
                self._servo_channels.append((out.channel, 2 * out.rotor + names.index(out.kind)))
        self.servo_slot_of_channel = dict(self._servo_channels)

        self._rigid = RigidBody(v.mass_kg, v.inertia_kgm2)
        self.body = self._rigid
        self._thrusts = [0.0] * self.n_arms
        self._speeds = self._bank.speed  # the banks' lists, updated in place
        self._angles = self.servos.angle
        self._wrench_flat = self.kinematics.wrench_flat

    # --- set-up ----------------------------------------------------------------------------

    def reset(self, initial_position_ned: Vec3 | None = None, q: Quat = (1.0, 0.0, 0.0, 0.0),
              v_ned: Vec3 = (0.0, 0.0, 0.0), omega_frd: Vec3 = (0.0, 0.0, 0.0)) -> None:
        """Place the vehicle; default: at rest on the ground at the origin. Below the resting
        height it is put on the ground (at rest, levelled)."""
        z_rest = self.ground.z_rest
        p = (0.0, 0.0, z_rest) if initial_position_ned is None else tuple(float(c) for c in initial_position_ned)
        self._rigid.set_state(RigidBodyState((p[0], p[1], p[2]), v_ned, q, omega_frd))
        self._placed(self._rigid)

    def _placed(self, body: RigidBody | RotorBody) -> None:
        """After reset put the body somewhere: airborne, or on the ground if at or below its resting
        height; what a touchdown had left for the IMU is forgotten (a placement is no touchdown)."""
        self.ground.on_ground = False
        self.ground.take_impulse()
        self._pending_turn = None
        if body.pz >= self.ground.z_rest:
            self.ground.place(body)

    def rotor_thrust_axes(self) -> list[Vec3]:
        """Each rotor's thrust direction now (body axes)."""
        n = self.n_arms
        angles = [[self.servos.angle[2 * i + j] for j in range(len(self.airframe.rotors[i].tilt_joints))]
                  for i in range(n)]
        return self.kinematics.directions(angles)

    def weight_carrying_speeds(self) -> list[float]:
        """Signed rotor speeds whose thrusts carry the weight in the current attitude (least squares,
        equal thrusts when the axes are parallel): for a start in the air."""
        import numpy as np

        axes = np.array(self.rotor_thrust_axes()).T  # 3 x n
        b = self.body
        up_body = rotate_ned_to_body(b.q, (0.0, 0.0, -self.mass * self.gravity))
        thrusts = np.linalg.lstsq(axes, np.array(up_body), rcond=None)[0]
        k = self.airframe.motor.thrust_coefficient
        n_props = [len(r.propellers) for r in self.airframe.rotors]
        return [float(np.sign(t) * math.sqrt(abs(t) / (k * n))) for t, n in zip(thrusts, n_props, strict=True)]

    def set_rotor_speeds(self, speeds_rad_s: Sequence[float]) -> None:
        """Start the rotors at these speeds, the motor setpoints with them (a start in the air)."""
        for i, w in enumerate(speeds_rad_s):
            self._bank.set_speed(i, abs(float(w)))
            self._bank.setpoint[i] = self._bank.speed[i]

    def set_hover_speed(self, speed_rad_s: float) -> None:
        """Start every motor at ``speed_rad_s`` with that setpoint (tests and scenarios in the air)."""
        for i in range(self.n_arms):
            self._bank.set_speed(i, speed_rad_s)
            self._bank.setpoint[i] = speed_rad_s

    # --- inputs ----------------------------------------------------------------------------

    def apply_controls(self, controls16: Sequence[float], armed: bool) -> None:
        """HIL_ACTUATOR_CONTROLS channels; disarmed, every motor setpoint is 0 (servos still follow)."""
        self.armed = bool(armed)
        motors = self._bank
        for ch, i in self._motor_channels:
            motors.command(i, controls16[ch] if armed else 0.0)
        servos = self.servos
        for ch, slot in self._servo_channels:
            servos.command(slot, controls16[ch])

    def set_motor_efficiency(self, rotor: int, efficiency: float) -> None:
        self.motors.set_efficiency(rotor, efficiency)  # either bank

    def set_servo_stuck(self, channel: int, stuck: bool) -> None:
        self.servos.stuck[self.servo_slot_of_channel[channel]] = bool(stuck)

    def clear_faults(self) -> None:
        for i in range(self.n_arms):
            self._bank.set_efficiency(i, 1.0)
        for slot in range(self.servos.n):
            self.servos.stuck[slot] = False
        self.wind.set_wind((0.0, 0.0, 0.0))
        self.disturbance.switched_on = False
        self.sensors.clear_faults()

    # --- dynamics --------------------------------------------------------------------------

    def step(self, dt: float) -> None:
        """Advance actuators and body by ``dt`` s (the airframe's physics step)."""
        fx, fy, fz, mx, my, mz = self._wrench_flat(self._speeds, self._angles, self._thrusts)
        extra = self.disturbance_wrench()
        if extra is not None:
            fx += extra[0]
            fy += extra[1]
            fz += extra[2]
            mx += extra[3]
            my += extra[4]
            mz += extra[5]
        body = self._rigid
        g = self.gravity
        if self.wind.drag:
            im = 1.0 / self.mass
            wx, wy, wz = self.wind.force_ned(body.vx, body.vy, body.vz)
            ax, ay, az = wx * im, wy * im, wz * im + g
        else:
            ax = ay = 0.0
            az = g
        self._bank.step(dt)
        self.servos.step(dt)
        if self.ground.on_ground:
            qw, qx, qy, qz = body.qw, body.qx, body.qy, body.qz
            f_down = 2.0 * (qx * qz - qw * qy) * fx + 2.0 * (qy * qz + qw * qx) * fy
            f_down += (1.0 - 2.0 * (qx * qx + qy * qy)) * fz + self.mass * (az - g)
            if self.ground.holds(-f_down):
                self.time_s += dt
                return
        body.step(dt, fx, fy, fz, mx, my, mz, ax, ay, az)
        self.ground.settle(body)
        self.time_s += dt

    def disturbance_wrench(self) -> Wrench | None:
        """The disturbance profile's body force m d and moment I d now; None while it is off."""
        dist = self.disturbance
        if not (dist.switched_on or dist.windows_s):
            return None
        d = dist.accel(self.time_s)
        if d is ZERO6:
            return None
        m = self.mass
        ix, iy, iz = self.inertia
        return (m * d[0], m * d[1], m * d[2], ix * d[3], iy * d[4], iz * d[5])

    # --- outputs ---------------------------------------------------------------------------

    def snapshot(self) -> VehicleRecord:
        """Truth now; the forces are those the next step will apply (but for a touchdown since the last
        snapshot: GroundContact's impulse, spread over the interval between the two)."""
        t = self.time_s
        rotor_wrench = self._rotor_wrench()
        d = self.disturbance.accel(t)
        b = self.body
        q = b.q
        g = self.gravity
        omega = (b.wx, b.wy, b.wz)
        if self.ground.on_ground:
            accel_ned: Vec3 = (0.0, 0.0, 0.0)
        else:
            m = self.mass
            f_body = (rotor_wrench[0] + m * d[0], rotor_wrench[1] + m * d[1], rotor_wrench[2] + m * d[2])
            f_ned = rotate_body_to_ned(q, f_body)
            f_wind = self.wind.force_ned(b.vx, b.vy, b.vz)
            accel_ned = (
                (f_ned[0] + f_wind[0]) / m,
                (f_ned[1] + f_wind[1]) / m,
                (f_ned[2] + f_wind[2]) / m + g,
            )
        # a touchdown since the last snapshot (the vehicle may have lifted off again since): the IMU reads
        # its impact over this interval, in the attitude of the contact, and its levelling over the next
        gyro = omega
        interval = t - self._snapshot_t
        turn = self._pending_turn
        if turn is not None and interval > 0.0:
            gyro = (omega[0] + turn[0] / interval, omega[1] + turn[1] / interval, omega[2] + turn[2] / interval)
            self._pending_turn = None
        impact = self.ground.take_impulse() if interval > 0.0 else None  # a second look at one instant: kept
        imu_q = q
        if impact is not None:
            (dvx, dvy, dvz), imu_q, self._pending_turn = impact
            accel_ned = (accel_ned[0] + dvx / interval, accel_ned[1] + dvy / interval, accel_ned[2] + dvz / interval)
        self._snapshot_t = t
        sf = rotate_ned_to_body(imu_q, (accel_ned[0], accel_ned[1], accel_ned[2] - g))
        return VehicleRecord(
            time_s=t,
            p_ned=(b.px, b.py, b.pz),
            v_ned=(b.vx, b.vy, b.vz),
            q=q,
            omega_frd=omega,
            specific_force_frd=sf,
            gyro_frd=gyro,
            accel_ned=accel_ned,
            on_ground=self.ground.on_ground,
            wrench_body=rotor_wrench,
            disturbance_active=self.disturbance.active(t),
            disturbance=d,
            **self._actuator_fields(),
        )

    def _rotor_wrench(self) -> Wrench:
        return self._wrench_flat(self._speeds, self._angles, self._thrusts)

    def _actuator_fields(self) -> dict[str, tuple[float, ...]]:
        """The per-rotor fields of VehicleRecord."""
        kin = self.kinematics
        n = self.n_arms
        cmd = tuple(self._bank.setpoint)
        ang, sp = self.servos.angle, self.servos.setpoint
        slots = self._joint_slots  # per joint j, the servo slot of each arm's j-th joint, or None

        def joint(values: list[float], j: int) -> tuple[float, ...]:
            return tuple(NAN if k is None else values[k] for k in slots[j])

        return {
            "rotor_speed_cmd": cmd,
            "rotor_speed": tuple(self._bank.speed),
            "thrust_cmd": tuple(kin.arm_thrust(i, cmd[i]) for i in range(n)),
            "thrust": tuple(self._thrusts),
            "tilt_a_cmd": joint(sp, 0),
            "tilt_a": joint(ang, 0),
            "tilt_b_cmd": joint(sp, 1),
            "tilt_b": joint(ang, 1),
            "motor_torque_cmd": (NAN,) * n,
        }

    @property
    def nonfinite_commands(self) -> int:
        return self._bank.nonfinite_commands + self.servos.nonfinite_commands

    @property
    def faults_active(self) -> dict[str, bool]:
        return {
            "disturbance": self.disturbance.switched_on,
            "motor_efficiency": any(e != 1.0 for e in self._bank.efficiency),
            "servo_stuck": any(self.servos.stuck),
            "wind": any(c != 0.0 for c in self.wind.wind_ned),
            **self.sensors.faults_active,
        }
