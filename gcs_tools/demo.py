"""make demo: start tri-sim + tri-autopilot in lockstep, fly the over-actuated tri-rotor, report.

Take off; translate 2 m while holding a 0.3 rad roll; hold position while sweeping yaw and
pitch; land. Prints tracking errors and the real-time factor; writes demo_output/demo.png
and the ground-station tlog demo_output/demo.tlog.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from gcs_tools.client import GcsError
from gcs_tools.flight import ensure_airborne, errors, goto, land
from gcs_tools.plots import plot_tracking
from gcs_tools.recorder import FlightRecord
from gcs_tools.sil_session import SilSession


def fly(speed: str, out: Path) -> int:
    out.mkdir(parents=True, exist_ok=True)
    rec = FlightRecord()
    log = open(out / "sil.log", "w")  # noqa: SIM115
    wall0 = time.monotonic()
    with SilSession(speed=speed, seed=1, tlog=out / "demo.tlog", log=log) as (sil, gs):
        gs.listeners.append(rec.on_message)
        print(f"demo: tri-sil started (lockstep, speed {speed}); waiting for the vehicle ...", flush=True)
        ensure_airborne(gs, 3.0)
        t_start = gs.t
        print(f"demo: t={gs.t:6.2f} s  took off to 3 m", flush=True)
        results = []

        def step(name: str, pos: tuple[float, float, float], att: tuple[float, float, float]) -> None:
            rec.note_setpoint(gs.t, pos, att)
            e_pos, e_att = goto(gs, pos, att)
            results.append((name, e_pos, e_att))
            print(f"demo: t={gs.t:6.2f} s  {name}: settled, position error {100 * e_pos:.1f} cm, "
                  f"attitude error {e_att:.4f} rad", flush=True)

        step("roll 0.3 rad at (0, 0, -3)", (0.0, 0.0, -3.0), (0.3, 0.0, 0.0))
        step("translate 2 m east holding roll 0.3", (0.0, 2.0, -3.0), (0.3, 0.0, 0.0))
        pos = (0.0, 2.0, -3.0)
        sweep_s = 20.0
        t0 = gs.t
        worst = [0.0, 0.0]

        def sweep(t: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
            u = t - t0
            return pos, (0.0, 0.25 * math.sin(2 * math.pi * u / 10.0), 0.8 * math.sin(2 * math.pi * u / 20.0))

        stream = gs.offboard_stream(sweep)

        def each() -> None:
            stream()
            if gs.t - t0 > 0.05 and len(rec.t_sp) % 1 == 0:
                p, a = sweep(gs.t)
                rec.note_setpoint(gs.t, p, a)
            e_pos, _ = errors(gs, pos, None)
            worst[0] = max(worst[0], e_pos)

        gs.wait_sim_time(sweep_s, each)
        print(f"demo: t={gs.t:6.2f} s  yaw +-0.8 rad / pitch +-0.25 rad sweep at a fixed point: "
              f"largest position excursion {100 * worst[0]:.1f} cm", flush=True)
        rec.note_setpoint(gs.t, pos, (0.0, 0.0, 0.0))
        step("level again", pos, (0.0, 0.0, 0.0))
        land(gs)
        print(f"demo: t={gs.t:6.2f} s  landed and disarmed", flush=True)
        sim_s = gs.t
        flight_s = gs.t - t_start
    wall_s = time.monotonic() - wall0
    log.close()
    stats = rec.tracking_stats()
    plot_tracking(rec, out / "demo.png", "tilt_tri_2dof demo: position and attitude vs setpoints")
    print("\n=== demo summary ===")
    for name, e_pos, e_att in results:
        print(f"  {name:42s} settled error {100 * e_pos:5.1f} cm  {e_att:.4f} rad")
    print(f"  tracking vs the smoothed reference (whole flight): RMS {100 * stats['rms_pos_err_m']:.2f} cm, "
          f"max {100 * stats['max_pos_err_m']:.2f} cm; attitude RMS {stats['rms_att_err_rad']:.4f} rad, "
          f"max {stats['max_att_err_rad']:.4f} rad")
    print(f"  allocation saturated in {100 * stats['saturated_fraction']:.1f} % of samples")
    print(f"  flight {flight_s:.1f} s of sim time ({sim_s:.1f} s since boot) in {wall_s:.1f} s wall: "
          f"real-time factor {sim_s / wall_s:.1f}x")
    print(f"  figure: {out / 'demo.png'}   tlog: {out / 'demo.tlog'}   processes: {out / 'sil.log'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="demo", description=__doc__)
    p.add_argument("--speed", default="4", help="lockstep speed factor (1, N or max)")
    p.add_argument("--out", default="demo_output")
    args = p.parse_args(argv)
    try:
        return fly(args.speed, Path(args.out))
    except GcsError as e:
        print(f"demo failed: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
