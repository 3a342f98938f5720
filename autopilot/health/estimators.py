"""Per-actuator health estimators, fed with one TRI_ACTUATOR_STATE sample per control period.

Each runs a model of the *healthy* actuator on the commands the simulator reports (the same
models as simulator/actuators.py, from the airframe's motor and servo specs) and compares it with
what was measured.

Speed-governed motor (``MotorSpeedEfficiency``). A motor at efficiency e reaches sqrt(e) times its
speed setpoint (and sqrt(e) times max speed): it follows g w_cmd, g = sqrt(e), with the healthy
motor's lag. Off the slew limit one period dt of that lag is exact and linear in g,
    w_k = d w_k-1 + (1 - d) g w_cmd,   d = exp(-dt / tau),
so g is the least-squares gain of y = w_k - d w_k-1 on x = (1 - d) w_cmd,
    g = sum lam^j x y / sum lam^j x^2,   e = g^2,
with exponential forgetting (time constant ``forget_s``, 0.02 s: five periods). One period's sample
says all, and no history of slew-limited transients biases it (a model run on the commands alone
did, by ~1 %, at the edge where the allocator keeps a weak motor near full speed). The short memory
suits the simulator's noise-free speeds, and each period of delay costs attitude on a soft loop:
with 0.08 s paper 001's vehicle swung 0.34 rad when a motor dropped to 60 %, with 0.02 s 0.026 rad;
a real ESC's speed telemetry would want a longer one. A sample counts only when the motor is
commanded well above idle (w_cmd > 0.3 max speed) and the measured speed moved by less than half
the slew limit over the period (then no sub-step met the limit). A dead motor (e = 0) spins down in
~40 ms (slew-limited: no samples), then sits at 0 while commanded: the estimate crosses 0.5 within
~30 ms of the fault and 0.1 (dead) within ~0.1 s. A motor the allocator no longer commands (a dead
one it dropped) gives no samples: its estimate holds, and a dead motor stays dead until something
clears it.

Torque-driven motor (``MotorTorqueEfficiency``, paper 002). The torque delivered over a period
follows from the rotor's axial momentum balance J_p w' = u - D_p w (the body's axial acceleration
J_p d.omega' is dropped: ~1e-5 of the torques here):
    u_delivered = J_p (w_k - w_k-1) / dt + D_p (w_k + w_k-1) / 2,
and the healthy model slews towards the commanded torque at the slew limit; e = the least-squares
gain of u_delivered on the model's torque, forgetting and gating as above (|u| > 0.2 u_max).

Servo (``ServoStuckDetector``). A healthy servo moves from its last measured angle towards the
command at most rate * dt (held inside its travel). When it should have moved by more than
``tol`` (4 mrad) but moved by less than a fifth of that, period after period for ``persist_s``
(60 ms), it is stuck, at the measured angle. A stuck servo that is seen to move again by more than
3 tol is free. A servo delay (``delay_s``) is honoured by comparing with the command of delay_s ago.
"""

from __future__ import annotations

import math
from collections import deque

from airframes.schema import MotorSpec, ServoSpec

MAX_GAP_S = 0.1  # a longer gap between samples restarts the models from the measurements


class MotorSpeedEfficiency:
    """Efficiency e (delivered / commanded thrust) of one speed-governed motor."""

    def __init__(self, spec: MotorSpec, forget_s: float = 0.02, gate: float = 0.3) -> None:
        self.tau = spec.time_constant_s
        self.slew = spec.slew_limit_rad_s2
        self.w_max = spec.max_speed_rad_s
        self.forget_s = forget_s
        self.gate = gate * self.w_max
        self.reset()

    def reset(self) -> None:
        self.w_prev: float | None = None
        self.num = 0.0
        self.den = 0.0
        self.gain = 1.0  # sqrt(e)

    @property
    def efficiency(self) -> float:
        g = self.gain
        return min(g * g, 1.0)

    def update(self, dt: float, cmd: float, meas: float) -> None:
        if not (math.isfinite(cmd) and math.isfinite(meas)):
            return
        w0 = self.w_prev
        self.w_prev = meas
        if w0 is None or not 0.0 < dt <= MAX_GAP_S:
            return
        # off the slew limit the lag is linear: w1 = d w0 + (1 - d) g cmd exactly, d = exp(-dt / tau);
        # a change of at most half the slew limit over the period never met the limit on a sub-step
        if cmd <= self.gate or abs(meas - w0) > 0.5 * self.slew * dt:
            return
        d = math.exp(-dt / self.tau)
        x = (1.0 - d) * cmd
        y = meas - d * w0
        lam = math.exp(-dt / self.forget_s)
        self.num = lam * self.num + x * y
        self.den = lam * self.den + x * x
        self.gain = min(max(self.num / self.den, 0.0), 1.2)


class MotorTorqueEfficiency:
    """Efficiency e (delivered / commanded torque) of one torque-driven rotor."""

    def __init__(self, spec: MotorSpec, forget_s: float = 0.02, gate: float = 0.2, steady: float = 0.02) -> None:
        self.j_p = spec.rotor_inertia_kgm2
        self.d_p = spec.rotor_viscosity_nms
        self.slew = spec.torque_slew_nm_s
        self.u_max = spec.max_torque_nm
        self.forget_s = forget_s
        self.gate = gate * self.u_max
        self.steady = steady * self.u_max
        self.reset()

    def reset(self) -> None:
        self.u_model = 0.0
        self.w_prev: float | None = None
        self.num = 0.0
        self.den = 0.0
        self.gain = 1.0

    @property
    def efficiency(self) -> float:
        return min(max(self.gain, 0.0), 1.0)

    def update(self, dt: float, cmd: float, w: float) -> None:
        if not (math.isfinite(cmd) and math.isfinite(w)):
            return
        w_prev = self.w_prev
        self.w_prev = w
        if w_prev is None or not 0.0 < dt <= MAX_GAP_S:
            return
        step = self.slew * dt
        u0 = self.u_model
        u1 = u0 + min(max(cmd - u0, -step), step)
        self.u_model = u1
        u_avg = 0.5 * (u0 + u1)
        delivered = self.j_p * (w - w_prev) / dt + self.d_p * 0.5 * (w + w_prev)
        if abs(u_avg) > self.gate and abs(cmd - u1) < self.steady:
            lam = math.exp(-dt / self.forget_s)
            ratio = min(max(delivered / u_avg, -0.2), 1.2)
            self.num = lam * self.num + ratio * u_avg * u_avg
            self.den = lam * self.den + u_avg * u_avg
            self.gain = self.num / self.den


class ServoStuckDetector:
    """Is one tilt servo stuck, and where."""

    def __init__(self, spec: ServoSpec, tol_rad: float = 0.004, persist_s: float = 0.06) -> None:
        self.rate = spec.rate_limit_rad_s
        self.lo, self.hi = spec.min_rad, spec.max_rad
        self.delay_us = round(spec.delay_s * 1e6)
        self.tol = tol_rad
        self.persist_s = persist_s
        self._cmds: deque[tuple[int, float]] = deque()
        self.reset()

    def reset(self) -> None:
        self.prev: float | None = None
        self.evidence_s = 0.0
        self.stuck = False
        self.angle = math.nan
        self._cmds.clear()

    def _command_seen(self, t_us: int, cmd: float) -> float:
        """The command the servo acts on now: the latest one, or the one of delay_s ago."""
        if self.delay_us <= 0:
            return cmd
        q = self._cmds
        q.append((t_us, cmd))
        while len(q) > 1 and q[1][0] <= t_us - self.delay_us:
            q.popleft()
        return q[0][1]

    def update(self, t_us: int, dt: float, cmd: float, meas: float) -> None:
        if not (math.isfinite(cmd) and math.isfinite(meas)):
            return
        cmd = self._command_seen(t_us, cmd)
        prev = self.prev
        self.prev = meas
        if prev is None or not 0.0 < dt <= MAX_GAP_S:
            self.evidence_s = 0.0
            return
        if self.stuck:
            if abs(meas - self.angle) > 3.0 * self.tol:  # it moves: free again
                self.stuck = False
                self.angle = math.nan
                self.evidence_s = 0.0
            return
        step = self.rate * dt
        expected = min(max(prev + min(max(cmd - prev, -step), step), self.lo), self.hi)
        want = abs(expected - prev)
        moved = abs(meas - prev)
        if want > self.tol and moved < 0.2 * want:
            self.evidence_s += dt
            if self.evidence_s >= self.persist_s - 1e-9:
                self.stuck = True
                self.angle = meas
        elif moved >= 0.5 * want:
            self.evidence_s = 0.0
