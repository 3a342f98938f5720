"""Read a .tlog into plain sample lists (vehicle time, sysid 1 / compid 1 telemetry only)."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

from mavlink_dialect import mavutil_connection

WANTED = ("LOCAL_POSITION_NED", "ATTITUDE", "TRI_ACTUATOR_STATE", "TRI_ALLOCATION_STATUS",
          "TRI_CONTROLLER_STATUS", "TRI_DISTURBANCE_ESTIMATE", "TRI_SIM_STATUS", "TRI_CIRCLE_STATUS", "HEARTBEAT",
          "TRI_LOCAL_TRUTH", "ESTIMATOR_STATUS", "ODOMETRY")  # the truth beside the estimate


def vehicle_time(msg: Any) -> float | None:
    tb = getattr(msg, "time_boot_ms", None)
    if tb is not None:
        return float(tb) * 1e-3
    tu = getattr(msg, "time_usec", None)
    return None if tu is None else float(tu) * 1e-6


def read_tlog(path: str | Path, sysid: int = 1, compid: int = 1) -> dict[str, list[tuple[float, Any]]]:
    """{message type: [(vehicle time s, message), ...]} in file order."""
    conn = mavutil_connection(str(path), source_system=255, source_component=190)
    out: dict[str, list[tuple[float, Any]]] = defaultdict(list)
    try:
        while True:
            msg = conn.recv_match(type=list(WANTED))
            if msg is None:
                break
            if msg.get_srcSystem() != sysid or msg.get_srcComponent() != compid:
                continue
            t = vehicle_time(msg)
            if t is not None:
                out[msg.get_type()].append((t, msg))
    finally:
        conn.close()
    return out
