"""Where the wall time of one lockstep period goes, at either end of the sim link.

Each process marks the end of each section of its period (``lap("physics")``) on the
perf_counter clock; the sections' totals divided by the periods counted are the per-period
cost table of ``make bench`` (benchmarks/bench_period.py), printed by both processes at exit
as one line:

    period costs over 7259 periods (µs): wait 512.3, decode 21.0, physics 47.9, ...

A lap costs two dictionary operations and one clock read (about 0.2 µs), so the accounting is
always on; nothing is logged per period.
"""

from __future__ import annotations

from time import perf_counter

PREFIX = "period costs over "


class PeriodCosts:
    __slots__ = ("totals", "periods", "_mark")

    def __init__(self) -> None:
        self.totals: dict[str, float] = {}
        self.periods = 0
        self._mark = perf_counter()

    def restart(self) -> None:
        """The next lap starts now (after a pause that is no section's, e.g. a reconnection)."""
        self._mark = perf_counter()

    def lap(self, section: str) -> None:
        now = perf_counter()
        totals = self.totals
        totals[section] = totals.get(section, 0.0) + (now - self._mark)
        self._mark = now

    def period_done(self) -> None:
        self.periods += 1

    def per_period_us(self) -> dict[str, float]:
        n = max(self.periods, 1)
        return {k: v * 1e6 / n for k, v in self.totals.items()}

    def report(self) -> str:
        parts = ", ".join(f"{k} {v:.1f}" for k, v in self.per_period_us().items())
        return f"{PREFIX}{self.periods} periods (µs): {parts}"


def parse_report(line: str) -> tuple[int, dict[str, float]] | None:
    """(periods, {section: µs per period}) of a report line, or None when the line is none."""
    at = line.find(PREFIX)
    if at < 0:
        return None
    head, sep, body = line[at + len(PREFIX):].partition(" periods (µs): ")
    costs = {}
    try:
        for item in body.split(", "):
            name, _, value = item.strip().rpartition(" ")
            costs[name] = float(value)
        return (int(head), costs) if sep and costs else None
    except ValueError:  # a line cut or mixed with another process's output
        return None
