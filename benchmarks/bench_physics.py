"""Simulator timings: one physics step, sim-link message encode + decode, one lockstep period.

    python -m benchmarks.bench_physics

Prints medians and 99th percentiles in µs (DESIGN.md §9 budgets: physics step median
<= 20 µs, encode + decode of a hot sim-link message <= 10 µs). Numbers only, no assertions.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from airframes import available_airframes, load_airframe
from mavlink_dialect import mavlink, new_mav
from mavlink_dialect.fast_packer import FramePacker
from mavlink_dialect.fast_parser import FastParser
from simulator.lockstep import SimLoop
from simulator.sim_link import SimLink
from simulator.torque_vehicle import build_vehicle
from simulator.vehicle import Vehicle


def _stats(samples_ns: list[int]) -> tuple[float, float]:
    s = sorted(samples_ns)
    return s[len(s) // 2] / 1000.0, s[min(len(s) - 1, int(0.99 * len(s)))] / 1000.0


def _time_each(fn: Callable[[], object], n: int) -> tuple[float, float]:
    clock = time.perf_counter_ns
    samples = []
    for _ in range(n):
        t0 = clock()
        fn()
        samples.append(clock() - t0)
    return _stats(samples)


def _moving_controls(k: int) -> list[float]:
    """Every motor and servo moving: slow sinusoids around a hover-ish thrust."""
    t = k * 0.004
    c = [0.0] * 16
    for i in range(3):
        c[i] = 0.65 + 0.2 * math.sin(3.0 * t + i)
        c[3 + i] = 0.7 * math.sin(2.0 * t + i)
        c[6 + i] = 0.7 * math.cos(2.5 * t + i)
    return c


def bench_physics_step(steps: int = 50_000, airframe: str = "tilt_tri_2dof") -> tuple[float, float]:
    af = load_airframe(airframe)
    v = build_vehicle(af, seed=0, initial_position_ned=(0.0, 0.0, -1e5))  # high above ground: flying throughout
    v.disturbance.switched_on = True
    dt = 1.0 / af.simulation.physics_rate_hz
    substeps = round(af.simulation.physics_rate_hz / af.autopilot.loop_rate_hz)
    clock = time.perf_counter_ns
    samples = []
    for k in range(steps):
        if k % substeps == 0:
            v.apply_controls(_moving_controls(k // substeps), True)
        t0 = clock()
        v.step(dt)
        samples.append(clock() - t0)
    assert not v.ground.on_ground
    return _stats(samples)


def bench_codec(n: int = 20_000) -> dict[str, tuple[float, float]]:
    tx = new_mav(1, 25)
    rx = new_mav(1, 1)
    sensor = mavlink.MAVLink_hil_sensor_message(
        123_456_000, 0.1, -0.2, -9.8, 0.01, 0.02, -0.03, 0.21, 0.01, 0.43, 1013.2, 0.0, 12.5, 15.0, 0x1FFF, 0
    )
    controls = mavlink.MAVLink_hil_actuator_controls_message(123_456_000, [0.5] * 16, 128, 1)
    packer = FramePacker(1, 25)
    lean_rx = FastParser([type(sensor), type(controls)], new_mav(1, 1))
    out = {}
    for name, msg in (("HIL_SENSOR", sensor), ("HIL_ACTUATOR_CONTROLS", controls)):
        out[f"{name}, pymavlink"] = _time_each(lambda m=msg: rx.parse_buffer(m.pack(tx)), n)
        out[f"{name}, the sim link's lean codec"] = _time_each(lambda m=msg: lean_rx.parse_buffer(packer.pack(m)), n)
    return out


class _NullTransport:
    description = "null"
    connected = True

    def wait_for_peer(self, timeout_s: float) -> bool:
        return True

    def send(self, data: bytes) -> bool:
        return True

    def recv(self, timeout_s: float) -> bytes | None:
        return b""

    def close(self) -> None:
        pass


def bench_period(periods: int = 5_000) -> tuple[float, float]:
    """The simulator's CPU per lockstep period without I/O: batch, decode the answer, integrate."""
    af = load_airframe("tilt_tri_2dof")
    v = Vehicle(af, seed=0, initial_position_ned=(0.0, 0.0, -1e5))
    loop = SimLoop(v, SimLink(_NullTransport()), speed=None)
    ap = new_mav(1, 1)
    rx = new_mav(1, 25)
    clock = time.perf_counter_ns
    samples = []
    for k in range(periods):
        answer = mavlink.MAVLink_hil_actuator_controls_message(loop.t_us, _moving_controls(k), 128, 1).pack(ap)
        t0 = clock()
        loop._batch()
        msg = rx.parse_buffer(answer)[0]
        loop._apply_controls(msg)
        loop._integrate_period()
        samples.append(clock() - t0)
    return _stats(samples)


def main() -> None:
    for af in available_airframes():
        med, p99 = bench_physics_step(20_000, af)
        print(f"physics step (1 kHz, all actuators moving), {af}: median {med:.1f} us, p99 {p99:.1f} us   "
              f"[budget: median <= 20 us]")
    for name, (m, p) in bench_codec().items():
        print(f"encode+decode {name}: median {m:.1f} us, p99 {p:.1f} us   [budget: <= 10 us]")
    med, p99 = bench_period()
    print(f"simulator CPU per lockstep period (4 substeps + messages, no I/O): median {med:.1f} us, p99 {p99:.1f} us")


if __name__ == "__main__":
    main()
