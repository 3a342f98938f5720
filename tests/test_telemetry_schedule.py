"""The telemetry scheduler's shortcut (nothing due before the soonest stream) changes nothing: the
same streams on the same ticks as the plain rule, every stream's due time against the clock, through
interval changes, disabled streams and clock jumps."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

import autopilot.app  # noqa: F401  (every stream the autopilot sends: its modules register them as they load)
from autopilot.gcs.telemetry import STREAMS, TelemetryScheduler


class PlainSchedule:
    """The rule itself: a stream is due when the clock reached its time; the next time is one interval on,
    or one interval after now when the clock jumped past it."""

    def __init__(self) -> None:
        self.interval = {n: int(1e6 / r) for n, (r, _) in STREAMS.items()}
        self.next = dict.fromkeys(STREAMS, 0)

    def set_interval(self, name: str, interval_us: int | None) -> None:
        self.interval[name] = int(1e6 / STREAMS[name][0]) if interval_us is None else interval_us
        self.next[name] = 0

    def due(self, now: int) -> list[str]:
        out = []
        for name in STREAMS:
            iv = self.interval[name]
            if iv > 0 and now >= self.next[name]:
                on = self.next[name] + iv
                self.next[name] = on if on > now else now + iv
                out.append(name)
        return out


NAMES = sorted(STREAMS)
step = st.one_of(
    st.tuples(st.just("tick"), st.integers(1, 300_000)),  # the clock moves on (4 ms periods, or a jump)
    st.tuples(st.just("set"), st.sampled_from(NAMES), st.one_of(st.none(), st.integers(-1, 2_000_000))),
)


@settings(max_examples=150, deadline=None)
@given(st.lists(step, min_size=1, max_size=400))
def test_the_same_streams_on_the_same_ticks(steps) -> None:
    fast, plain = TelemetryScheduler(), PlainSchedule()
    now = 0
    for s in steps:
        if s[0] == "tick":
            now += s[1]
            assert [n for n, _ in fast.due(now)] == plain.due(now), now
        else:
            fast.set_interval(s[1], s[2])
            plain.set_interval(s[1], s[2])


def test_every_stream_disabled_sends_nothing_and_one_enabled_comes_back() -> None:
    sched = TelemetryScheduler()
    for n in NAMES:
        sched.set_interval(n, 0)
    assert all(sched.due(t) == [] for t in range(0, 2_000_000, 4000))
    sched.set_interval("HEARTBEAT", None)
    assert [n for n, _ in sched.due(2_000_000)] == ["HEARTBEAT"]
    assert sched.due(2_500_000) == [] and [n for n, _ in sched.due(3_000_000)] == ["HEARTBEAT"]
