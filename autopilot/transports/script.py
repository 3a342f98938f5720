"""A ground station that is a file: ``--mavlink script:FILE.yaml`` sends its messages at vehicle times.

A command over UDP reaches the loop on whichever tick it happens to arrive, so two runs of one
flight never see it on the same tick. A script's message is received on the first tick whose
autopilot clock has reached its ``at`` (vehicle seconds), from sysid 255 / compid 190 as a ground
station's, through the same parser, signing check, handlers and tlog as any other: the same seeded
flight with the same script is the same flight, tick for tick (tests/test_determinism.py).

    - at: 0.5                       # vehicle time, s; the list in time order
      send: HEARTBEAT               # any message of the dialect
      fields: {type: MAV_TYPE_GCS, autopilot: MAV_AUTOPILOT_INVALID}
    - at: 1.0
      send: COMMAND_LONG
      fields: {command: MAV_CMD_COMPONENT_ARM_DISARM, param1: 1}

Fields left out are 0 (target_system and target_component: 1); a value may name an enum entry.
Replies go nowhere. A file that does not parse, an unknown message or field, or times out of order
stop the autopilot before it starts, with the item's index.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from autopilot.transports.base import Peer
from mavlink_dialect import mavlink, new_mav

SCRIPT_SYSID, SCRIPT_COMPID = 255, 190
PEER: Peer = ("script", 0)


def _value(v: Any, where: str) -> Any:
    if isinstance(v, str):
        if not hasattr(mavlink, v) or not isinstance(getattr(mavlink, v), int):
            raise ValueError(f"{where}: {v!r} is no enum entry of the dialect")
        return getattr(mavlink, v)
    if isinstance(v, list):
        return [_value(x, where) for x in v]
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ValueError(f"{where}: expected a number or an enum name, got {v!r}")
    return v


def _message(name: str, fields: dict[str, Any], where: str) -> Any:
    cls = getattr(mavlink, f"MAVLink_{name.lower()}_message", None)
    if cls is None:
        raise ValueError(f"{where}: no message {name!r} in the dialect")
    unknown = set(fields) - set(cls.fieldnames)
    if unknown:
        raise ValueError(f"{where}: {name} has no field {', '.join(sorted(unknown))}")
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))  # wire order, not fieldnames'
    args = []
    for f, kind in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        length = lengths[f]
        default: Any = 1 if f in ("target_system", "target_component") else 0
        if kind == "char":
            default = b""
        elif length:
            default = [0] * length
        v = fields.get(f, default)
        if kind == "char":
            args.append(str(v).encode() if not isinstance(v, bytes) else v)
        else:
            args.append(_value(v, f"{where}.{f}") if f in fields else v)
    return cls(*args)


def load_script(path: str | Path) -> list[tuple[int, bytes]]:
    """(time µs, packed frame) per item, in time order."""
    try:
        raw = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as e:
        raise ValueError(f"script {path}: {e}") from e
    if not isinstance(raw, list):
        raise ValueError(f"script {path}: expected a list of {{at, send, fields}}")
    packer = new_mav(SCRIPT_SYSID, SCRIPT_COMPID)
    out: list[tuple[int, bytes]] = []
    for i, item in enumerate(raw):
        where = f"script {path} item {i}"
        if not isinstance(item, dict) or set(item) - {"at", "send", "fields"} or "at" not in item or "send" not in item:
            raise ValueError(f"{where}: expected {{at: SECONDS, send: MESSAGE, fields: {{...}}}}")
        at = item["at"]
        if isinstance(at, bool) or not isinstance(at, int | float) or not 0.0 <= at < 1e7:
            raise ValueError(f"{where}: at: expected seconds >= 0, got {at!r}")
        us = round(at * 1e6)
        if out and us < out[-1][0]:
            raise ValueError(f"{where}: at {at} comes before the previous item's")
        fields = item.get("fields") or {}
        if not isinstance(fields, dict):
            raise ValueError(f"{where}: fields: expected a mapping")
        try:
            frame = bytes(_message(str(item["send"]), fields, where).pack(packer))
        except (struct.error, TypeError) as e:  # a value of the wrong kind or size for its field
            raise ValueError(f"{where}: {e}") from None
        out.append((us, frame))
    return out


class ScriptTransport:
    """A datagram transport whose datagrams come from the script when the clock reaches them."""

    datagrams = True

    def __init__(self, path: str | Path, clock_us: Callable[[], int] | None = None) -> None:
        self.name = f"script:{path}"
        self._items = load_script(path)
        self._next = 0
        self._clock_us = clock_us or (lambda: -1)  # nothing is due until a link binds its clock

    def bind_clock(self, clock_us: Callable[[], int]) -> None:
        """The link's autopilot clock (GcsLink calls this with its own)."""
        self._clock_us = clock_us

    def receive(self) -> list[tuple[bytes, Peer]]:
        now = self._clock_us()
        out = []
        while self._next < len(self._items) and self._items[self._next][0] <= now:
            out.append((self._items[self._next][1], PEER))
            self._next += 1
        return out

    def wait(self, timeout_s: float) -> bool:
        return self._next < len(self._items)

    def send(self, data: bytes, exclude: set[Peer] | None = None) -> None:
        pass  # a script reads nothing

    def close(self) -> None:
        pass
