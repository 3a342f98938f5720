"""Soak: an hour of simulated flight at --speed max, memory and lockstep watched (issue 9).

A vehicle that can hover flies a mission loop (take-off, a tilted square where the airframe holds
attitude independently, home, land; the mission restarted from item 0 after each landing); a
vehicle that cannot hover takes off into its circle and circles for the hour, then lands. Printed:
the RSS of the autopilot and the simulator every 5 simulated minutes (the curve), its growth over
the last 50 minutes, the landing point's distance from home per loop (drift), and the lockstep
counters of both processes' exit summaries (deadline misses, stale frames, sim-link waits).

    .venv/bin/python -m benchmarks.soak [--airframe NAME ...] [--sim-minutes 60]     (make soak)

Numbers are printed, never asserted; the README quotes them.
"""

from __future__ import annotations

import argparse
import math
import re
import tempfile
import time
from pathlib import Path

from airframes import available_airframes, load_airframe
from gcs_tools import mission_client
from gcs_tools.flight import ensure_airborne, land
from gcs_tools.mission_file import PlanItem, load_mission
from gcs_tools.sil_session import SilSession

SAMPLE_EVERY_S = 300.0


def loop_mission(tilted: bool, folder: Path) -> list[PlanItem]:
    """One loop, in the mission-file format users write (NED metres from home, degrees)."""
    roll = ["  - attitude: [8, 0]\n"] if tilted else []
    text = ("items:\n  - takeoff: 3\n  - speed: 1.5\n  - waypoint: [3, 0, -3]\n" + "".join(roll)
            + "  - waypoint: [3, 3, -3]\n  - waypoint: [0, 3, -3]\n" + ("  - attitude: [0, 0]\n" if tilted else "")
            + "  - waypoint: [0, 0, -3]\n  - land: [0, 0]\n")
    path = folder / "loop.yaml"
    path.write_text(text)
    return load_mission(path)


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return math.nan


def children(pid: int) -> dict[str, int]:
    """tri-sil's two processes, by role."""
    out = {}
    for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split():
        cmd = Path(f"/proc/{c}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        out["simulator" if "simulator.main" in cmd else "autopilot"] = int(c)
    return out


def soak(airframe: str, sim_s: float) -> None:
    af = load_airframe(airframe)
    print(f"\n== {airframe}: {sim_s / 60:.0f} simulated minutes at --speed max")
    with tempfile.TemporaryDirectory() as tmp:
        log_path = Path(tmp) / "sil.log"
        with log_path.open("w") as log, SilSession(speed="max", seed=11, airframe=airframe, log=log,
                                                    extra_args=["--params-file", f"{tmp}/p.yaml"]) as (sil, gs):
            gs.wait_heartbeat()
            gs.wait_until(lambda: "LOCAL_POSITION_NED" in gs.latest, 10.0, "telemetry")
            assert sil.proc is not None
            procs = children(sil.proc.pid)
            curve: list[tuple[float, float, float]] = []
            drift: list[float] = []
            w0 = time.monotonic()

            def sample(force: bool = False) -> None:
                if force or not curve or gs.t - curve[-1][0] >= SAMPLE_EVERY_S:
                    curve.append((gs.t, rss_mb(procs["autopilot"]), rss_mb(procs["simulator"])))

            if af.capabilities.hover:
                mission_client.upload(gs, loop_mission(af.capabilities.independent_attitude, Path(tmp)))
                while gs.t < sim_s:
                    gs.conn.mav.mission_set_current_send(1, 1, 0)
                    gs.wait_sim_time(0.5, sample)
                    mission_client.fly(gs, 300.0, lambda s: None)
                    drift.append(math.hypot(*gs.position()[:2]))
                    sample()
            else:
                ensure_airborne(gs, 3.0)
                gs.wait_until(lambda: gs.t >= sim_s, sim_s * 10, "the soak's end", sample)
                land(gs, 300.0)
            sample(force=True)
            wall = time.monotonic() - w0
            sim_done = gs.t
        summary = log_path.read_text()
    print(f"   {sim_done:.0f} sim s in {wall:.0f} wall s ({sim_done / wall:.1f}x real time)")
    print("   sim min   autopilot RSS MB   simulator RSS MB")
    for t, a, s in curve:
        print(f"   {t / 60:7.1f}   {a:16.1f}   {s:16.1f}")
    late = [c for c in curve if c[0] >= 600.0]
    if len(late) >= 2:
        print(f"   growth from minute 10 to the end: autopilot {late[-1][1] - late[0][1]:+.1f} MB, "
              f"simulator {late[-1][2] - late[0][2]:+.1f} MB")
    if drift:
        print(f"   {len(drift)} mission loops; landing point from home: max {max(drift):.3f} m, "
              f"first {drift[0]:.3f} m, last {drift[-1]:.3f} m")
    for pattern in (r"deadline misses \d+", r"stale actuator frames \d+", r"longest wait for the simulator [\d.]+ ms",
                    r"bad sim frames", r"gcs rx \d+ frames \(\d+ bad\)"):
        found = re.findall(rf"[^,]*{pattern}[^,]*", summary)
        if found:
            print(f"   {found[-1].strip()}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--airframe", nargs="*", default=available_airframes())
    p.add_argument("--sim-minutes", type=float, default=60.0)
    args = p.parse_args()
    for name in args.airframe:
        soak(name, args.sim_minutes * 60.0)


if __name__ == "__main__":
    main()
