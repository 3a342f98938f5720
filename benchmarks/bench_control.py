"""Median and p99 time of one autopilot control step (9-input airframe), DESIGN §9: <= 50 µs.

A step here is what Autopilot.tick runs in flight minus the GCS I/O: estimator, navigator,
feedback linearization, NDOB, allocation and the output map, on a vehicle hovering tilted at
its setpoint (a consistent state: the NDOB sees no disturbance, the allocation is feasible).
A second figure times the allocator alone on an infeasible request (40 N up, more than three
arms give: the split prioritized solve of autopilot/allocation/decoupled_prioritized.py finds it
short and gives the optimum): the cost of a saturated step.
Then every airframe in flight (benchmarks/inprocess_flight.py: the simulator's vehicle and frames and
the whole Autopilot in one process, hovering at 3 m or on the circle): Autopilot.control itself, on the
airframe's own estimator and stages, and the estimator's input (the frames of a period, the EKF's
prediction and fusion), which the lockstep period also waits for.
The 9-input figure twice: with the collector as Python runs it (lockstep), and as the real-time loop runs it
(mavlink_dialect/realtime.py's GcOutOfTheLoop: frozen start-up, young collections between periods,
outside the timed step), which is what keeps the p99 down there.
"""

from __future__ import annotations

import statistics
import time

from airframes import available_airframes, load_airframe
from autopilot.allocation.reversible_mapping import ReversibleMappingAllocator
from autopilot.control.feedback_linearization import FeedbackLinearization
from autopilot.control.ndob import NonlinearDisturbanceObserver
from autopilot.estimation.ground_truth import GroundTruthEstimator
from autopilot.guidance.goals import AttitudeGoal, PositionGoal
from autopilot.guidance.navigator import Navigator
from autopilot.mathutil import euler_to_quat
from autopilot.output_map import OutputMap
from autopilot.types import ZERO_WRENCH, Wrench
from benchmarks.inprocess_flight import InProcessFlight
from mavlink_dialect.realtime import GcOutOfTheLoop


class _Msg:
    def __init__(self, **kw: object) -> None:
        self.__dict__.update(kw)


def measure(n: int = 20000, gc_between_periods: bool = False) -> dict[str, float]:
    af = load_airframe("tilt_tri_2dof")
    cfg = af.autopilot
    est = GroundTruthEstimator(af, cfg.estimator)
    nav = Navigator(cfg.guidance)
    ctl = FeedbackLinearization(af, cfg.controller)
    obs = NonlinearDisturbanceObserver(af, cfg.observer)
    alloc = ReversibleMappingAllocator(af, cfg.allocator)
    out = OutputMap(af)
    q = euler_to_quat(0.2, 0.1, 0.3)
    hsq = _Msg(attitude_quaternion=q, rollspeed=0.0, pitchspeed=0.0, yawspeed=0.0)
    lt = _Msg(x=1.0, y=1.0, z=-3.0, vx=0.0, vy=0.0, vz=0.0, on_ground=0)
    est.on_local_truth(lt)
    est.on_hil_state_quaternion(hsq)
    nav.reset(est.estimate(0.0))
    nav.set_position_goal(PositionGoal((1.0, 1.0, -3.0), None, None, None, None))
    nav.set_attitude_goal(AttitudeGoal((0.2, 0.1, 0.3)))
    applied = ZERO_WRENCH
    samples = []
    dt = 0.004
    guard = GcOutOfTheLoop() if gc_between_periods else None
    for k in range(n):
        t = k * dt
        t0 = time.perf_counter_ns()
        est.on_hil_state_quaternion(hsq)
        est.on_local_truth(lt)
        s = est.estimate(t)
        sp = nav.step(dt)
        d = obs.update(t, s, applied)
        u = ctl.update(t, s, sp, d)
        res = alloc.allocate(u, s)
        applied = res.achieved
        out.channels(res.setpoint)
        samples.append(time.perf_counter_ns() - t0)
        if guard is not None:
            guard.between_periods(1.0)  # the real-time loop's slack test passes where a period has time
    if guard is not None:
        guard.close()
    samples.sort()
    worst = []
    infeasible = Wrench(0.0, 0.0, -40.0, 0.0, 0.0, 0.0)  # 40 N up: more than three arms give
    for _ in range(n // 10):
        t0 = time.perf_counter_ns()
        alloc.allocate(infeasible)
        worst.append(time.perf_counter_ns() - t0)
    return {"median_us": statistics.median(samples) / 1e3, "p99_us": samples[int(0.99 * n)] / 1e3,
            "saturated_alloc_median_us": statistics.median(worst) / 1e3}


def in_flight(airframe: str, periods: int = 5000) -> dict[str, float]:
    """Autopilot.control and the estimator's input per period, hovering (or circling) at 3 m."""
    flight = InProcessFlight(airframe)
    flight.airborne()
    sim_input, control = [], []
    for _ in range(periods):
        a, b = flight.period()
        sim_input.append(a)
        control.append(b)
    sim_input.sort()
    control.sort()
    return {"control_median_us": statistics.median(control) / 1e3, "control_p99_us": control[int(0.99 * periods)] / 1e3,
            "input_median_us": statistics.median(sim_input) / 1e3, "input_p99_us": sim_input[int(0.99 * periods)] / 1e3,
            "estimator": flight.airframe.autopilot.estimator["name"]}


def main() -> None:
    r = measure()
    print(f"control step (estimator+guidance+FL+NDOB+allocation+output, 9 inputs): "
          f"median {r['median_us']:.1f} us, p99 {r['p99_us']:.1f} us   [budget: median <= 50 us, p99 <= 80 us]")
    g = measure(gc_between_periods=True)
    print(f"  the same, collector between periods (the real-time loop): "
          f"median {g['median_us']:.1f} us, p99 {g['p99_us']:.1f} us")
    print(f"allocation alone on an infeasible wrench (40 N up: the prioritized optimum): "
          f"median {r['saturated_alloc_median_us']:.1f} us")
    for name in available_airframes():
        f = in_flight(name)
        print(f"in flight, {name} on its {f['estimator']}: Autopilot.control median {f['control_median_us']:.1f} us, "
              f"p99 {f['control_p99_us']:.1f} us; the estimator's input (a period's frames) median "
              f"{f['input_median_us']:.1f} us, p99 {f['input_p99_us']:.1f} us")


if __name__ == "__main__":
    main()
