"""Keeping deadlines in the free-running real-time mode, at either end of the sim link.

Both tri-sim and tri-autopilot run a fixed-period loop on the wall clock there (DESIGN §3). What
makes a CPython loop late, and what is done about each:

* oversleeping: ``time.sleep`` wakes up to a scheduler tick late. ``wait_until`` sleeps until
  ``SPIN_BEFORE_S`` before the deadline and polls the clock for the rest;
* the garbage collector: a collection of the older generations can take milliseconds at any
  allocation. ``GcOutOfTheLoop`` freezes what start-up built (``gc.freeze``: never scanned
  again), turns automatic collection off and collects the young generation by hand, between
  periods, when the loop has the slack for it (lockstep only freezes: ``freeze_start_up``);
* other processes: with ``--rt-priority N`` the loop asks for SCHED_FIFO priority N and locks
  its memory (mlockall), where the system permits (root, or CAP_SYS_NICE / RLIMIT_RTPRIO);
  where not, it says so and runs at normal priority. Not the default: a FIFO loop that spins
  would take the core from everything else on a two-core machine.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import os
import time
from collections.abc import Callable

SPIN_BEFORE_S = 0.0004  # the last stretch before a deadline is polled, not slept (a sleep can overshoot)
GC_SLACK_S = 0.0015  # collect by hand only with at least this much time left before the next deadline
GC_YOUNG_THRESHOLD = 700  # allocations since the last collection (CPython's own default threshold)
MCL_CURRENT, MCL_FUTURE = 1, 2


def wait_until(deadline: float, clock: Callable[[], float] = time.monotonic,
               sleep: Callable[[float], None] = time.sleep, stop: Callable[[], bool] = lambda: False,
               longest_sleep_s: float = 0.2) -> None:
    """Return at the deadline (clock seconds): sleep until just before it, then poll the clock. (A clock
    that stands still between two reads, as a test's fake one does, is slept on instead.)"""
    last = None
    while not stop():
        now = clock()
        remaining = deadline - now
        if remaining <= 0.0:
            return
        if now == last:  # a clock that does not move by itself: sleep the rest
            sleep(remaining)
            return
        last = now
        if remaining > SPIN_BEFORE_S:
            sleep(min(remaining - SPIN_BEFORE_S, longest_sleep_s))


def freeze_start_up() -> None:
    """What start-up built (the modules, the dialect's tables, the vehicle, the allocator's matrices) is
    never scanned again: a collection of the older generations then walks only what the loop made since.
    Lockstep keeps the automatic collections (there is no slack to schedule them by hand, and a long run
    must still free its cycles); measured by perf on a --speed max hover, the collector's share of the
    autopilot's CPU went from 1.1 to 0.02 %, of the simulator's from 0.42 to 0.06 %."""
    gc.collect()
    gc.freeze()


def refreeze() -> None:
    """After the loop replaced what start-up built (a reboot: autopilot/reboot.py): the old objects are frozen,
    and hold cycles, so no collection could free them; unfrozen, collected, and the new ones frozen instead.
    A full collection: milliseconds, taken where the loop has stopped for a reboot anyway."""
    gc.unfreeze()
    gc.collect()
    gc.freeze()


class GcOutOfTheLoop:
    """Garbage collection only between periods, and only when there is time for it."""

    def __init__(self) -> None:
        self.collections = 0
        self.was_enabled = gc.isenabled()
        freeze_start_up()
        gc.disable()

    def between_periods(self, slack_s: float) -> None:
        if slack_s >= GC_SLACK_S and gc.get_count()[0] >= GC_YOUNG_THRESHOLD:
            gc.collect(0)
            self.collections += 1

    def close(self) -> None:
        gc.unfreeze()
        if self.was_enabled:
            gc.enable()


def request_realtime_priority(priority: int | None) -> str:
    """SCHED_FIFO at priority and mlockall, if priority is given and the system permits; what was obtained,
    in words (printed at start-up)."""
    if priority is None:
        return "normal priority (--rt-priority N asks for SCHED_FIFO)"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError, ValueError) as e:
        return f"SCHED_FIFO {priority} not permitted ({e}): normal priority"
    got = f"SCHED_FIFO priority {priority}"
    libc_name = ctypes.util.find_library("c")
    libc = ctypes.CDLL(libc_name, use_errno=True) if libc_name else None
    if libc is None or libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
        err = ctypes.get_errno() if libc is not None else 0
        return f"{got}, memory not locked ({os.strerror(err) if err else 'no libc'})"
    return f"{got}, memory locked"
