"""The ground-station side of the parameter protocol, for tri-gcs and the tests.

Waits are bounded by the wall clock per attempt (like GroundStation.command): one answer is
expected per request, whatever the vehicle's speed. A full download re-requests, by index,
whatever did not arrive, as QGroundControl and MAVProxy do.
"""

from __future__ import annotations

import math
import struct
import time
from typing import Any

from gcs_tools.client import GcsError, GroundStation
from mavlink_dialect import mavlink as ml

UNKNOWN_INDEX = 65535


class ParamError(GcsError):
    """A parameter request failed: the message says why."""


def real32(v: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", v))[0])


def _from_target(gs: GroundStation, msg: Any) -> bool:
    return msg.get_srcSystem() == gs.target_system and msg.get_srcComponent() == gs.target_component


def _drain(gs: GroundStation) -> None:
    """Handle what is already queued: a PARAM_VALUE broadcast earlier (say, for another client's
    download) must not pass for the answer to the request about to go out."""
    gs.pump(0.0)


def _wait_value(gs: GroundStation, name: str, first_notice: int, timeout_s: float) -> Any:
    """The next PARAM_VALUE for name, or None; raises on the vehicle's 'no parameter' notice."""
    got: list[Any] = []

    def on(msg: Any) -> None:
        if msg.get_type() == "PARAM_VALUE" and _from_target(gs, msg) and msg.param_id == name:
            got.append(msg)

    gs.listeners.append(on)
    try:
        deadline = time.monotonic() + timeout_s
        while not got and time.monotonic() < deadline:
            gs.pump(0.05)
            if any(t == f"no parameter {name}" for t in gs.statustexts[first_notice:]):
                raise ParamError(f"the vehicle has no parameter {name}")
        return got[0] if got else None
    finally:
        gs.listeners.remove(on)


def param_get(gs: GroundStation, name: str, retries: int = 3, timeout_s: float = 1.0) -> float:
    name = name.upper()
    for _ in range(retries + 1):
        _drain(gs)
        first = len(gs.statustexts)
        gs.conn.mav.param_request_read_send(gs.target_system, gs.target_component, name.encode(), -1)
        msg = _wait_value(gs, name, first, timeout_s)
        if msg is not None:
            return float(msg.param_value)
    raise ParamError(f"no PARAM_VALUE for {name}{gs.unsigned_hint}")


def param_set(gs: GroundStation, name: str, value: float, retries: int = 3, timeout_s: float = 1.0) -> float:
    """Set and confirm; raises ParamError with the vehicle's reason if it keeps the old value."""
    name = name.upper()
    if not math.isfinite(value):
        raise ParamError(f"{name}: value must be finite")
    for _ in range(retries + 1):
        _drain(gs)
        first = len(gs.statustexts)
        gs.conn.mav.param_set_send(gs.target_system, gs.target_component, name.encode(), value,
                                   ml.MAV_PARAM_TYPE_REAL32)
        msg = _wait_value(gs, name, first, timeout_s)
        if msg is None:
            continue
        if real32(msg.param_value) == real32(value):
            return float(msg.param_value)
        gs.pump(0.1)  # the STATUSTEXT with the reason follows the PARAM_VALUE
        reasons = [t for t in gs.statustexts[first:] if t.startswith(name)]
        why = reasons[-1] if reasons else "refused"
        raise ParamError(f"{why} (the value stays {msg.param_value:g})")
    raise ParamError(f"no PARAM_VALUE answered PARAM_SET {name}{gs.unsigned_hint}")


def param_list(gs: GroundStation, timeout_s: float = 20.0, quiet_s: float = 0.5) -> dict[str, float]:
    """Every parameter, in index order (the vehicle's param_count decides when it is complete)."""
    by_index: dict[int, tuple[str, float]] = {}
    count: list[int] = []
    last_rx = [time.monotonic()]

    def on(msg: Any) -> None:
        if msg.get_type() != "PARAM_VALUE" or not _from_target(gs, msg):
            return
        last_rx[0] = time.monotonic()
        count[:] = [int(msg.param_count)]
        if int(msg.param_index) != UNKNOWN_INDEX:
            by_index[int(msg.param_index)] = (msg.param_id, float(msg.param_value))

    _drain(gs)
    gs.listeners.append(on)
    try:
        gs.conn.mav.param_request_list_send(gs.target_system, gs.target_component)
        deadline = time.monotonic() + timeout_s
        while not (count and len(by_index) >= count[0]):
            if time.monotonic() > deadline:
                have = f"{len(by_index)} of {count[0]}" if count else "none"
                raise ParamError(f"parameter download incomplete after {timeout_s:.0f} s: {have}{gs.unsigned_hint}")
            gs.pump(0.05)
            if time.monotonic() - last_rx[0] > quiet_s:
                last_rx[0] = time.monotonic()
                if not count:
                    gs.conn.mav.param_request_list_send(gs.target_system, gs.target_component)
                    continue
                for i in [i for i in range(count[0]) if i not in by_index][:10]:
                    gs.conn.mav.param_request_read_send(gs.target_system, gs.target_component, b"", i)
    finally:
        gs.listeners.remove(on)
    return dict(by_index[i] for i in sorted(by_index))
