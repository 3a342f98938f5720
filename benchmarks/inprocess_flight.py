"""One airframe flown in one process, for timing the autopilot's own stages on a real flight state: the
simulator's vehicle and the frames its lockstep loop sends (simulator/lockstep.py, handed over as
message objects instead of bytes), the autopilot's Autopilot with no ground station, and the two steps
of a lockstep period in between: ``on_sim_message`` for each frame (the estimator's input: the EKF's
prediction and fusion) and ``control`` (estimate, navigator, NDOB, controller, allocation, outputs),
then ``serve`` (commander, missions, health; telemetry to no one). No sockets and no codec: what is
timed is the autopilot's arithmetic alone.

Take-off and hold as a ground station would ask (arm, take off to 3 m); an airframe that cannot hover
climbs into its circle motion (paper 002), as its commander does with any take-off.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from airframes import load_airframe
from autopilot.app import Autopilot
from autopilot.gcs.link import GcsLink
from simulator.lockstep import SimLoop
from simulator.torque_vehicle import build_vehicle


class _Objects:
    """The sim link's place in SimLoop: its frames stay message objects (nothing is encoded)."""

    costs: Any = None

    @staticmethod
    def pack_fields(cls: Any, *args: Any) -> Any:
        return cls(*args)


class InProcessFlight:
    def __init__(self, airframe: str, seed: int = 1) -> None:
        af = load_airframe(airframe)
        self.airframe = af
        self.vehicle = build_vehicle(af, seed=seed)
        self.sim = SimLoop(self.vehicle, _Objects(), speed=None)  # type: ignore[arg-type]
        self.ap = Autopilot(af, GcsLink([]), seed=seed)

    @property
    def t(self) -> float:
        return self.sim.sim_time_s

    def period(self, clock: Callable[[], int] = time.perf_counter_ns) -> tuple[int, int]:
        """One lockstep period; returns the wall ns of (sim input, control)."""
        sim, ap = self.sim, self.ap
        frames, _ = sim._batch()  # this period's messages, HIL_SENSOR last (the lockstep loop's own)
        t_us = sim.t_us
        t0 = clock()
        for m in frames:
            ap.on_sim_message(m)
        t1 = clock()
        controls = ap.control(t_us)
        t2 = clock()
        ap.serve(t_us)
        self.vehicle.apply_controls(controls, ap.commander.status.armed)
        sim._integrate_period()
        return t1 - t0, t2 - t1

    def run(self, seconds: float) -> None:
        end = self.t + seconds
        while self.t < end:
            self.period()

    def airborne(self, altitude_m: float = 3.0, settle_s: float = 15.0) -> None:
        """Armed once the estimator is ready, took off, and settled in the hold (or on the circle)."""
        c = self.ap.commander
        for _ in range(int(30.0 / self.sim.period_us * 1e6)):
            self.period()
            if c.arm(self.ap.t)[0] == 0:
                break
        else:
            raise RuntimeError(f"{self.airframe.name}: not armable in 30 s")
        result, text = c.takeoff(altitude_m, self.ap.t)
        if result != 0:
            raise RuntimeError(f"{self.airframe.name}: {text}")
        self.run(settle_s)
        if not c.status.flying:
            raise RuntimeError(f"{self.airframe.name}: not flying after the take-off")
