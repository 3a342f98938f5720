"""``tri-sil --fleet N``: N simulator + autopilot pairs, all on the zenoh bus.

    tri-sil --fleet 3                         # starts a zenoh router on a free port of 127.0.0.1 itself
    tri-sil --fleet 8 --zenoh tcp/10.0.0.1:7447 --sysid 11 --mavlink none   # sysids 11..18, a router elsewhere

Vehicle k (k = 0 .. N-1) has sysid --sysid + k and seed --seed + k (each its own sensor noise), its own
simulator on a free port (or on the bus with --sim-link zenoh...), and its autopilot on the bus
(``--zenoh``: frames on tri/<sysid>/mavlink/..., decoded state on tri/<sysid>/state/...). Every vehicle
flies in its own simulated world, from its own origin: positions are local NED of its own home.
The UDP link of each autopilot is what a single tri-sil gives it (--mavlink, or PX4's default targets
127.0.0.1:14550 / 14540, sent from port --mavlink-port + k, as PX4's multi-vehicle SITL does), so a
local QGroundControl sees every vehicle with or without a bridge; ``--mavlink none`` leaves only the bus.
--tlog FLIGHT.tlog writes FLIGHT.<sysid>.tlog per vehicle.

stdout says where everything is: the router (``tri-sil: zenoh router on tcp/127.0.0.1:PORT``), then one
line per vehicle, then how to reach them (``tri-gcs bridge --zenoh ...``). Supervision as for one pair:
Ctrl-C stops everything; if any process fails, tri-sil says which and how, stops all, and exits with its
code; a pair that ends as planned (--duration) ends alone, and tri-sil exits 0 when every pair has. The
router (when tri-sil started it) is stopped last.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from autopilot.sil import (
    StopOnSignal,
    autopilot_command,
    autopilot_sim_endpoint,
    exit_code,
    how_it_ended,
    pump_stdout,
    read_sim_endpoint,
    sim_command,
    stop,
    wait_for_line,
)

ROUTER_START_S = 20.0


def start_router() -> tuple[subprocess.Popen[str], str]:
    """zenoh's router (tri-gcs router) on a free port of 127.0.0.1; returns it and its endpoint."""
    cmd = [sys.executable, "-m", "gcs_tools.cli", "router", "--listen", "tcp/127.0.0.1:0"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, bufsize=1)
    try:
        line = wait_for_line(proc, " listening on ", ROUTER_START_S, "the zenoh router")
    except RuntimeError:
        proc.kill()
        proc.wait()
        raise
    return proc, line.rsplit(" listening on ", 1)[1].split(",")[0]


def tlog_for(path: str | None, sysid: int) -> str | None:
    if not path:
        return None
    p = Path(path)
    return str(p.with_name(f"{p.stem}.{sysid}{p.suffix or '.tlog'}"))


def run_fleet(args: argparse.Namespace) -> int:
    signals = StopOnSignal()
    router: subprocess.Popen[str] | None = None
    procs: list[subprocess.Popen[Any]] = []
    names: dict[int, str] = {}
    try:
        bus = args.zenoh
        if bus is None:
            router, bus = start_router()
            print(f"tri-sil: zenoh router on {bus} (pid {router.pid})", flush=True)
        sysids = [args.sysid + k for k in range(args.fleet)]
        sims = {}
        for k, sysid in enumerate(sysids):  # every simulator first: their start-ups overlap
            sim = subprocess.Popen(sim_command(args, sysid=sysid, seed=args.seed + k), stdout=subprocess.PIPE,
                                   text=True, bufsize=1)
            procs.append(sim)
            names[sim.pid] = f"tri-sim {sysid}"
            sims[sysid] = sim
        for k, sysid in enumerate(sysids):
            listening = read_sim_endpoint(sims[sysid], echo=False)
            port = args.mavlink_port + k if args.mavlink_port else 0
            ap = subprocess.Popen(autopilot_command(args, autopilot_sim_endpoint(listening), sysid=sysid,
                                                    seed=args.seed + k, mavlink_port=port, zenoh=bus,
                                                    tlog=tlog_for(args.tlog, sysid)))
            procs.append(ap)
            names[ap.pid] = f"tri-autopilot {sysid}"
            pump_stdout(sims[sysid])
            print(f"tri-sil: vehicle {sysid}: simulator pid {sims[sysid].pid} ({listening}), autopilot pid {ap.pid}",
                  flush=True)
        print(f"tri-sil: {len(sysids)} vehicles on zenoh:{bus}; ground stations: tri-gcs bridge --zenoh {bus}; "
              f"Ctrl-C stops them all", flush=True)
        running = list(procs)
        while not signals.requested and running:
            for p in [p for p in running if p.poll() is not None]:
                running.remove(p)
                code = int(p.returncode)
                if code != 0:
                    print(f"tri-sil: {how_it_ended(names[p.pid], code)}; stopping the fleet", file=sys.stderr,
                          flush=True)
                    return exit_code(code)
                if not args.quiet:  # a planned end (--duration): that pair is done, the others fly on
                    print(f"tri-sil: {how_it_ended(names[p.pid], code)}", file=sys.stderr, flush=True)
            if router is not None and router.poll() is not None:
                print(f"tri-sil: the zenoh router exited with code {router.returncode}; stopping the fleet",
                      file=sys.stderr, flush=True)
                return 1
            time.sleep(0.1)
        return 0
    except RuntimeError as e:
        print(f"tri-sil: {e}", file=sys.stderr)
        return 1
    finally:
        stop(procs)
        if router is not None:
            stop([router])
