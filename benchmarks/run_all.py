"""make bench: every benchmark, numbers printed (never asserted), each with its budget.

    python -m benchmarks.run_all                     # everything; the real-time run lasts 10 minutes
    python -m benchmarks.run_all --realtime-s 60     # a shorter real-time run
"""

import argparse

from benchmarks import (
    bench_allocation,
    bench_control,
    bench_estimator,
    bench_lockstep,
    bench_physics,
    bench_realtime,
    bench_transport,
)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--realtime-s", type=float, default=600.0, help="length of the real-time run (DESIGN: 10 min)")
    args = p.parse_args()
    bench_control.main()
    bench_estimator.main()  # EST_TYPE 2: what the EKF adds to the control step
    bench_allocation.main()  # against scipy's optimiser on the same wrenches
    bench_physics.main()
    bench_lockstep.main()  # every airframe, the per-period cost table, RotorPy in the same run, start-up
    bench_transport.main()  # the zenoh bus: sim link per period, latency per frame, vehicles in real time
    bench_realtime.main(["--seconds", str(args.realtime_s)])


if __name__ == "__main__":
    main()
