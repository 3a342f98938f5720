"""The simulator's loop: lockstep (the simulator owns time) or free-running real time.

Lockstep, once per control period P (1 / autopilot.loop_rate_hz) at sim time t (µs, from 0):

1. apply the faults received since the last boundary;
2. pace: sleep until wall_start + t / speed (absolute, so no drift; ``speed=None`` = max);
3. send the batch stamped t (see ``simulator.messages``), HIL_SENSOR last;
4. wait for HIL_ACTUATOR_CONTROLS with time_usec == t. Any other stamp is stale: ignored and
   counted. If no answer comes within ``resend_timeout_s`` of wall time (a frame lost, e.g.
   swallowed by garbage on the link), the same HIL_SENSOR is sent again: the autopilot answers
   a HIL_SENSOR whose stamp it has already answered with the same controls, without stepping;
5. apply the 16 controls and the armed flag, integrate P in physics substeps, t += P.

A disconnect freezes the state; on reconnect the period restarts at step 1 with the same t.

Real time: period k starts at the absolute wall deadline wall_start + k P; the batch is sent,
everything received until the next deadline is handled and the latest HIL_ACTUATOR_CONTROLS
(whatever its stamp: the autopilot stamps with its own clock) drives the next period; periods
with no new frame are counted as held. A period started more than P late is a missed
deadline; more than ``REANCHOR_S`` behind, the schedule is re-anchored rather than raced.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mavlink_dialect import mavlink
from mavlink_dialect.period_costs import PeriodCosts
from mavlink_dialect.realtime import GcOutOfTheLoop, freeze_start_up, wait_until
from simulator import messages
from simulator.faults import apply_fault
from simulator.sim_link import SimLink
from simulator.vehicle import Vehicle

POLL_S = 0.2  # longest blocking wait, so that a stop request is seen promptly
SPIN_S = 0.001  # at --speed max the answer is polled for this long before sleeping (a 1.4x faster SIL)
REANCHOR_S = 0.5
ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED


@dataclass
class RunStats:
    periods: int = 0
    stale_actuator_frames: int = 0
    other_frames: int = 0
    resends: int = 0
    deadline_misses: int = 0
    held_periods: int = 0  # real time: periods run on old controls (no new frame arrived)
    reanchors: int = 0
    connections: int = 0
    faults_applied: int = 0
    faults_rejected: int = 0
    wall_running_s: float = 0.0


def timing_from_airframe(loop_rate_hz: float, physics_rate_hz: float) -> tuple[int, int, float]:
    """(control period µs, physics substeps per period, physics dt s); integer ratios required."""
    period_us = 1e6 / loop_rate_hz
    if abs(period_us - round(period_us)) > 1e-6:
        raise ValueError(f"autopilot.loop_rate_hz {loop_rate_hz}: the period must be a whole number of µs")
    ratio = physics_rate_hz / loop_rate_hz
    if ratio < 1 or abs(ratio - round(ratio)) > 1e-9:
        raise ValueError(
            f"simulation.physics_rate_hz ({physics_rate_hz}) must be an integer multiple of "
            f"autopilot.loop_rate_hz ({loop_rate_hz})"
        )
    return round(period_us), round(ratio), 1.0 / physics_rate_hz


class SimLoop:
    def __init__(
        self,
        vehicle: Vehicle,
        link: SimLink,
        *,
        speed: float | None = 1.0,
        realtime: bool = False,
        duration_s: float | None = None,
        resend_timeout_s: float = 1.0,
        log: Callable[[str], None] = lambda s: None,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        af = vehicle.airframe
        self.period_us, self.substeps, self.dt = timing_from_airframe(
            af.autopilot.loop_rate_hz, af.simulation.physics_rate_hz
        )
        if speed is not None and not speed > 0.0:
            raise ValueError("speed must be > 0 (or None for as fast as possible)")
        self.vehicle = vehicle
        self.link = link
        self.speed = speed
        self.realtime = realtime
        self.duration_us = None if duration_s is None else round(duration_s * 1e6)
        self.resend_timeout_s = resend_timeout_s
        self.log = log
        self.clock = clock
        self.sleep = sleep
        self.t_us = 0
        self.stats = RunStats()
        self.costs = PeriodCosts()  # wall time per section of the lockstep period (printed at exit)
        link.costs = self.costs
        self.stop_requested = False
        self._pending_faults: list[Any] = []
        self._anchor = 0.0  # wall time of sim time 0 under the current pacing
        self._run_start: float | None = None
        self._waiting_s = 0.0
        self._rtf_mark: tuple[int, float] | None = None

    # --- shared pieces -----------------------------------------------------------------------

    @property
    def sim_time_s(self) -> float:
        return self.t_us * 1e-6

    def _done(self) -> bool:
        return self.stop_requested or (self.duration_us is not None and self.t_us >= self.duration_us)

    def _await_peer(self) -> bool:
        """Block until an autopilot connects (True) or a stop is requested (False)."""
        start = self.clock()
        while not self.stop_requested:
            if self.link.wait_for_peer(POLL_S):
                self._on_connected(start)
                return True
        return False

    def _on_connected(self, waiting_since: float) -> None:
        self.costs.restart()
        now = self.clock()
        if self._run_start is None:
            self._run_start = now
        else:
            self._waiting_s += now - waiting_since
        self.stats.connections += 1
        rate = self.speed if (self.speed is not None and not self.realtime) else 1.0
        self._anchor = now - self.sim_time_s / rate
        self._rtf_mark = None

    def _apply_pending_faults(self) -> None:
        for m in self._pending_faults:
            why = apply_fault(self.vehicle, m.fault, m.index, m.value, bool(m.enable))
            if why is None:
                self.stats.faults_applied += 1
                self.log(
                    f"fault {m.fault} index {m.index} value {m.value} enable {m.enable} applied at "
                    f"t = {self.sim_time_s:.3f} s"
                )
            else:
                self.stats.faults_rejected += 1
                self.log(f"fault ignored: {why}")
        self._pending_faults.clear()

    def _real_time_factor(self) -> float:
        now = self.clock()
        mark = self._rtf_mark
        self._rtf_mark = (self.t_us, now)
        if mark is None or now <= mark[1]:
            return 0.0
        return (self.t_us - mark[0]) * 1e-6 / (now - mark[1])

    def _batch(self) -> tuple[list[bytes], bytes]:
        """This period's frames (HIL_SENSOR last) and the HIL_SENSOR frame alone."""
        t = self.t_us
        v = self.vehicle
        v.time_s = t * 1e-6  # sim time is the µs counter; no float drift over long runs
        r = v.snapshot()
        # (type, constructor arguments): packed as they are, no message object made (FramePacker.pack_fields)
        out = [messages.local_truth_fields(t, r), messages.actuator_state_fields(t, r)]
        imu, fix = v.sensors.sample(t, r.q, r.gyro_frd, r.specific_force_frd, r.p_ned, r.v_ned)
        if (t // self.period_us) % messages.SLOW_DIVIDER == 0:
            rtf = self._real_time_factor()
            out.append(messages.state_quaternion_fields(t, r, v.sensors, v.wind.wind_ned))
            out.append(messages.sim_status_fields(t, v.faults_active, r.disturbance_active, r.disturbance, rtf))
        if fix is not None:  # at the model's GPS rate (with simulation.sensors), else every SLOW_DIVIDER-th
            out.append(messages.hil_gps_fields(t, fix))
        out.append(messages.hil_sensor_fields(t, imu))
        self.costs.lap("sensors")
        pack = self.link.pack_fields
        frames = [pack(cls, *args) for cls, args in out]
        self.costs.lap("encode")
        return frames, frames[-1]

    def _integrate_period(self) -> None:
        v = self.vehicle
        dt = self.dt
        for _ in range(self.substeps):
            v.step(dt)
        self.t_us += self.period_us
        self.stats.periods += 1
        self.costs.lap("physics")
        self.costs.period_done()

    def _sleep_until(self, wall: float) -> None:
        while not self.stop_requested:
            remaining = wall - self.clock()
            if remaining <= 0.0:
                return
            self.sleep(min(remaining, POLL_S))

    def _sort(self, msgs: list[Any]) -> list[Any]:
        """Queue faults, count the rest; return the HIL_ACTUATOR_CONTROLS frames in order."""
        controls = []
        for m in msgs:
            kind = m.get_type()
            if kind == "HIL_ACTUATOR_CONTROLS":
                controls.append(m)
            elif kind == "TRI_SIM_FAULT":
                self._pending_faults.append(m)
            else:
                self.stats.other_frames += 1
        return controls

    def _apply_controls(self, m: Any) -> None:
        self.vehicle.apply_controls(m.controls, bool(m.mode & ARMED))
        self.costs.lap("controls")

    # --- lockstep ----------------------------------------------------------------------------

    def _await_answer(self, tick: bytes) -> Any | None:
        """The HIL_ACTUATOR_CONTROLS answering this period's stamp; None on disconnect or stop."""
        resend_at = self.clock() + self.resend_timeout_s
        answer = None
        while answer is None and not self.stop_requested:
            wait = min(POLL_S, max(0.0, resend_at - self.clock()))
            msgs = self.link.receive(wait)
            if msgs is None:
                return None
            for m in self._sort(msgs):
                if answer is None and m.time_usec == self.t_us:
                    answer = m
                else:
                    self.stats.stale_actuator_frames += 1
            if answer is None and self.clock() >= resend_at:
                self.stats.resends += 1
                if not self.link.send_frames([tick]):
                    return None
                resend_at = self.clock() + self.resend_timeout_s
        return answer

    def _run_lockstep(self) -> None:
        if self.speed is None:
            self.link.spin(SPIN_S)
        freeze_start_up()  # the collections then walk only what the loop makes (mavlink_dialect/realtime.py)
        try:
            self._lockstep_periods()
        finally:
            gc.unfreeze()  # (a loop run in a longer-lived process, as the tests run it, leaves nothing frozen)

    def _lockstep_periods(self) -> None:
        while not self._done():
            if not self.link.connected:
                if not self._await_peer():
                    return
                continue
            self._apply_pending_faults()
            if self.speed is not None:
                self._sleep_until(self._anchor + self.sim_time_s / self.speed)
                if self.stop_requested:
                    return
            self.costs.lap("pace")
            frames, tick = self._batch()
            if not self.link.send_frames(frames):
                continue
            self.costs.lap("send")
            answer = self._await_answer(tick)
            if answer is None:
                continue
            self._apply_controls(answer)
            self._integrate_period()

    # --- free-running real time --------------------------------------------------------------

    def _run_realtime(self) -> None:
        gc_guard = GcOutOfTheLoop()  # collections only between periods with slack (mavlink_dialect/realtime.py)
        try:
            self._realtime_periods(gc_guard)
        finally:
            gc_guard.close()

    def _realtime_periods(self, gc_guard: GcOutOfTheLoop) -> None:
        period_s = self.period_us * 1e-6
        latest = None
        while not self._done():
            if not self.link.connected:
                if not self._await_peer():
                    return
                continue
            deadline = self._anchor + self.sim_time_s
            late = self.clock() - deadline
            if late > period_s:
                self.stats.deadline_misses += 1
                if late > REANCHOR_S:
                    self.stats.reanchors += 1
                    self._anchor += late
                    deadline += late
            else:
                wait_until(deadline, self.clock, self.sleep, lambda: self.stop_requested, POLL_S)
            self._apply_pending_faults()
            frames, _ = self._batch()
            if not self.link.send_frames(frames):
                continue
            next_deadline = deadline + period_s
            fresh = None
            while not self.stop_requested:
                remaining = next_deadline - self.clock()
                gc_guard.between_periods(remaining)  # while waiting for the answer, if there is time
                msgs = self.link.receive(min(POLL_S, max(0.0, remaining)))
                if msgs is None:
                    break
                for m in self._sort(msgs):
                    fresh = m  # whatever its stamp: the autopilot runs on its own clock here
                if remaining <= 0.0:
                    break
            if not self.link.connected or self.stop_requested:
                continue
            if fresh is not None:
                latest = fresh
            else:
                self.stats.held_periods += 1
            if latest is not None:
                self._apply_controls(latest)
            self._integrate_period()

    # --- entry -------------------------------------------------------------------------------

    def run(self) -> RunStats:
        if self.link.connected:  # a transport that comes up connected
            self._on_connected(self.clock())
        try:
            if self.realtime:
                self._run_realtime()
            else:
                self._run_lockstep()
        finally:
            if self._run_start is not None:
                self.stats.wall_running_s = self.clock() - self._run_start - self._waiting_s
        return self.stats

    def summary(self) -> str:
        s = self.stats
        rtf = self.sim_time_s / s.wall_running_s if s.wall_running_s > 0 else 0.0
        held = f"periods on held controls {s.held_periods}, " if self.realtime else ""
        return (
            f"tri-sim: sim time {self.sim_time_s:.3f} s, {s.periods} periods, real-time factor {rtf:.2f}, "
            f"stale actuator frames {s.stale_actuator_frames}, deadline misses {s.deadline_misses}, {held}"
            f"bad frames {self.link.bad_frames}, resends {s.resends}, "
            f"non-finite controls {self.vehicle.nonfinite_commands}, "
            f"faults applied {s.faults_applied} rejected {s.faults_rejected}\n"
            f"tri-sim: {self.costs.report()}"
        )
