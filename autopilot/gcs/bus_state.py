"""The vehicle's decoded state on the zenoh bus, and what the bus itself is doing (tri-autopilot --zenoh).

For consumers that do not speak MAVLink (dashboards, fleet tools, ``tri-gcs fleet watch``). One JSON
object per topic (UTF-8, zenoh encoding ``application/json``) on ``tri/<sysid>/state/<topic>``,
published every 1 / ``--zenoh-state-rate`` seconds (default 10 Hz) of the vehicle's clock (sim time in
lockstep, so a fleet at --speed max publishes at 10 Hz of its own time). Non-finite numbers are null.

    pose        t        s, the vehicle's clock
                pos_ned  [north, east, down] m, local NED around home
                vel_ned  [vn, ve, vd] m/s
                euler    [roll, pitch, yaw] rad, ZYX
                quat     [w, x, y, z], body FRD -> NED
                omega_frd [p, q, r] rad/s, body rates
    status      t, sysid, airframe (name), mode (PX4's name: "AUTO.LOITER", "OFFBOARD", "AUTO.LAND", ...),
                armed (bool), flying (bool), landed ("on_ground" | "takeoff" | "in_air" | "landing")
    health      t, estimator_valid (bool), load (fraction of the control period the last tick took),
                bus_connected (bool), counters {gcs_rx_bad (malformed frames), setpoints_rejected,
                handler_errors, nonfinite_outputs, signing_rejected, bus_dropped (samples lost while the
                bus was down)}; there is no battery in this simulation, so none is reported
    allocation  t, active (bool: the allocator ran this tick, i.e. flying), feasible (bool or null),
                saturated_mask (bit per output channel at a limit), iterations,
                requested / achieved: the body wrench U [Fx, Fy, Fz] N, [L, M, N] N m, FRD (null when inactive)

The bus watch: the session's link to its router is checked twice a second of wall time (the
router's life is on the wall clock); when it breaks the vehicle says so (STATUSTEXT WARNING
"zenoh bus lost ...", also on stderr) and flies on: an offboard stream that came over the bus
stops, so the vehicle holds, as on any stream loss, and UDP ground stations see nothing change.
When zenoh has reconnected (by itself, once the router is back) it says so (NOTICE "zenoh bus back
after N s"), and the stream can resume.
"""

from __future__ import annotations

import json
import math
import sys
import time
from typing import TYPE_CHECKING, Any

from mavlink_dialect import mavlink as ml
from mavlink_dialect import zenoh_bus as zb

if TYPE_CHECKING:
    from autopilot.app import Autopilot

TOPICS = ("pose", "status", "health", "allocation")
LANDED = {ml.MAV_LANDED_STATE_ON_GROUND: "on_ground", ml.MAV_LANDED_STATE_TAKEOFF: "takeoff",
          ml.MAV_LANDED_STATE_IN_AIR: "in_air", ml.MAV_LANDED_STATE_LANDING: "landing"}
WATCH_PERIOD_S = 0.5


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _vec(v: Any) -> list[float | None]:
    return [_num(x) for x in v]


def encode(ap: Autopilot, bus_connected: bool, bus_dropped: int) -> dict[str, dict[str, Any]]:
    """This tick's state, one dict per topic (what is published, before JSON)."""
    s = ap.state
    st = ap.commander.status
    t = round(ap.t, 6)
    alloc = ap.last_allocation
    c = ap.counters
    return {
        "pose": {"t": t, "pos_ned": _vec(s.pos_ned), "vel_ned": _vec(s.vel_ned), "euler": _vec(s.euler),
                 "quat": _vec(s.quat), "omega_frd": _vec(s.omega_frd)},
        "status": {"t": t, "sysid": ap.sysid, "airframe": ap.airframe.name, "mode": st.mode.label,
                   "armed": st.armed, "flying": st.flying, "landed": LANDED.get(ap.landed_state(), "unknown")},
        "health": {"t": t, "estimator_valid": ap.estimator_valid, "load": round(ap.load_permille / 1000.0, 4),
                   "bus_connected": bus_connected,
                   "counters": {"gcs_rx_bad": ap.gcs.rx_bad, "setpoints_rejected": c["setpoints_rejected"],
                                "handler_errors": c["handler_errors"], "nonfinite_outputs": c["nonfinite_outputs"],
                                "signing_rejected": ap.gcs.signing.rejected, "bus_dropped": bus_dropped}},
        "allocation": {"t": t, "active": alloc is not None,
                       "feasible": None if alloc is None else bool(alloc.feasible),
                       "saturated_mask": 0 if alloc is None else int(alloc.saturated_mask),
                       "iterations": 0 if alloc is None else int(alloc.iterations),
                       "requested": None if alloc is None else _vec(alloc.requested),
                       "achieved": None if alloc is None else _vec(alloc.achieved)},
    }


class BusState:
    """A tick hook (autopilot/gcs/tick_hooks.py): decoded state at rate_hz, and the bus watch."""

    def __init__(self, bus: zb.Bus, sysid: int, rate_hz: float, dropped: Any = None) -> None:
        self.bus = bus
        self.period_s = 1.0 / rate_hz if rate_hz > 0 else math.inf
        self._pubs = {topic: bus.publisher(zb.state_key(sysid, topic), encoding="application/json")
                      for topic in TOPICS} if rate_hz > 0 else {}
        self._dropped = dropped or (lambda: 0)
        self._next_t = -math.inf
        self._next_watch = 0.0
        self._was_connected = bus.connected
        self._lost_at: float | None = None if self._was_connected else time.monotonic()
        self._ever_connected = self._was_connected
        self.published = 0

    def __call__(self, ap: Autopilot) -> None:
        now = time.monotonic()
        if now >= self._next_watch:
            self._next_watch = now + WATCH_PERIOD_S
            self._watch(ap, now)
        if ap.t >= self._next_t:
            self._next_t = ap.t + self.period_s
            for topic, obj in encode(ap, self._was_connected, self._dropped()).items():
                self._pubs[topic].put(json.dumps(obj, separators=(",", ":")).encode())
            self.published += 1

    def _watch(self, ap: Autopilot, now: float) -> None:
        connected = self.bus.connected
        if connected == self._was_connected:
            return
        self._was_connected = connected
        if connected:
            after = "" if self._lost_at is None else f" after {now - self._lost_at:.1f} s"
            word = "back" if self._ever_connected else "connected"
            self._lost_at = None
            self._ever_connected = True
            severity, text = ml.MAV_SEVERITY_NOTICE, f"zenoh bus {word}{after}"
        else:
            self._lost_at = now
            severity, text = ml.MAV_SEVERITY_WARNING, "zenoh bus lost: flying on, reconnecting"
        print(f"tri-autopilot: {text} ({self.bus.spec})", file=sys.stderr, flush=True)
        ap.gcs.statustext(severity, text)
