"""Figures of a flight: position and attitude against their setpoints."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from gcs_tools.recorder import FlightRecord  # noqa: E402


def plot_tracking(rec: FlightRecord, path: Path, title: str) -> None:
    fig, axes = plt.subplots(2, 3, figsize=(14, 7), sharex=True)
    names_p = ["north x (m)", "east y (m)", "down z (m)"]
    names_a = ["roll (rad)", "pitch (rad)", "yaw (rad)"]
    for i in range(3):
        ax = axes[0][i]
        ax.plot(rec.t_pos, [p[i] for p in rec.pos], label="vehicle")
        if rec.t_sp:
            ax.step(rec.t_sp, [p[i] for p in rec.sp_pos], where="post", ls="--", label="setpoint")
        ax.set_ylabel(names_p[i])
        ax.grid(alpha=0.3)
        ax = axes[1][i]
        ax.plot(rec.t_att, [a[i] for a in rec.att], label="vehicle")
        if rec.t_sp:
            ax.step(rec.t_sp, [a[i] for a in rec.sp_att], where="post", ls="--", label="setpoint")
        ax.set_ylabel(names_a[i])
        ax.set_xlabel("vehicle time (s)")
        ax.grid(alpha=0.3)
    axes[0][0].legend(loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
