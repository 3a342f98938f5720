"""make bench: every benchmark, numbers printed (never asserted)."""

from benchmarks import bench_control, bench_lockstep


def main() -> None:
    bench_control.main()
    try:
        from benchmarks import bench_physics
    except ImportError:
        print("physics benchmark missing")
    else:
        bench_physics.main()
    bench_lockstep.main()


if __name__ == "__main__":
    main()
