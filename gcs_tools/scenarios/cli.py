"""`tri-gcs scenario run NAME|--all` and `tri-gcs plot TLOG`."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from tqdm import tqdm

from gcs_tools.scenarios import figures
from gcs_tools.scenarios.definitions import DISTURBANCE_WINDOW_S, SCENARIOS
from gcs_tools.scenarios.runner import fly
from gcs_tools.tlog import read_tlog


def add_parsers(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    sc = sub.add_parser("scenario", help="paper 000's experiments through the SIL stack")
    scs = sc.add_subparsers(dest="scenario_cmd", required=True)
    run = scs.add_parser("run", help="fly one experiment (or --all) and write tlog, metrics.json and figures")
    run.add_argument("name", nargs="?", choices=sorted(SCENARIOS), help="experiment")
    run.add_argument("--all", action="store_true", help="every experiment, with a progress bar")
    run.add_argument("--out", default="runs", help="output folder (one sub-folder per run)")
    run.add_argument("--speed", default="4", help="lockstep speed factor (1, N or max)")
    run.add_argument("--seed", type=int, default=0)
    scs.add_parser("list", help="list the experiments")
    p = sub.add_parser("plot", help="redraw a run's figures from its tlog (metrics.json beside it gives the reference)")
    p.add_argument("tlog")
    p.add_argument("--out", default=None, help="folder for the PNGs (default: beside the tlog)")


def summary_line(name: str, m: dict) -> str:
    def f(k: str) -> str:
        v = m.get(k)
        return "   n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.4f}"

    return (f"{name:13s} rms_pos {f('rms_pos_err_m')} m  rms_att {f('rms_att_err_rad')} rad  "
            f"max_pos_dist {f('max_pos_err_disturbance_m')} m  rms_E {f('rms_integrated_err_m')} m  "
            f"sat {f('saturated_fraction')}  wall {m.get('wall_seconds', 0):.0f} s")


def run_cmd(args: argparse.Namespace) -> int:
    if args.scenario_cmd == "list":
        for name, s in SCENARIOS.items():
            print(f"{name:13s} {s.title}")
        return 0
    if not args.all and not args.name:
        print("tri-gcs scenario run: name an experiment or pass --all")
        return 2
    names = sorted(SCENARIOS) if args.all else [args.name]
    lines = []
    bar = tqdm(names, unit="run", disable=not args.all)
    for name in bar:
        bar.set_description(name)
        res = fly(SCENARIOS[name], Path(args.out) / name, speed=args.speed, seed=args.seed)
        lines.append(summary_line(name, res.metrics))
        tqdm.write(lines[-1])
    if not args.all:
        print(lines[0])
    print(f"outputs in {Path(args.out).resolve()}")
    return 0


def plot_cmd(args: argparse.Namespace) -> int:
    tlog = Path(args.tlog)
    out = Path(args.out) if args.out else tlog.parent
    meta_path = tlog.parent / "metrics.json"
    ref, t0, window, title, duration = None, 0.0, None, tlog.name, float("inf")
    if meta_path.exists():
        meta = json.loads(meta_path.read_text())
        sc = SCENARIOS.get(meta.get("scenario", ""))
        if sc is not None:
            ref, t0, title, duration = sc.reference, float(meta["t0_sim_s"]), sc.title, sc.duration_s
            window = DISTURBANCE_WINDOW_S if sc.disturbance else None
    paths = figures.draw_all(read_tlog(tlog), out, title, t0, ref, window, duration)
    for p in paths:
        print(p)
    return 0
