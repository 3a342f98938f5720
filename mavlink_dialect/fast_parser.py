"""A lean MAVLink 2 frame decoder for the hot messages of a link, with pymavlink behind it.

pymavlink's ``parse_buffer`` costs 10-14 µs per message (byte-wise state machine, generic
decode); the lockstep sim link moves five of them every 4 ms period. This parser splits frames
with ``bytes.find``, checks the CRC (with the message's CRC_EXTRA) and unpacks the payload
with the message class's own ``struct`` layout, for the message types it is given. Everything
else (other ids, signed frames) goes to a pymavlink parser unchanged, so semantics are
pymavlink's: bad CRCs and skipped garbage come back as BAD_DATA messages for the caller to count.
"""

from __future__ import annotations

from collections.abc import Iterable
from functools import partialmethod
from typing import Any

from . import trirotor as mavlink

MARKER_V2 = 0xFD
HEADER_LEN = 10
SIGNATURE_LEN = 13


class _Plan:
    """How to turn one message type's payload into the attributes of its message object: a function
    generated once from the type's wire layout (``{"time_usec": t[0], "controls": list(t[2:18]), ...}``)."""

    __slots__ = ("unpack", "size", "fields", "lean_cls")
    lean_cls: Any

    def __init__(self, cls: Any) -> None:
        self.unpack = cls.unpacker.unpack
        self.size = cls.unpacker.size
        items, at = {}, 0
        for name, n in zip(cls.ordered_fieldnames, cls.array_lengths, strict=True):
            items[name] = f"t[{at}]" if n == 0 else f"list(t[{at}:{at + n}])"
            at += max(n, 1)
        body = ", ".join(f"{name!r}: {items[name]}" for name in cls.fieldnames)
        namespace: dict[str, Any] = {}
        exec(f"def fields(t):\n    return {{{body}}}\n", namespace)  # noqa: S102 (our own text)
        self.fields = namespace["fields"]
        self.lean_cls = lean_class(cls)


def _constants(cls: Any) -> dict[str, Any]:
    """What pymavlink's decode sets besides the fields and the header, the same for every frame of cls (the
    instance field: mavutil keeps a multi-instance type's latest per instance by it); its _payload and _crc,
    which mavutil never reads, are left None."""
    return {"_payload": None, "_crc": None, "_fieldnames": cls.fieldnames, "_type": cls.msgname, "_signed": False,
            "_link_id": None, "_instances": None, "_instance_field": cls.instance_field,
            "_instance_offset": cls.instance_offset}


def _as_pymavlink(cls: Any, state: dict[str, Any]) -> Any:
    """The pymavlink message of this state (what a pickled lean message comes back as)."""
    msg = cls.__new__(cls)
    msg.__dict__.update(_constants(cls))
    msg.__dict__.update(state)
    return msg


def _reduce(msg: Any) -> tuple[Any, tuple[Any, dict[str, Any]]]:
    """The lean type's __reduce__ (bound by partialmethod: a compiled function is no descriptor)."""
    return _as_pymavlink, (type(msg).__mro__[1], dict(msg.__dict__))


_LEAN: dict[type, Any] = {}


def lean_class(cls: Any) -> Any:
    """The subclass of a pymavlink message type the lean decoder builds (one per type, shared by every
    parser): it holds _constants(cls) as class attributes instead of copying them into every message, a third
    of the time of a frame's decode. Its messages read as the type's do (get_type, to_dict, ==, isinstance,
    every attribute mavutil reads) and pickle as the type's own messages; ``type(msg) is cls`` is False."""
    lean = _LEAN.get(cls)
    if lean is None:
        lean = _LEAN[cls] = type(cls.__name__, (cls,), {"__module__": cls.__module__, "__qualname__": cls.__qualname__,
                                                       "__doc__": cls.__doc__, "__reduce__": partialmethod(_reduce),
                                                       **_constants(cls)})
    return lean


_CRC_EXTRA_BYTES = [bytes((k,)) for k in range(256)]


def _crc(frame: bytes, plen: int, crc_extra: int) -> int:
    if mavlink.mcrf4xx is not None:
        return int(mavlink.mcrf4xx(_CRC_EXTRA_BYTES[crc_extra], mavlink.mcrf4xx(frame[1:HEADER_LEN + plen], 0xFFFF)))
    c = mavlink.x25crc(frame[1:HEADER_LEN + plen])
    c.accumulate(_CRC_EXTRA_BYTES[crc_extra])
    return int(c.crc)


def _build(plan: _Plan, payload: bytes, frame: bytes) -> Any:
    """The message object pymavlink's decode would build (an instance of the type, reading the same), without
    its generic per-field work."""
    cls: Any = plan.lean_cls
    msg = cls.__new__(cls)
    d = plan.fields(plan.unpack(payload))
    d["_header"] = mavlink.MAVLink_header(cls.id, frame[2], frame[3], frame[1], frame[4], frame[5], frame[6])
    d["_msgbuf"] = bytearray(frame)
    msg.__dict__ = d
    return msg


def plannable(cls: Any) -> bool:
    """A type whose payload is numbers only: char[] fields are pymavlink's to decode (str, trimmed)."""
    fmt = cls.unpacker.format
    return "s" not in fmt and "c" not in fmt


class FastParser:
    def __init__(self, fast_types: Iterable[Any] | None, fallback: Any) -> None:
        """``fast_types``: the message classes decoded here; None: every type with numbers only, each
        planned when its first frame comes (a ground station's telemetry: tens of types)."""
        self.every_type = fast_types is None
        self.plans: dict[int, _Plan | None] = {cls.id: _Plan(cls) for cls in fast_types or ()}
        self.fallback = fallback  # a pymavlink MAVLink object for everything else
        self.buf = bytearray()

    def parse_buffer(self, data: bytes) -> list[Any]:
        buf = self.buf
        buf += data
        out: list[Any] = []
        i, n = 0, len(buf)
        while True:
            j = buf.find(MARKER_V2, i)
            if j < 0:
                if n > i:
                    out.append(mavlink.MAVLink_bad_data(bytes(buf[i:n]), "no MAVLink 2 marker"))
                i = n
                break
            if j > i:
                out.append(mavlink.MAVLink_bad_data(bytes(buf[i:j]), "bytes before a frame"))
            if n - j < HEADER_LEN + 2:
                i = j
                break
            plen, incompat = buf[j + 1], buf[j + 2]
            flen = HEADER_LEN + plen + 2 + (SIGNATURE_LEN if incompat & 1 else 0)
            if n - j < flen:
                i = j
                break
            frame = bytes(buf[j:j + flen])
            msg_id = buf[j + 7] | buf[j + 8] << 8 | buf[j + 9] << 16
            cls = mavlink.mavlink_map.get(msg_id)
            if cls is None or _crc(frame, plen, cls.crc_extra) != frame[HEADER_LEN + plen] | (
                    frame[HEADER_LEN + plen + 1] << 8):
                out.append(mavlink.MAVLink_bad_data(frame[:1], "bad CRC or unknown message"))
                i = j + 1  # resynchronise on the next marker
                continue
            plan = self.plans.get(msg_id)
            if plan is None and self.every_type and msg_id not in self.plans:
                plan = self.plans[msg_id] = _Plan(cls) if plannable(cls) else None
            if plan is None or incompat & 1:  # not hot, or signed: pymavlink decides
                out.extend(self.fallback.parse_buffer(frame) or [])
            else:
                payload = frame[HEADER_LEN:HEADER_LEN + plen]
                if plen < plan.size:  # MAVLink 2 trims trailing zero bytes
                    payload += bytes(plan.size - plen)
                out.append(_build(plan, payload[:plan.size], frame))
            i = j + flen
        del buf[:i]
        return out
