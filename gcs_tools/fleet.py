"""Fleets: ``tri-gcs fleet watch`` (every vehicle's decoded state from the bus, in one live table) and
``tri-gcs fleet fly`` (one pymavlink connection, through a bridge, flying every vehicle it hears).

    tri-sil --fleet 3                                  # three pairs, sysids 1..3, a router, all on the bus
    tri-gcs bridge --zenoh tcp/127.0.0.1:PORT          # the port tri-sil printed
    tri-gcs fleet watch --zenoh tcp/127.0.0.1:PORT
    tri-gcs fleet fly --vehicles 3 --spacing 2 --land  # each vehicle to its own point, then down

``FleetStation`` is the client: one MAVLink connection, one ``GroundStation`` view per vehicle heard
(sysid), each with its own clock (every vehicle has its own simulator, so its own sim time) and its
own acknowledgements and STATUSTEXTs; the flight helpers of gcs_tools/flight.py work on a view as on
a single vehicle. ``fly_to_points`` takes every vehicle off at once and sends each to its point with
DO_REPOSITION (flown in hold: no setpoint stream to keep up, whatever the speed of each vehicle).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

from gcs_tools.bus_session import stop_on_signals
from gcs_tools.client import PX4_HOLD, GcsError, GroundStation
from mavlink_dialect import mavlink as ml
from mavlink_dialect import mavutil_connection

Vec3 = tuple[float, float, float]
STALE_S = 3.0


# --- the client: one connection, a view per vehicle -------------------------------------------

class VehicleView(GroundStation):
    """A GroundStation for one vehicle of a fleet: it shares the fleet's connection and reads through it."""

    def __init__(self, fleet: FleetStation, sysid: int) -> None:
        super().__init__("udpin:127.0.0.1:0", link_timeout_s=fleet.link_timeout)  # a throwaway socket ...
        self.conn.close()
        self.conn = fleet.conn  # ... replaced by the fleet's connection
        self.fleet = fleet
        self.target_system = sysid

    def pump(self, timeout_s: float = 0.05) -> int:
        return self.fleet.pump(timeout_s)

    def close(self) -> None:
        """The connection is the fleet's."""


class FleetStation:
    def __init__(self, device: str = "udpin:0.0.0.0:14550", link_timeout_s: float = 30.0) -> None:
        self.conn = mavutil_connection(device, source_system=255, source_component=190)
        self.link_timeout = link_timeout_s
        self.views: dict[int, VehicleView] = {}

    def pump(self, timeout_s: float = 0.05) -> int:
        n = 0
        msg = self.conn.recv_match(blocking=True, timeout=timeout_s) if timeout_s > 0 else self.conn.recv_match()
        while msg is not None:
            self._dispatch(msg)
            n += 1
            msg = self.conn.recv_match(blocking=False)
        return n

    def _dispatch(self, msg: Any) -> None:
        if msg.get_type() == "BAD_DATA":
            return
        sysid = msg.get_srcSystem()
        view = self.views.get(sysid)
        if view is None and msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() == 1 \
                and msg.type != ml.MAV_TYPE_GCS:
            view = self.views[sysid] = VehicleView(self, sysid)
        if view is not None:
            view._on(msg)

    def wait_vehicles(self, count: int, timeout_s: float = 30.0) -> list[VehicleView]:
        deadline = time.monotonic() + timeout_s
        while len(self.views) < count:
            if time.monotonic() > deadline:
                raise GcsError(f"heard {len(self.views)} vehicles ({sorted(self.views)}), expected {count}")
            self.pump(0.2)
        return [self.views[k] for k in sorted(self.views)]

    def wait_all(self, views: list[VehicleView], condition: Callable[[VehicleView], bool], sim_timeout_s: float,
                 what: str, each: Callable[[], None] | None = None) -> None:
        """Pump until condition holds for every view; the time-out counts each vehicle's own seconds."""
        start = {v.target_system: v.t for v in views}
        wall_deadline = time.monotonic() + self.link_timeout
        while not all(condition(v) for v in views):
            if self.pump(0.05):
                wall_deadline = time.monotonic() + self.link_timeout
            if each is not None:
                each()
            late = [v.target_system for v in views if v.t - start[v.target_system] > sim_timeout_s
                    and not condition(v)]
            if late:
                raise GcsError(f"vehicles {late}: timed out after {sim_timeout_s:.0f} s (vehicle time) "
                               f"waiting for {what}")
            if time.monotonic() > wall_deadline:
                raise GcsError(f"link silent for {self.link_timeout:.0f} s while waiting for {what}")

    def close(self) -> None:
        self.conn.close()


def reposition(view: VehicleView, point: Vec3) -> None:
    """DO_REPOSITION to a local NED point (COMMAND_INT, MAV_FRAME_LOCAL_NED: x, y in metres * 1e4, z down)."""
    result = view.command_int(ml.MAV_CMD_DO_REPOSITION, ml.MAV_FRAME_LOCAL_NED, -1, 0, 0, math.nan,
                              round(point[0] * 1e4), round(point[1] * 1e4), point[2])
    if result != ml.MAV_RESULT_ACCEPTED:
        raise GcsError(f"vehicle {view.target_system}: reposition refused ({result}) {view.statustexts[-1:]}")


def distance(view: VehicleView, point: Vec3) -> float:
    return math.dist(view.position(), point)


def fly_to_points(fleet: FleetStation, points: dict[int, Vec3], tol_m: float = 0.1,
                  timeout_s: float = 60.0) -> dict[int, float]:
    """Arm and take off every vehicle of points, send each to its point, wait until all are there;
    returns each vehicle's distance to its point at the end."""
    views = [fleet.views[k] for k in sorted(points)]
    for v in views:
        v.wait_until(lambda v=v: "LOCAL_POSITION_NED" in v.latest and "EXTENDED_SYS_STATE" in v.latest,  # type: ignore[misc]
                     10.0, f"telemetry of vehicle {v.target_system}")
    for v in views:
        if not v.armed:
            v.arm()
        v.takeoff(-points[v.target_system][2])
    fleet.wait_all(views, lambda v: v.px4_mode == PX4_HOLD and v.landed_state == ml.MAV_LANDED_STATE_IN_AIR,
                   30.0, "take-off to finish")
    for v in views:
        reposition(v, points[v.target_system])
    fleet.wait_all(views, lambda v: distance(v, points[v.target_system]) < tol_m, timeout_s, "every point")
    return {v.target_system: distance(v, points[v.target_system]) for v in views}


def land_all(fleet: FleetStation, views: list[VehicleView], timeout_s: float = 60.0) -> None:
    for v in views:
        v.land()
    fleet.wait_all(views, lambda v: not v.armed and v.landed_state == ml.MAV_LANDED_STATE_ON_GROUND, timeout_s,
                   "landing and disarm")


# --- tri-gcs fleet watch: the bus's decoded state ----------------------------------------------

def _cell(x: Any, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def table(states: dict[int, dict[str, Any]], seen: dict[int, float], now: float) -> str:
    """One line per vehicle from the latest state topics (autopilot/gcs/bus_state.py)."""
    lines = [f"{'sysid':>5} {'t s':>8} {'mode':<13} {'armed':<5} {'landed':<9} {'N':>7} {'E':>7} {'D':>7} "
             f"{'roll':>6} {'pitch':>6} {'yaw':>6} {'alloc':<8} {'load':>5} {'bus':<4} {'age s':>5}"]
    for sysid in sorted(states):
        s = states[sysid]
        pose, status = s.get("pose", {}), s.get("status", {})
        health, alloc = s.get("health", {}), s.get("allocation", {})
        p = pose.get("pos_ned") or [None] * 3
        e = pose.get("euler") or [None] * 3
        if not alloc.get("active"):
            a = "idle"
        else:
            a = "ok" if alloc.get("feasible") else f"sat {alloc.get('saturated_mask', 0):#x}"
        age = now - seen.get(sysid, now)
        lines.append(
            f"{sysid:>5} {_cell(pose.get('t'), '8.2f')} {status.get('mode', '?'):<13} "
            f"{('yes' if status.get('armed') else 'no'):<5} {status.get('landed', '?'):<9} "
            f"{_cell(p[0], '7.2f')} {_cell(p[1], '7.2f')} {_cell(p[2], '7.2f')} "
            f"{_cell(e[0], '6.2f')} {_cell(e[1], '6.2f')} {_cell(e[2], '6.2f')} {a:<8} "
            f"{_cell(health.get('load'), '5.2f')} {('up' if health.get('bus_connected') else 'down'):<4} "
            f"{age:5.1f}{'  stale' if age > STALE_S else ''}")
    return "\n".join(lines)


def watch(args: argparse.Namespace) -> int:
    with stop_on_signals() as stop:
        return _watch(args, stop)


def _watch(args: argparse.Namespace, stop: threading.Event) -> int:
    from mavlink_dialect import zenoh_bus as zb

    states: dict[int, dict[str, Any]] = {}
    seen: dict[int, float] = {}
    only = set(args.sysid) if args.sysid else None
    bad = [0]

    def on_state(sample: Any) -> None:  # a zenoh thread
        key = str(sample.key_expr)
        sysid = zb.sysid_of(key)
        if sysid is None or (only is not None and sysid not in only):
            return
        try:
            obj = json.loads(sample.payload.to_bytes())
        except ValueError:
            bad[0] += 1
            return
        states.setdefault(sysid, {})[key.rsplit("/", 1)[-1]] = obj
        seen[sysid] = time.monotonic()

    try:
        bus = zb.Bus(args.zenoh, log=lambda text: print(f"tri-gcs fleet: {text}", file=sys.stderr, flush=True))
    except zb.BusError as e:
        print(f"tri-gcs fleet: {e}", file=sys.stderr)
        return 2
    try:
        bus.subscribe(zb.ALL_STATE, on_state)
        end = time.monotonic() + args.seconds if args.seconds is not None else math.inf
        tty = sys.stdout.isatty()
        while not stop.wait(args.interval) and time.monotonic() < end:
            text = table(dict(states), dict(seen), time.monotonic()) if states else "no vehicle on the bus yet"
            print(("\x1b[H\x1b[2J" if tty else "") + text + ("" if tty else "\n"), flush=True)
    finally:
        bus.close()
    if bad[0]:
        print(f"tri-gcs fleet: {bad[0]} state samples were not JSON", file=sys.stderr)
    return 0


def fly(args: argparse.Namespace) -> int:
    fleet = FleetStation(args.connect, link_timeout_s=30.0)
    try:
        views = fleet.wait_vehicles(args.vehicles)
        points = {v.target_system: (args.spacing * i, 0.0, -args.altitude) for i, v in enumerate(views, 1)}
        final = fly_to_points(fleet, points)
        for sysid, d in final.items():
            print(f"vehicle {sysid}: at {points[sysid]} within {d:.3f} m")
        if args.land:
            land_all(fleet, views)
            print("every vehicle landed and disarmed")
    except GcsError as e:
        print(f"tri-gcs fleet fly: {e}", file=sys.stderr)
        return 1
    finally:
        fleet.close()
    return 0


def add_parsers(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    f = sub.add_parser("fleet", help="many vehicles: a live table from the bus, or fly them all through a bridge")
    fs = f.add_subparsers(dest="fleet_cmd", required=True)
    w = fs.add_parser("watch", help="every vehicle's decoded state (tri/*/state/...) in one live table")
    w.add_argument("--zenoh", default="tcp/127.0.0.1:7447", metavar="SPEC", help="the bus (default a local router)")
    w.add_argument("--sysid", type=int, action="append", default=None, help="only this vehicle (repeatable)")
    w.add_argument("--interval", type=float, default=0.5, help="seconds between tables")
    w.add_argument("--seconds", type=float, default=None, help="stop after this long (default: until Ctrl-C)")
    fl = fs.add_parser("fly", help="through a bridge: take every vehicle off, each to its own point")
    fl.add_argument("--vehicles", type=int, default=1, help="how many vehicles to wait for")
    fl.add_argument("--altitude", type=float, default=2.5, help="metres")
    fl.add_argument("--spacing", type=float, default=2.0, help="vehicle k goes k * spacing metres north")
    fl.add_argument("--land", action="store_true", help="land them all at the end")

