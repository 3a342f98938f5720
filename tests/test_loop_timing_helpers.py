"""The helpers both loops share: the period-cost accounting and the real-time waits (mavlink_dialect)."""

from __future__ import annotations

import gc
import time

from mavlink_dialect.period_costs import PeriodCosts, parse_report
from mavlink_dialect.realtime import SPIN_BEFORE_S, GcOutOfTheLoop, request_realtime_priority, wait_until


class FakeClock:
    def __init__(self) -> None:
        self.now = 10.0
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, s: float) -> None:
        self.sleeps.append(s)
        self.now += s


def test_wait_until_sleeps_short_of_the_deadline_then_needs_no_sleep_past_it() -> None:
    clock = FakeClock()
    wait_until(10.1, clock, clock.sleep)
    assert clock.now >= 10.1 and abs(clock.sleeps[0] - (0.1 - SPIN_BEFORE_S)) < 1e-12  # the last bit polled
    clock.sleeps.clear()
    wait_until(9.0, clock, clock.sleep)  # already late: returns at once
    assert clock.sleeps == []
    stopped = FakeClock()
    wait_until(1e9, stopped, stopped.sleep, stop=lambda: True)
    assert stopped.sleeps == []


def test_wait_until_on_the_real_clock_is_not_early() -> None:
    for ahead in (0.0002, 0.002):
        deadline = time.monotonic() + ahead
        wait_until(deadline)
        assert time.monotonic() >= deadline


def test_the_gc_is_out_of_the_loop_and_back_after() -> None:
    was = gc.isenabled()
    guard = GcOutOfTheLoop()
    try:
        assert not gc.isenabled() and gc.get_freeze_count() > 0
        junk = [[k] for k in range(5000)]  # young objects: a collection is due
        guard.between_periods(0.0)  # no slack: none
        assert guard.collections == 0
        guard.between_periods(1.0)
        assert guard.collections == 1 and junk
    finally:
        guard.close()
    assert gc.isenabled() == was and gc.get_freeze_count() == 0


def test_realtime_priority_is_only_asked_for_and_always_said() -> None:
    assert "normal priority" in request_realtime_priority(None)
    assert "not permitted" in request_realtime_priority(1000)  # outside 1..99: refused by the system


def test_period_costs_report_round_trips_and_a_cut_line_is_none() -> None:
    costs = PeriodCosts()
    for _ in range(4):
        costs.lap("physics")
        costs.lap("wait")
        costs.period_done()
    line = "tri-sim: " + costs.report()
    periods, parsed = parse_report(line)  # type: ignore[misc]
    assert periods == 4 and set(parsed) == {"physics", "wait"} and all(v >= 0.0 for v in parsed.values())
    assert parse_report(line[: len(line) // 2] + "tri-autopilot: stopped after 3 ticks") is None
    assert parse_report("no report here") is None
