"""``tri-gcs router``: a zenoh router, zenoh's own (the library's router mode, what ``zenohd`` runs), so
vehicles, simulators and bridges on different hosts meet without a broker of ours.

    tri-gcs router                                   # listens on tcp/0.0.0.0:7447, zenoh's default port
    tri-gcs router --listen tcp/10.0.0.1:7447 --listen tcp/192.168.1.5:7447
    tri-gcs router --listen tcp/127.0.0.1:0          # any free port: the line below says which

stdout carries one line, ``tri-gcs router: <zid> listening on LOCATOR[,LOCATOR...]`` (port 0 resolved);
SIGINT / SIGTERM close the session and exit 0. ``zenohd --listen tcp/0.0.0.0:7447`` (with multicast
scouting off, as here) can stand in for it: nothing on the bus depends on which router runs.
"""

from __future__ import annotations

import argparse
import sys

from gcs_tools.bus_session import stop_on_signals

DEFAULT_LISTEN = "tcp/0.0.0.0:7447"


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    r = sub.add_parser("router", help="run a zenoh router (the library's router mode; zenohd works in its place)")
    r.add_argument("--listen", action="append", default=None, metavar="LOCATOR",
                   help=f"where to listen (repeatable; default {DEFAULT_LISTEN}; port 0: any free port)")
    r.add_argument("--seconds", type=float, default=None, help="stop after this long (default: until Ctrl-C)")


def run(args: argparse.Namespace) -> int:
    import zenoh

    from mavlink_dialect.zenoh_bus import BusError, listening_locators, router_config

    with stop_on_signals() as stop:
        try:
            session = zenoh.open(router_config(args.listen or [DEFAULT_LISTEN]))
        except (BusError, zenoh.ZError) as e:
            print(f"tri-gcs router: {e}", file=sys.stderr)
            return 2
        try:
            where = ",".join(listening_locators(session)) or ",".join(args.listen or [DEFAULT_LISTEN])
            print(f"tri-gcs router: {session.zid()} listening on {where}", flush=True)
            stop.wait(args.seconds)
        finally:
            session.close()
    print("tri-gcs router: stopped", file=sys.stderr, flush=True)
    return 0
