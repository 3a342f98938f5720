"""Every scenario `tri-gcs scenario run` knows, one entry per paper experiment, on any airframe.

An entry is its title, the airframe it flies, how to fly it (start tri-sil, act as a ground station,
write flight.tlog, metrics.json and figures into a folder) and how to redraw its figures from a tlog.
Paper 000's five share one runner (runner.py); papers 001 and 002 have a module each.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gcs_tools.scenarios import p001_hover, p002_circle
from gcs_tools.scenarios.definitions import DISTURBANCE_WINDOW_S, SCENARIOS
from gcs_tools.scenarios.result import RunResult

Run = Callable[[Path, str, int, str], RunResult]  # out, speed, seed, estimator
Redraw = Callable[[Path, Path, dict[str, Any]], list[Path]]  # (tlog, out folder, metrics) -> figures


@dataclass(frozen=True)
class Entry:
    name: str
    title: str
    airframe: str
    run: Run
    redraw: Redraw


def _paper000(name: str) -> Entry:
    sc = SCENARIOS[name]

    def run(out: Path, speed: str, seed: int, estimator: str) -> RunResult:
        from gcs_tools.scenarios.runner import fly

        return fly(sc, out, speed=speed, seed=seed, estimator=estimator)

    def redraw(tlog: Path, out: Path, meta: dict[str, Any]) -> list[Path]:
        from gcs_tools.scenarios import figures
        from gcs_tools.tlog import read_tlog

        window = DISTURBANCE_WINDOW_S if sc.disturbance else None
        return figures.draw_all(read_tlog(tlog), out, sc.title, float(meta["t0_sim_s"]), sc.reference, window,
                                sc.duration_s)

    return Entry(name, sc.title, "tilt_tri_2dof", run, redraw)


def _p001_redraw(tlog: Path, out: Path, meta: dict[str, Any]) -> list[Path]:
    from gcs_tools.scenarios import p001_figures
    from gcs_tools.tlog import read_tlog

    return p001_figures.draw_all(read_tlog(tlog), out, float(meta["t0_sim_s"]))


def _p002_redraw(tlog: Path, out: Path, meta: dict[str, Any]) -> list[Path]:
    from gcs_tools.scenarios import p002_figures
    from gcs_tools.tlog import read_tlog

    return p002_figures.draw_all(read_tlog(tlog), out, float(meta["t0_sim_s"]))


CATALOG: dict[str, Entry] = {e.name: e for e in [
    *(_paper000(n) for n in SCENARIOS),
    Entry("p001-hover", p001_hover.TITLE, p001_hover.AIRFRAME,
          lambda out, speed, seed, est: p001_hover.fly(out, speed, seed, est), _p001_redraw),
    Entry("p002-circle", p002_circle.TITLE, p002_circle.AIRFRAME,
          lambda out, speed, seed, est: p002_circle.fly(out, speed, seed, est), _p002_redraw),
]}
