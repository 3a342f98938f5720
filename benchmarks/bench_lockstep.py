"""Lockstep real-time factor of tri-sil at --speed max with a ground station receiving telemetry.

DESIGN §9 budget: >= 50x. The ground station arms, takes off and hovers; the factor is sim
seconds over wall seconds across the hover.
"""

from __future__ import annotations

import time

from gcs_tools.flight import ensure_airborne
from gcs_tools.sil_session import SilSession


def measure(hover_sim_s: float = 20.0) -> float:
    with SilSession(speed="max", seed=0) as (sil, gs):
        ensure_airborne(gs, 2.0)
        t0, w0 = gs.t, time.monotonic()
        gs.wait_sim_time(hover_sim_s)
        return (gs.t - t0) / (time.monotonic() - w0)


def main() -> None:
    rtf = measure()
    print(f"lockstep SIL at --speed max, GCS telemetry on: {rtf:.1f}x real time   [budget: >= 50x]")


if __name__ == "__main__":
    main()
