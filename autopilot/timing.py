"""Timing of the loop and of its link to the simulator.

``DeadlineStats``: wake-up jitter and missed deadlines of the free-running (real-time) loop.

``SilenceWatchdog``: when has the simulator been silent for too long? The simulator's HIL_SENSOR
is the tick; the link is lost when none has come for ``SILENCE_PERIODS`` control periods, read as
follows.

* Real time: 3 periods of the wall clock since the last HIL_SENSOR arrived, but never less than
  ``REALTIME_FLOOR_S``. A bare 3 periods (12 ms at 250 Hz) would declare a healthy simulator dead
  within a minute on this 2-core VM: hovering 60 s, the longest wait for a tick was 12.9 ms idle and
  76 ms with two busy processes on the cores (CPython scheduler stalls of either process). The
  floor is 2.6x the worst seen under that load. How often the bare rule would have fired is
  counted (``over_three_periods``, in tri-autopilot's summary).
* Lockstep: the simulator owns time, so no sim time passes while it is silent and "3 periods" of
  sim time never elapse: the bound has to be in wall time. The simulator does not wait for
  anyone but the autopilot, so once the autopilot has answered a tick, the next batch is owed
  after one period of the simulator's pacing (P / speed at --speed N, a round trip at max). The
  limit is 3 of those, measured (a moving average of the wall time between ticks, which also
  covers --speed 0.01), never less than ``LOCKSTEP_FLOOR_S``, and counted from the autopilot's
  answer, so the autopilot's own slow ticks are never blamed on the simulator. Measured the same
  way: at most 28 ms from an answer to the next tick (--speed 1, 4 and max, idle or loaded).
* Before the first HIL_SENSOR the simulator may still be starting: ``START_SILENCE_S``.

EOF and resets need no watchdog: they are seen by the first recv or send after them.
"""

from __future__ import annotations

import time

SILENCE_PERIODS = 3
REALTIME_FLOOR_S = 0.2
LOCKSTEP_FLOOR_S = 0.2
START_SILENCE_S = 10.0
GAP_AVERAGE_WEIGHT = 0.1  # weight of the newest tick gap in the lockstep pacing estimate
SIM_LOSS_GRACE_S = 2.0  # after the loss, the ground-station link stays this long (tri-autopilot --sim-loss-grace)


class DeadlineStats:
    def __init__(self, period_s: float) -> None:
        self.period = period_s
        self.lateness_us: list[float] = []
        self.missed = 0
        self.gc_collections = 0  # young-generation collections done by hand between periods

    def record(self, lateness_s: float) -> None:
        if len(self.lateness_us) < 1_000_000:
            self.lateness_us.append(max(lateness_s, 0.0) * 1e6)

    def percentile(self, q: float) -> float:
        if not self.lateness_us:
            return 0.0
        xs = sorted(self.lateness_us)
        return xs[min(len(xs) - 1, int(q * len(xs)))]

    def summary(self) -> str:
        return (f"jitter p50 {self.percentile(0.5):.0f} us, p99 {self.percentile(0.99):.0f} us, "
                f"max {self.percentile(1.0):.0f} us, missed deadlines {self.missed} of {len(self.lateness_us)}, "
                f"gc collections between periods {self.gc_collections}")


class SilenceWatchdog:
    """The wall-clock deadline by which the simulator's next HIL_SENSOR is due (monotonic seconds)."""

    def __init__(self, period_s: float, lockstep: bool, floor_s: float | None = None,
                 start_s: float = START_SILENCE_S, now: float | None = None) -> None:
        self.period_s = period_s
        self.lockstep = lockstep
        self.floor_s = (LOCKSTEP_FLOOR_S if lockstep else REALTIME_FLOOR_S) if floor_s is None else floor_s
        self.start_s = start_s
        self.last_heard: float | None = None
        self._since = time.monotonic() if now is None else now  # silence counts from here
        self._gap_s = period_s  # lockstep: wall time between ticks, averaged
        self.deadline = self._since + start_s
        self.longest_silence_s = 0.0  # the longest wait for a tick seen (for the summary)
        self.over_three_periods = 0  # waits a bare "3 periods" rule would have called a lost link

    @property
    def limit_s(self) -> float:
        if self.last_heard is None:
            return self.start_s
        pace = self._gap_s if self.lockstep else self.period_s
        return max(SILENCE_PERIODS * pace, self.floor_s)

    def heard(self, now: float) -> None:
        """A HIL_SENSOR arrived."""
        if self.last_heard is not None:
            waited = now - self._since
            self.longest_silence_s = max(self.longest_silence_s, waited)
            if waited > SILENCE_PERIODS * (self._gap_s if self.lockstep else self.period_s):
                self.over_three_periods += 1
            self._gap_s += GAP_AVERAGE_WEIGHT * (now - self.last_heard - self._gap_s)
        self.last_heard = self._since = now
        self.deadline = now + self.limit_s

    def answered(self, now: float) -> None:
        """The autopilot sent its answer: in lockstep the simulator owes the next tick from now."""
        if self.lockstep and self.last_heard is not None:
            self._since = now
            self.deadline = now + self.limit_s

    def silent_for(self, now: float) -> float:
        return now - self._since
