"""The free-running real-time mode (tri-sil --realtime): wake-up jitter and missed deadlines of the
autopilot's 250 Hz loop over a hover with a ground station receiving telemetry.

    python -m benchmarks.bench_realtime                  # 10 minutes, as DESIGN §9 states the budget
    python -m benchmarks.bench_realtime --seconds 60 --rt-priority 20

Jitter is how late each period starts against its absolute deadline (mavlink_dialect/realtime.py:
sleep, then poll the last 0.4 ms; the GC out of the loop); a period that overruns its deadline is
missed. Budget: p99 <= 200 µs and no missed deadline in 10 min. Numbers only, never asserted.
"""

from __future__ import annotations

import argparse
import re
import tempfile
import time

from gcs_tools.flight import ensure_airborne
from gcs_tools.sil_session import SilSession

JITTER = re.compile(r"jitter p50 (\d+) us, p99 (\d+) us, max (\d+) us, missed deadlines (\d+) of (\d+)")
SIM_MISSES = re.compile(r"tri-sim: sim time .* deadline misses (\d+), periods on held controls (\d+)")
PRIORITY = re.compile(r"tri-autopilot: real-time loop at (.*)")


def measure(seconds: float = 600.0, airframe: str = "tilt_tri_2dof", rt_priority: int | None = None) -> dict[str, str]:
    extra = ["--realtime"] + ([] if rt_priority is None else ["--rt-priority", str(rt_priority)])
    with tempfile.TemporaryFile("w+") as log:
        with SilSession(speed="1", seed=0, airframe=airframe, log=log, extra_args=extra) as (sil, gs):
            ensure_airborne(gs, 2.0)
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                gs.wait_sim_time(1.0)  # a duration of vehicle time
        log.seek(0)
        text = log.read()
    out: dict[str, str] = {}
    if m := JITTER.search(text):
        out.update(zip(("p50_us", "p99_us", "max_us", "missed", "periods"), m.groups(), strict=True))
    if m := SIM_MISSES.search(text):
        out["sim_missed"], out["sim_held"] = m.groups()
    if m := PRIORITY.search(text):
        out["priority"] = m.group(1)
    return out


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--seconds", type=float, default=600.0)
    p.add_argument("--rt-priority", type=int, default=None)
    args = p.parse_args(argv)
    r = measure(args.seconds, rt_priority=args.rt_priority)
    if "p99_us" not in r:
        print(f"real-time mode: no jitter summary from the autopilot ({r})")
        return
    priority = r.get("priority", "normal priority")
    print(f"real-time mode, {args.seconds:.0f} s hovering with telemetry ({priority}): "
          f"autopilot jitter p50 {r['p50_us']} us, p99 {r['p99_us']} us, max {r['max_us']} us, "
          f"missed deadlines {r['missed']} of {r['periods']}; simulator missed {r.get('sim_missed', '?')}, "
          f"periods on held controls {r.get('sim_held', '?')}   [budget: p99 <= 200 us, none missed]")


if __name__ == "__main__":
    main()
