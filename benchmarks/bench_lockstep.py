"""Lockstep real-time factor of tri-sil at --speed max with a ground station receiving telemetry,
where each period's wall time goes, and how long tri-sil takes to its first HEARTBEAT.

For every airframe: a ground station arms, takes off and hovers (the skew vehicle circles); the
factor is sim seconds over wall seconds across the hover. Both processes print at exit the wall
time of each section of their periods (mavlink_dialect/period_costs.py); the table shows them
side by side. RotorPy (benchmarks/bench_rotorpy.py) flies in the same run, so a slow day moves
both figures and the ratio stays meaningful.

DESIGN §9 budget: >= 50x; issue 13's targets: >= 25x and >= 30x RotorPy's factor; start to first
HEARTBEAT <= 1 s. Numbers only, never asserted.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import tempfile
import time

from airframes import available_airframes
from benchmarks import bench_rotorpy
from gcs_tools.flight import ensure_airborne
from gcs_tools.sil_session import SilSession
from mavlink_dialect import new_mav
from mavlink_dialect.period_costs import parse_report

SIM_SECTIONS = ("pace", "sensors", "encode", "send", "wait", "decode", "controls", "physics")
AP_SECTIONS = ("wait", "decode", "sim_input", "control", "answer", "services")


def measure(airframe: str = "tilt_tri_2dof", hover_sim_s: float = 16.0) -> dict[str, object]:
    """Real-time factor over the hover and both processes' per-period costs (µs) over the whole run."""
    with tempfile.TemporaryFile("w+") as log:
        with SilSession(speed="max", seed=0, airframe=airframe, log=log) as (sil, gs):
            ensure_airborne(gs, 2.0)  # holding, or circling for the vehicle that cannot hover
            t0, w0 = gs.t, time.monotonic()
            gs.wait_sim_time(hover_sim_s)  # a duration of vehicle time
            rtf = (gs.t - t0) / (time.monotonic() - w0)
        log.seek(0)
        costs = {}
        for line in log:
            parsed = parse_report(line)
            if parsed is not None:
                costs["sim" if line.startswith("tri-sim") else "autopilot"] = parsed[1]
    return {"rtf": rtf, "costs": costs}


def first_heartbeat_s(airframe: str, tries: int = 3) -> float:
    """Best of tries: wall seconds from starting tri-sil to the first HEARTBEAT on a ground-station port."""
    best = float("inf")
    for _ in range(tries):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", 0))
            s.settimeout(20.0)
            t0 = time.monotonic()
            proc = subprocess.Popen([sys.executable, "-m", "autopilot.sil", "--airframe", airframe, "--speed", "max",
                                     "--quiet", "--mavlink", f"udpout:127.0.0.1:{s.getsockname()[1]}",
                                     "--mavlink-port", "0"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            try:
                mav = new_mav(255, 190)
                while not any(m.get_type() == "HEARTBEAT" for m in mav.parse_buffer(s.recv(65536)) or []):
                    pass
                best = min(best, time.monotonic() - t0)
            finally:
                proc.send_signal(2)
                proc.wait(timeout=15)
    return best


def cost_table(rows: dict[str, dict[str, object]]) -> str:
    """Per-period µs of each section, one column per airframe, simulator then autopilot."""
    names = list(rows)
    out = [f"{'µs per 4 ms period':<24}" + "".join(f"{n:>16}" for n in names)]
    for side, sections in (("sim", SIM_SECTIONS), ("autopilot", AP_SECTIONS)):
        for sec in sections:
            vals = [rows[n]["costs"].get(side, {}).get(sec) for n in names]  # type: ignore[attr-defined]
            out.append(f"{side + ' ' + sec:<24}" + "".join(f"{v:>16.1f}" if v is not None else f"{'-':>16}"
                                                            for v in vals))
    return "\n".join(out)


def main() -> None:
    rows, peers = {}, {}
    for af in available_airframes():
        # RotorPy just before and just after each of our runs: this kind of machine changes speed by 2x
        # within minutes, so each ratio is taken against the peer measured around it
        before = bench_rotorpy.real_time_factor(5.0)
        rows[af] = measure(af)
        after = bench_rotorpy.real_time_factor(5.0)
        peers[af] = None if before is None or after is None else 0.5 * (before + after)
    for af, r in rows.items():
        rtf = float(r["rtf"])  # type: ignore[arg-type]
        peer = peers[af]
        vs = f", {rtf / peer:.1f}x RotorPy's {peer:.2f}x around it" if peer else ", RotorPy not installed"
        print(f"lockstep SIL at --speed max, GCS telemetry on, {af}: {rtf:.1f}x real time{vs}   "
              f"[budget: >= 50x (DESIGN), >= 25x and >= 30x RotorPy (issue 13)]")
    print(cost_table(rows))
    for af in available_airframes():
        print(f"tri-sil start to first HEARTBEAT, {af}: {first_heartbeat_s(af):.2f} s (best of 3)   [budget: <= 1 s]")


if __name__ == "__main__":
    main()
