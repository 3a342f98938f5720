"""Deadline statistics of a free-running loop: wake-up jitter and missed deadlines."""

from __future__ import annotations


class DeadlineStats:
    def __init__(self, period_s: float) -> None:
        self.period = period_s
        self.lateness_us: list[float] = []
        self.missed = 0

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
                f"max {self.percentile(1.0):.0f} us, missed deadlines {self.missed}")
