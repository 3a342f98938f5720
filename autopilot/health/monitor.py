"""The actuator health monitor: estimates, publishes, hands over, and keeps the allocator's verdict.

Fed with every TRI_ACTUATOR_STATE (``on_actuator_state``), it runs one estimator per motor and per
tilt servo (estimators.py; which estimator follows the airframe's motor kind and joints, never its
name) and publishes an ``ActuatorHealth`` when something changed enough to matter:

* efficiency: 1.0 until the estimate drops below 0.93 (back to 1.0 above 0.97), 0.0 (dead) below
  0.10; in between the estimate rounded to 0.00001, republished when it moved by more than 0.002 (so
  the allocator does not see a new health every tick), and by more than 0.00002 at most every 0.5 s
  (so that a settled estimate is used as it is: paper 002's soft position loop has no integrator and
  turns a 0.01 % torque error into about a 1 cm circle error; a 0.0002 step left 1.3 cm in some runs;
  at the edge of what two arms can balance 0.2 % matters);
* stuck: the angle the detector found, or NaN.

Once per tick ``hand_to(allocator)`` gives the allocator the current health; its ``set_health``
answers with an ``Assessment`` (can it still balance the vehicle, and what it gives up), which is
what ``uncontrollable`` and ``reason`` report: the commander reads those two each tick.

Fault notices (``on_fault_notice``: the TRI_SIM_FAULT a ground station sends). Preferred: the
estimate. A notice of an injected fault is the simulator's ground truth, which no real vehicle gets;
acting on it would make every SIL fault test pass without testing the estimation at all. So a notice
that *injects* a fault is only counted. A notice that *clears* one (enable = 0, CLEAR_ALL) does reset
the estimators of the actuators it names, because the feedback cannot show a recovery the
allocator no longer exercises: a dead motor is no longer commanded, a stuck servo is held where
it stuck. (The GCS handler that forwards TRI_SIM_FAULT is where this would be called from.)

Changes are announced through ``notify(severity, text)`` (STATUSTEXT): degraded, dead, stuck,
recovered, and the loss (or return) of the ability to balance the vehicle.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Protocol

from airframes import Airframe
from autopilot.health.estimators import MotorSpeedEfficiency, MotorTorqueEfficiency, ServoStuckDetector
from autopilot.health.types import CONTROLLABLE, ActuatorHealth, Assessment, nominal_health
from mavlink_dialect import mavlink as ml

MSG_ARMS = 3  # TRI_ACTUATOR_STATE carries three arms ...
MSG_JOINTS = 2  # ... and two joints per arm (tilt_a, tilt_b)
DEGRADED_BELOW = 0.93
HEALTHY_ABOVE = 0.97
DEAD_BELOW = 0.10
REPUBLISH_STEP = 0.002
FINE_STEP = 0.00002  # ... and finer changes at most every FINE_PERIOD_S, so a settled estimate is used as it is
FINE_PERIOD_S = 0.5
SETTLE_S = 0.25  # a weak motor is announced once its published efficiency held this long

Notify = Callable[[int, str], None]


class HealthAware(Protocol):
    def set_health(self, health: ActuatorHealth) -> Assessment: ...


class HealthMonitor:
    def __init__(self, airframe: Airframe, notify: Notify | None = None) -> None:
        self.notify = notify
        rotors = airframe.rotors
        self.joints = tuple(len(r.tilt_joints) for r in rotors)
        self.rotor_names = tuple(r.name for r in rotors)
        self.joint_names = tuple(tuple(j.name for j in r.tilt_joints) for r in rotors)
        self.torque_driven = airframe.motor.torque_driven
        motor_cls = MotorTorqueEfficiency if self.torque_driven else MotorSpeedEfficiency
        self.motors = [motor_cls(airframe.motor) for _ in rotors]
        servo = airframe.servo
        self.servos: list[list[ServoStuckDetector]] = [
            [ServoStuckDetector(servo) for _ in range(n)] if servo is not None else [] for n in self.joints]
        self.motor_channel = [0] * len(rotors)
        self.servo_channel = [[0] * n for n in self.joints]
        for o in airframe.outputs:
            if o.kind == "motor":
                self.motor_channel[o.rotor] = o.channel
            else:
                self.servo_channel[o.rotor][self.joint_names[o.rotor].index(o.kind)] = o.channel
        self._health = nominal_health(self.joints)
        self._stuck_published = False  # a stuck angle in _health (else _publish's fast path applies)
        self._assessment = CONTROLLABLE
        self._t_us: int | None = None
        self._weak_pending: dict[int, int] = {}  # motor -> time its published efficiency last changed
        self._weak_told: dict[int, float] = {}  # motor -> efficiency last announced
        self.changed_usec = 0  # autopilot clock of the last published change
        self.notices_ignored = 0

    # --- what the rest of the autopilot reads -----------------------------------------------------

    @property
    def actuators(self) -> ActuatorHealth:
        return self._health

    @property
    def assessment(self) -> Assessment:
        return self._assessment

    @property
    def uncontrollable(self) -> bool:
        """True when the allocation cannot balance the vehicle any more with the actuators left."""
        return not self._assessment.controllable

    @property
    def reason(self) -> str:
        return self._assessment.reason

    def per_channel(self, n_channels: int = 16) -> tuple[list[float], list[float], int, int]:
        """The health by output channel: efficiencies (NaN off motors), stuck angles (NaN where
        free or off servos), and the stuck and dead bitmasks (TRI_ACTUATOR_HEALTH)."""
        h = self._health
        eff = [math.nan] * n_channels
        angle = [math.nan] * n_channels
        stuck = dead = 0
        for i, ch in enumerate(self.motor_channel):
            eff[ch] = h.motor_efficiency[i]
            if h.motor_efficiency[i] <= 0.0:
                dead |= 1 << ch
        for i, chans in enumerate(self.servo_channel):
            for j, ch in enumerate(chans):
                a = h.stuck_angle[i][j]
                if math.isfinite(a):
                    angle[ch] = a
                    stuck |= 1 << ch
        return eff, angle, stuck, dead

    # --- inputs --------------------------------------------------------------------------------

    def on_actuator_state(self, msg: Any) -> None:
        """One TRI_ACTUATOR_STATE of the simulator (per-arm arrays of three, NaN where unused)."""
        t_us = int(msg.time_usec)
        dt = (t_us - self._t_us) * 1e-6 if self._t_us is not None else 0.0
        self._t_us = t_us
        n = min(len(self.motors), MSG_ARMS)
        meas = msg.rotor_speed
        cmd = msg.motor_torque_cmd if self.torque_driven else msg.rotor_speed_cmd
        for i in range(n):
            self.motors[i].update(dt, float(cmd[i]), float(meas[i]))
        fields = ((msg.tilt_a_cmd, msg.tilt_a), (msg.tilt_b_cmd, msg.tilt_b))
        for i in range(n):
            for j, det in enumerate(self.servos[i][:MSG_JOINTS]):
                c, m = fields[j]
                det.update(t_us, dt, float(c[i]), float(m[i]))
        self._publish(t_us)
        for i, since in list(self._weak_pending.items()):
            if t_us - since >= SETTLE_S * 1e6:
                del self._weak_pending[i]
                e = self._health.motor_efficiency[i]
                if 0.0 < e < 1.0 and abs(e - self._weak_told.get(i, 1.0)) > 0.05:
                    self._weak_told[i] = e
                    self._say(ml.MAV_SEVERITY_WARNING,
                              f"motor {i + 1} ({self.rotor_names[i]}) weak: efficiency {e:.2f}")

    def on_fault_notice(self, fault: int, index: int, value: float, enable: bool) -> None:
        """A TRI_SIM_FAULT seen on its way to the simulator: clearing notices reset estimators."""
        if fault == ml.TRI_FAULT_CLEAR_ALL:
            for m in self.motors:
                m.reset()
            for dets in self.servos:
                for d in dets:
                    d.reset()
        elif enable:
            self.notices_ignored += 1  # injected: the estimate will tell (see the module docstring)
            return
        elif fault == ml.TRI_FAULT_MOTOR_EFFICIENCY and 0 <= index < len(self.motors):
            self.motors[index].reset()
        elif fault == ml.TRI_FAULT_SERVO_STUCK:
            for i, chans in enumerate(self.servo_channel):
                for j, ch in enumerate(chans):
                    if ch == index:
                        self.servos[i][j].reset()
        else:
            return
        self._publish(self._t_us or 0)

    def hand_to(self, allocator: object) -> None:
        """Give the allocator the current health (once per tick) and keep its verdict."""
        set_health = getattr(allocator, "set_health", None)
        if set_health is None:
            return
        verdict: Assessment = set_health(self._health)
        old = self._assessment
        self._assessment = verdict
        # announced when it flips, or when what it gives up changes (not on every new efficiency)
        # the loss itself is announced by the commander's failsafe, with what it does about it
        # ("uncontrollable: <reason>: emergency landing", autopilot/failsafes.py): one text, not two
        if verdict.controllable != old.controllable:
            if verdict.controllable:
                self._say(ml.MAV_SEVERITY_WARNING, f"allocation can balance the vehicle again: {verdict.reason}"
                          if verdict.reason else "allocation can balance the vehicle again")
        elif verdict.controllable and verdict.axes_given_up != old.axes_given_up and verdict.reason:
            self._say(ml.MAV_SEVERITY_WARNING, f"allocation: {verdict.reason}")

    # --- publication ---------------------------------------------------------------------------

    def _published_efficiency(self, old: float, e: float, fine: bool) -> float:
        if old == 1.0:
            if e >= DEGRADED_BELOW:
                return 1.0
        elif old <= 0.0:
            if e < 2.0 * DEAD_BELOW:
                return 0.0
        elif e > HEALTHY_ABOVE:
            return 1.0
        if e < DEAD_BELOW:
            return 0.0
        if old not in (0.0, 1.0) and abs(e - old) <= (FINE_STEP if fine else REPUBLISH_STEP):
            return old
        return round(e, 5)

    def _publish(self, t_us: int) -> None:
        h = self._health
        fine = t_us - self.changed_usec >= FINE_PERIOD_S * 1e6
        eff = tuple(self._published_efficiency(old, m.efficiency, fine)
                    for old, m in zip(h.motor_efficiency, self.motors, strict=True))
        if eff == h.motor_efficiency and not self._stuck_published and not any(
                d.stuck for dets in self.servos for d in dets):
            return  # the common case, every period of a healthy flight: nothing to compare or build
        stuck = tuple(tuple(d.angle if d.stuck else math.nan for d in dets) + (math.nan,) * (n - len(dets))
                      for dets, n in zip(self.servos, self.joints, strict=True))
        same_stuck = all(
            (math.isnan(a) and math.isnan(b)) or a == b
            for ra, rb in zip(stuck, h.stuck_angle, strict=True) for a, b in zip(ra, rb, strict=True))
        if eff == h.motor_efficiency and same_stuck:
            return
        self._announce(h, eff, stuck, t_us)
        self._health = ActuatorHealth(h.version + 1, eff, stuck)
        self._stuck_published = any(math.isfinite(a) for row in stuck for a in row)
        self.changed_usec = t_us

    def _announce(self, old: ActuatorHealth, eff: tuple[float, ...], stuck: tuple[tuple[float, ...], ...],
                  t_us: int) -> None:
        for i, (a, b) in enumerate(zip(old.motor_efficiency, eff, strict=True)):
            name = f"motor {i + 1} ({self.rotor_names[i]})"
            if b <= 0.0 < a:
                self._weak_pending.pop(i, None)
                self._weak_told[i] = 0.0
                self._say(ml.MAV_SEVERITY_CRITICAL, f"{name} dead")
            elif b == 1.0 and a < 1.0:
                self._weak_pending.pop(i, None)
                self._weak_told[i] = 1.0
                self._say(ml.MAV_SEVERITY_INFO, f"{name} healthy again")
            elif 0.0 < b < 1.0 and a != b:
                self._weak_pending[i] = t_us  # told once it has settled
        for i, (ra, rb) in enumerate(zip(old.stuck_angle, stuck, strict=True)):
            for j, (a, b) in enumerate(zip(ra, rb, strict=True)):
                name = f"servo {self.rotor_names[i]}.{self.joint_names[i][j]} (channel {self.servo_channel[i][j]})"
                if math.isfinite(b) and not math.isfinite(a):
                    self._say(ml.MAV_SEVERITY_CRITICAL, f"{name} stuck at {b:.3f} rad")
                elif math.isfinite(a) and not math.isfinite(b):
                    self._say(ml.MAV_SEVERITY_INFO, f"{name} moves again")

    def _say(self, severity: int, text: str) -> None:
        if self.notify is not None:
            self.notify(severity, text)
