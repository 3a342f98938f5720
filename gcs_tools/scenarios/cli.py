"""`tri-gcs scenario run NAME|--all` and `tri-gcs plot TLOG`."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from tqdm import tqdm

from gcs_tools.scenarios import figures
from gcs_tools.scenarios.catalog import CATALOG
from gcs_tools.scenarios.result import PAPER_ESTIMATOR
from gcs_tools.tlog import read_tlog


def add_parsers(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    sc = sub.add_parser("scenario", help="the papers' experiments through the SIL stack")
    scs = sc.add_subparsers(dest="scenario_cmd", required=True)
    run = scs.add_parser("run", help="fly one experiment (or --all) and write tlog, metrics.json and figures")
    run.add_argument("name", nargs="?", choices=sorted(CATALOG), help="experiment")
    run.add_argument("--all", action="store_true", help="every experiment, with a progress bar")
    run.add_argument("--out", default="runs", help="output folder (one sub-folder per run)")
    run.add_argument("--speed", default="4", help="lockstep speed factor (1, N or max)")
    run.add_argument("--seed", type=int, default=0)
    run.add_argument("--estimator", default=PAPER_ESTIMATOR,
                     help="the autopilot's estimator (default ground_truth: the papers' claims are for full-state "
                          "feedback; ekf reruns them on the simulated sensors)")
    scs.add_parser("list", help="list the experiments")
    p = sub.add_parser("plot", help="redraw a run's figures from its tlog (metrics.json beside it gives the reference)")
    p.add_argument("tlog")
    p.add_argument("--out", default=None, help="folder for the PNGs (default: beside the tlog)")


SUMMARY_KEYS = {  # what one line says of a run, by the metrics it has
    "rms_pos_err_m": ("rms_pos", "m"), "rms_att_err_rad": ("rms_att", "rad"),
    "max_pos_err_disturbance_m": ("max_pos_dist", "m"), "rms_integrated_err_m": ("rms_E", "m"),
    "settling_time_s": ("settling", "s"), "max_motor_rpm": ("max_rpm", ""), "max_abs_tilt_deg": ("max_tilt", "deg"),
    "eps_max": ("eps_max", ""), "stability_margin": ("b(P,K)", ""),
    "h_max_after_5s_m": ("h_max_5s", "m"), "e_abs_last10s_rad": ("e_last10s", "rad"),
    "max_abs_torque_Nm": ("max_torque", "N m"), "max_tilt_deviation_rad": ("tilt_dev", "rad"),
    "saturated_fraction": ("sat", ""),
}


def summary_line(name: str, m: dict) -> str:
    def f(v: object) -> str:
        return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.4g}"

    parts = [f"{label} {f(m[k])}{(' ' + unit) if unit else ''}" for k, (label, unit) in SUMMARY_KEYS.items() if k in m]
    return f"{name:13s} " + "  ".join(parts) + f"  wall {m.get('wall_seconds', 0):.0f} s"


def run_cmd(args: argparse.Namespace) -> int:
    if args.scenario_cmd == "list":
        for name, e in CATALOG.items():
            print(f"{name:13s} [{e.airframe}] {e.title}")
        return 0
    if not args.all and not args.name:
        print("tri-gcs scenario run: name an experiment or pass --all")
        return 2
    names = sorted(CATALOG) if args.all else [args.name]
    lines = []
    bar = tqdm(names, unit="run", disable=not args.all)
    for name in bar:
        bar.set_description(name)
        res = CATALOG[name].run(Path(args.out) / name, args.speed, args.seed, args.estimator)
        lines.append(summary_line(name, res.metrics))
        tqdm.write(lines[-1])
    print(f"outputs in {Path(args.out).resolve()}")
    return 0


def plot_cmd(args: argparse.Namespace) -> int:
    tlog = Path(args.tlog)
    out = Path(args.out) if args.out else tlog.parent
    meta_path = tlog.parent / "metrics.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    entry = CATALOG.get(meta.get("scenario", ""))
    if entry is not None:
        paths = entry.redraw(tlog, out, meta)
    else:  # a tlog of any flight: the generic figures, no reference
        paths = figures.draw_all(read_tlog(tlog), out, tlog.name, 0.0, None, None)
    for p in paths:
        print(p)
    return 0
