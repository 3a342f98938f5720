"""make bench: every benchmark, numbers printed (never asserted)."""

from benchmarks import bench_control, bench_estimator, bench_lockstep, bench_transport


def main() -> None:
    bench_control.main()
    bench_estimator.main()  # EST_TYPE 2: what the EKF adds to the control step
    try:
        from benchmarks import bench_physics
    except ImportError:
        print("physics benchmark missing")
    else:
        bench_physics.main()
    bench_lockstep.main()
    bench_transport.main()  # the zenoh bus: sim link per period, latency per frame, vehicles in real time


if __name__ == "__main__":
    main()
