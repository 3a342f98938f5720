"""The zenoh bus, measured (numbers printed, never asserted):

1. sim link: wall time per lockstep period at --speed max, TCP against zenoh peer to peer and zenoh
   through a router, the same pair otherwise (resting on the ground, GCS link off: the link's own cost);
2. bus latency per frame: a vehicle's frame published on tri/1/mavlink/out, through a router and
   ``tri-gcs bridge``, to a UDP socket, against plain UDP on loopback (p50 / p99, one way, one process
   timing both ends);
3. fleet: how many vehicles hover in real time (--speed 1) on this machine: N pairs of ``tri-sil
   --fleet N`` take off through a bridge, hover 3 s, then each vehicle's clock is read from the bus (its
   decoded state) for 10 s of wall time; real time = every vehicle's clock within 2 % of the wall
   clock. Faster than the wall is no better than slower: lockstep paces on an absolute schedule, so a
   clock running fast is catching up on time it lost (the pair could not keep up a moment ago).

    python -m benchmarks.bench_transport [link] [latency] [fleet]     # default: all three
"""

from __future__ import annotations

import re
import socket
import statistics
import struct
import subprocess
import sys
import time

from gcs_tools.bus_session import BridgeProcess, RouterProcess, finish, spawn
from gcs_tools.fleet import FleetStation
from gcs_tools.sil_session import free_udp_port
from mavlink_dialect import mavlink as ml
from mavlink_dialect import new_mav
from mavlink_dialect import zenoh_bus as zb

PY = sys.executable
PERIOD_US = 4000  # tilt_tri_2dof at 250 Hz


# --- 1. the sim link's cost per period -------------------------------------------------------------

def lockstep_period_us(sim_link: str, router: str | None, duration_s: float = 20.0) -> float:
    """Wall µs per period of a resting pair at --speed max, from tri-sim's real-time factor."""
    if sim_link == "tcp":
        sim_flags, ap_sim = ["--port", "0"], None
    elif router is None:
        sim_flags, ap_sim = ["--link", "zenoh:listen:tcp/127.0.0.1:0"], "peer"
    else:
        sim_flags, ap_sim = ["--link", f"zenoh:{router}"], f"zenoh:{router}"
    sim, line = spawn([PY, "-m", "simulator.main", *sim_flags, "--speed", "max", "--duration", str(duration_s)],
                      "listening on ", stderr=subprocess.PIPE)
    where = line.split("listening on ", 1)[1]
    if ap_sim is None:
        ap_sim = f"tcp:127.0.0.1:{where.rsplit(':', 1)[1]}"
    elif ap_sim == "peer":
        ap_sim = "zenoh:peer:" + where.partition("listen:")[2]
    ap = subprocess.Popen([PY, "-m", "autopilot.main", "--sim", ap_sim, "--mavlink", "none", "--quiet",
                           "--sim-duration", str(duration_s)], stderr=subprocess.DEVNULL)
    try:
        _, err = sim.communicate(timeout=duration_s * 10 + 60)
    finally:
        finish(ap)
    m = re.search(r"real-time factor ([\d.]+)", err)
    if not m:
        raise RuntimeError(f"no real-time factor in tri-sim's summary: {err[-500:]}")
    return PERIOD_US / float(m[1])


def bench_link(rounds: int = 3) -> None:
    """Each link `rounds` times, interleaved, so a neighbour's load spreads over all three; the
    least cost is the link's own (the others are it plus interference)."""
    runs: dict[str, list[float]] = {"TCP": [], "zenoh, peer to peer": [], "zenoh, through a router": []}
    with RouterProcess(stderr=subprocess.DEVNULL) as router:
        for _ in range(rounds):
            runs["TCP"].append(lockstep_period_us("tcp", None, 10.0))
            runs["zenoh, peer to peer"].append(lockstep_period_us("zenoh", None, 10.0))
            runs["zenoh, through a router"].append(lockstep_period_us("zenoh", router.endpoint, 10.0))
    tcp = min(runs["TCP"])
    for name, us_runs in runs.items():
        us = min(us_runs)
        extra = "" if name == "TCP" else f"  (+{us - tcp:.0f} us over TCP)"
        print(f"sim link {name:24s}: {us:6.0f} us of wall time per 4 ms lockstep period, least of {rounds} "
              f"(median {statistics.median(us_runs):.0f}; {PERIOD_US / us:4.1f}x real time; resting, GCS link off)"
              f"{extra}")


# --- 2. the bus's added latency per frame ----------------------------------------------------------

def _percentiles(xs: list[float]) -> tuple[float, float]:
    xs = sorted(xs)
    return xs[len(xs) // 2] * 1e6, xs[int(0.99 * len(xs))] * 1e6


def _frame(seq: int) -> bytes:
    # a real frame, the size of ATTITUDE; its time_boot_ms carries the sequence number
    return bytes(ml.MAVLink_attitude_message(seq, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0).pack(new_mav(1, 1)))


def _one_way(send: object, sock: socket.socket, frames: int, gap_s: float) -> list[float]:
    lat = []
    sock.settimeout(2.0)
    for i in range(frames):
        t0 = time.perf_counter()
        send(_frame(i))  # type: ignore[operator]
        while True:
            data = sock.recv(65535)
            if struct.unpack_from("<I", data, 10)[0] == i:  # time_boot_ms, just after the 10-byte header
                break
        lat.append(time.perf_counter() - t0)
        time.sleep(gap_s)
    return lat


def bench_latency(frames: int = 3000, gap_s: float = 0.002) -> None:
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    port = rx.getsockname()[1]
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    direct = _one_way(lambda data: tx.sendto(data, ("127.0.0.1", port)), rx, frames, gap_s)
    with RouterProcess(stderr=subprocess.DEVNULL) as router, \
            BridgeProcess(router.endpoint, [f"udpout:127.0.0.1:{port}"], sysids=[1], stderr=subprocess.DEVNULL):
        bus = zb.Bus(router.endpoint)
        try:
            pub = bus.publisher(zb.mavlink_out(1))
            time.sleep(1.0)  # the bridge's subscription reaches the router
            rx.settimeout(0.2)
            try:
                while rx.recv(65535):  # stale frames
                    pass
            except TimeoutError:
                pass
            for _ in range(50):  # warm the path
                pub.put(_frame(10**6))
                time.sleep(gap_s)
            via_bus = _one_way(pub.put, rx, frames, gap_s)
        finally:
            bus.close()
    rx.close()
    tx.close()
    d50, d99 = _percentiles(direct)
    b50, b99 = _percentiles(via_bus)
    print(f"one frame, vehicle -> ground station: plain UDP p50 {d50:.0f} us p99 {d99:.0f} us; "
          f"zenoh router + tri-gcs bridge p50 {b50:.0f} us p99 {b99:.0f} us; "
          f"added by the bus p50 {b50 - d50:.0f} us p99 {b99 - d99:.0f} us ({frames} frames)")


# --- 3. vehicles in real time ----------------------------------------------------------------------

def fleet_clock_rates(n: int, measure_s: float = 10.0) -> list[float]:
    """Each vehicle's clock rate (vehicle s per wall s) while all n hover at --speed 1."""
    with RouterProcess(stderr=subprocess.DEVNULL) as router:
        fleet_proc = subprocess.Popen([PY, "-m", "autopilot.sil", "--fleet", str(n), "--zenoh", router.endpoint,
                                       "--mavlink", "none", "--speed", "1", "--quiet"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            port = free_udp_port()
            with BridgeProcess(router.endpoint, [f"udpout:127.0.0.1:{port}"], stderr=subprocess.DEVNULL):
                fleet = FleetStation(f"udpin:127.0.0.1:{port}", link_timeout_s=60)
                try:
                    views = fleet.wait_vehicles(n, timeout_s=120)
                    for v in views:
                        v.wait_until(lambda v=v: "EXTENDED_SYS_STATE" in v.latest, 30, "telemetry")  # type: ignore[misc]
                        v.arm()
                        v.takeoff(1.5)
                    fleet.wait_all(views, lambda v: v.landed_state == ml.MAV_LANDED_STATE_IN_AIR, 60, "take-off")
                finally:
                    fleet.close()
            clocks: dict[int, list[tuple[float, float]]] = {}
            bus = zb.Bus(router.endpoint)

            def on_pose(sample: object) -> None:
                import json

                sysid = zb.sysid_of(str(sample.key_expr))  # type: ignore[attr-defined]
                t = json.loads(sample.payload.to_bytes())["t"]  # type: ignore[attr-defined]
                clocks.setdefault(sysid or 0, []).append((time.monotonic(), t))

            try:
                bus.subscribe("tri/*/state/pose", on_pose)
                time.sleep(3.0)
                clocks.clear()
                time.sleep(measure_s)
            finally:
                bus.close()
            rates = []
            for samples in clocks.values():
                (w0, t0), (w1, t1) = samples[0], samples[-1]
                rates.append((t1 - t0) / (w1 - w0) if w1 > w0 else 0.0)
            return rates + [0.0] * (n - len(rates))
        finally:
            finish(fleet_proc)


def bench_fleet(sizes: tuple[int, ...] = (1, 2, 4, 6, 8)) -> None:
    best = 0
    for n in sizes:
        rates = fleet_clock_rates(n)
        real_time = min(rates) >= 0.98 and max(rates) <= 1.02
        verdict = "" if real_time else ("  <- falling behind" if min(rates) < 0.98 else "  <- catching up lost time")
        print(f"fleet of {n} hovering at --speed 1: vehicle clocks at {min(rates):.2f}..{max(rates):.2f} of the "
              f"wall clock (mean {statistics.mean(rates):.2f}){verdict}")
        if not real_time:
            break
        best = n
    print(f"vehicles in real time on this machine ({socket.gethostname()}): {best} of the sizes tried {sizes}")


def main(argv: list[str] | None = None) -> None:
    parts = argv if argv else ["link", "latency", "fleet"]
    if "link" in parts:
        bench_link()
    if "latency" in parts:
        bench_latency()
    if "fleet" in parts:
        bench_fleet()


if __name__ == "__main__":
    main(sys.argv[1:])
