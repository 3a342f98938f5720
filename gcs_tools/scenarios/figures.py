"""Figures of a run in the paper's style, drawn from its tlog (so `tri-gcs plot` can redraw them)."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from gcs_tools.scenarios.references import Reference  # noqa: E402

Samples = dict[str, list[tuple[float, Any]]]


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _shade(ax: Any, window: tuple[float, float] | None) -> None:
    if window:
        ax.axvspan(window[0], window[1], color="orange", alpha=0.12, lw=0)


def draw_all(samples: Samples, out: Path, title: str, t0: float,
             ref: Callable[[float], Reference] | None, window: tuple[float, float] | None,
             duration_s: float = float("inf")) -> list[Path]:
    """Every figure of a run; the reference is drawn over [0, duration_s] of scenario time."""
    pos = [(t - t0, (m.x, m.y, m.z)) for t, m in samples.get("LOCAL_POSITION_NED", [])]
    att = [(t - t0, (m.roll, m.pitch, m.yaw)) for t, m in samples.get("ATTITUDE", [])]
    act = [(t - t0, m) for t, m in samples.get("TRI_ACTUATOR_STATE", [])]
    paths = [tracking(pos, att, ref, window, out / "tracking.png", title, duration_s)]
    paths.append(trajectory_3d(pos, ref, out / "trajectory_3d.png", title, duration_s))
    if ref is not None:
        paths.append(integrated_error(pos, ref, window, out / "integrated_error.png", title, duration_s))
    if act:
        paths.append(actuators(act, window, out / "actuators.png", title))
    return paths


def tracking(pos: list, att: list, ref: Callable[[float], Reference] | None, window: tuple[float, float] | None,
             path: Path, title: str, ref_end: float) -> Path:
    fig, axes = plt.subplots(2, 3, figsize=(14, 7), sharex=True)
    labels = [["x (m, north)", "y (m, east)", "z (m, down)"], ["roll (rad)", "pitch (rad)", "yaw (rad)"]]
    for row, data in enumerate((pos, att)):
        ts = [t for t, _ in data]
        for i in range(3):
            ax = axes[row][i]
            _shade(ax, window)
            ax.plot(ts, [v[i] for _, v in data], label="vehicle", lw=1.2)
            if ref is not None:
                rt = [t for t in ts if 0 <= t <= ref_end]
                rv = [(ref(t).pos if row == 0 else ref(t).euler)[i] for t in rt]
                ax.plot(rt, rv, "--", label="reference", lw=1.0)
            ax.set_ylabel(labels[row][i])
            ax.grid(alpha=0.3)
            if row == 1:
                ax.set_xlabel("scenario time (s)")
    axes[0][0].legend(loc="best")
    fig.suptitle(title + " (shaded: disturbance window)" if window else title)
    return _save(fig, path)


def trajectory_3d(pos: list, ref: Callable[[float], Reference] | None, path: Path, title: str,
                  ref_end: float) -> Path:
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    flown = [p for t, p in pos if 0 <= t <= ref_end]
    ax.plot([p[0] for p in flown], [p[1] for p in flown], [-p[2] for p in flown], label="vehicle", lw=1.2)
    if ref is not None:
        ts = [t for t, _ in pos if 0 <= t <= ref_end]
        rp = [ref(t).pos for t in ts]
        ax.plot([p[0] for p in rp], [p[1] for p in rp], [-p[2] for p in rp], "--", label="reference")
    ax.set_xlabel("x north (m)")
    ax.set_ylabel("y east (m)")
    ax.set_zlabel("height (m)")
    ax.legend()
    ax.set_title(title, fontsize=9)
    return _save(fig, path)


def integrated_error(pos: list, ref: Callable[[float], Reference], window: tuple[float, float] | None,
                     path: Path, title: str, ref_end: float) -> Path:
    fig, ax = plt.subplots(figsize=(9, 4))
    _shade(ax, window)
    flown = [(t, p) for t, p in pos if 0 <= t <= ref_end]
    ts = [t for t, _ in flown]
    e = [math.sqrt(sum((a - b) ** 2 for a, b in zip(p, ref(t).pos, strict=True))) for t, p in flown]
    ax.plot(ts, e)
    ax.set_yscale("log")
    ax.set_xlabel("scenario time (s)")
    ax.set_ylabel("E = sqrt(ex^2 + ey^2 + ez^2) (m)")
    ax.grid(alpha=0.3, which="both")
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def actuators(act: list, window: tuple[float, float] | None, path: Path, title: str) -> Path:
    fig, axes = plt.subplots(3, 3, figsize=(14, 8), sharex=True)
    ts = [t for t, _ in act]
    rows = [("thrust", "thrust_cmd", "arm thrust (N)", (0.0, 10.0)),
            ("tilt_a", "tilt_a_cmd", "alpha (rad)", (-math.pi / 2, math.pi / 2)),
            ("tilt_b", "tilt_b_cmd", "beta (rad)", (-math.pi / 2, math.pi / 2))]
    for r, (meas, cmd, label, limits) in enumerate(rows):
        for arm in range(3):
            ax = axes[r][arm]
            _shade(ax, window)
            ax.plot(ts, [getattr(m, cmd)[arm] for _, m in act], label="commanded", lw=1.0)
            ax.plot(ts, [getattr(m, meas)[arm] for _, m in act], label="measured", lw=1.0)
            for lim in limits:
                ax.axhline(lim, color="red", lw=0.8, ls=":")
            ax.set_ylabel(f"arm {arm + 1} {label}")
            ax.grid(alpha=0.3)
    for ax in axes[2]:
        ax.set_xlabel("scenario time (s)")
    axes[0][0].legend(loc="best")
    fig.suptitle(title + ": actuators, commanded vs measured (red: limits)")
    return _save(fig, path)
