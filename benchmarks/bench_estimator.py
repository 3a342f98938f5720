"""Cost of the ``ekf`` estimator per control period (what Autopilot.tick pays when EST_TYPE is 2):
HIL_SENSOR (predict, and the one measurement group fused that period, if any), HIL_GPS when one
arrives, and estimate() (the output lag). Fed by the simulator's realistic sensors on a vehicle at
rest, after alignment and GPS settling (every source fuses; the zero-velocity update too), with
message objects as the autopilot gets them from its parser.
"""

from __future__ import annotations

import statistics
import time

import autopilot.stages  # noqa: F401  (fills the registries)
from airframes import load_airframe
from autopilot.estimation.ekf import EkfEstimator
from simulator import messages
from simulator.torque_vehicle import build_vehicle

PERIOD_US = 4000


def measure(seconds: float = 40.0, skip_s: float = 6.0) -> dict[str, float]:
    af = load_airframe("tilt_tri_2dof")
    v = build_vehicle(af, seed=1)
    ekf = EkfEstimator(af, {"name": "ekf"})
    samples = []
    for k in range(round(seconds * 1e6 / PERIOD_US)):
        t_us = k * PERIOD_US
        v.time_s = t_us * 1e-6
        r = v.snapshot()
        imu, fix = v.sensors.sample(t_us, r.q, r.gyro_frd, r.specific_force_frd, r.p_ned, r.v_ned)
        truth = messages.local_truth(t_us, r)
        gps = messages.hil_gps(t_us, fix) if fix is not None else None
        sensor = messages.hil_sensor(t_us, imu)
        t0 = time.perf_counter_ns()
        ekf.on_local_truth(truth)
        if gps is not None:
            ekf.on_hil_gps(gps)
        ekf.on_hil_sensor(sensor)
        ekf.estimate(t_us * 1e-6)
        dt = time.perf_counter_ns() - t0
        if t_us * 1e-6 >= skip_s:
            samples.append(dt)
        v.step(1e-3)  # the vehicle rests on its gear: four physics steps are not needed to stay put
    assert ekf.healthy, "the benchmark's EKF did not become healthy"  # a broken setup, not a timing
    samples.sort()
    n = len(samples)
    return {"median_us": statistics.median(samples) / 1e3, "p99_us": samples[int(0.99 * n)] / 1e3,
            "mean_us": statistics.fmean(samples) / 1e3}


def main() -> None:
    r = measure()
    print(f"ekf estimator per control period (HIL_SENSOR + HIL_GPS + estimate): median {r['median_us']:.1f} us, "
          f"p99 {r['p99_us']:.1f} us, mean {r['mean_us']:.1f} us   [part of the control step's 50 us]")


if __name__ == "__main__":
    main()
