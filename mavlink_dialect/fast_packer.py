"""A lean MAVLink 2 frame encoder for the hot messages of the sim link: pymavlink's bytes, a fifth of its time.

pymavlink's ``msg.pack(mav)`` costs about 5 µs a frame (a header object, a byte-wise trim of the
payload's trailing zeros, a CRC object); the sim link packs five frames every 4 ms period. Per
message type this module generates, once, a function that packs the fields in wire order with
the message's own ``struct`` layout (arrays element by element, as pymavlink's generated code
does), then trims, frames and checksums the payload as MAVLink 2 does (CRC_EXTRA included):

    packer = FramePacker(src_system=1, src_component=25)
    frame = packer.pack(msg)      # == bytes(msg.pack(mav)) for a mav of the same ids and seq
    frame = packer.pack_fields(cls, *args)   # == packer.pack(cls(*args)), without making the message

``pack_fields`` takes the constructor's arguments (the hot frames of the sim link are built every period
only to be packed: the message object was a third of the cost of such a frame).

Unsigned frames only (the sim link is never signed); a type with a char[] field is packed by
pymavlink itself. The sequence number counts frames (mod 256) as ``MAVLink.send`` does.
tests/test_fast_packer.py proves the bytes equal to pymavlink's.
"""

from __future__ import annotations

import inspect
import keyword
import struct
from collections.abc import Callable
from typing import Any

from . import trirotor as mavlink

_HEADER = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")


def _payload_function(cls: Any) -> Callable[[Any], bytes] | None:
    """``lambda m: S.pack(m.a, m.b[0], m.b[1], ...)`` for cls's wire order, compiled once; None for a
    type with char fields (pymavlink's own packing handles their str/bytes forms)."""
    if "s" in cls.unpacker.format or "c" in cls.unpacker.format:
        return None
    args = []
    for name, n in zip(cls.ordered_fieldnames, cls.array_lengths, strict=True):
        args += [f"m.{name}"] if n == 0 else [f"m.{name}[{k}]" for k in range(n)]
    namespace = {"S": cls.unpacker}
    exec(f"def payload(m):\n    return S.pack({', '.join(args)})\n", namespace)  # noqa: S102 (our own text)
    return namespace["payload"]  # type: ignore[no-any-return]


def _fields_function(cls: Any) -> Callable[..., bytes] | None:
    """``lambda a, b: S.pack(b, a[0], a[1], ...)``: the payload of ``cls(a, b)`` from the constructor's arguments
    (cls.fieldnames order) in wire order, compiled once; None where _payload_function is None (or a field's name
    cannot be a parameter's)."""
    if _payload_function(cls) is None or any(keyword.iskeyword(n) for n in cls.fieldnames):
        return None
    args = []
    for name, n in zip(cls.ordered_fieldnames, cls.array_lengths, strict=True):
        args += [name] if n == 0 else [f"{name}[{k}]" for k in range(n)]
    init = inspect.signature(cls.__init__)
    if list(init.parameters)[1:] != list(cls.fieldnames):
        return None  # a constructor that is not the fields in order: packed through the message
    namespace = {"S": cls.unpacker}
    exec(f"def payload({', '.join(cls.fieldnames)}):\n    return S.pack({', '.join(args)})\n",  # noqa: S102
         namespace)
    payload = namespace["payload"]
    payload.__defaults__ = cls.__init__.__defaults__  # the extension fields' defaults (HIL_SENSOR.id, ...)
    return payload  # type: ignore[no-any-return]


def _crc(frame_without_marker: bytes, crc_extra: int) -> int:
    if mavlink.mcrf4xx is not None:
        return int(mavlink.mcrf4xx(bytes((crc_extra,)), mavlink.mcrf4xx(frame_without_marker, 0xFFFF)))
    c = mavlink.x25crc(frame_without_marker)
    c.accumulate(bytes((crc_extra,)))
    return int(c.crc)


class FramePacker:
    def __init__(self, src_system: int, src_component: int) -> None:
        self.src_system = src_system
        self.src_component = src_component
        self.seq = 0
        self._payload: dict[int, Callable[[Any], bytes] | None] = {}
        self._fields: dict[int, Callable[..., bytes] | None] = {}
        self._mav: Any = None  # a pymavlink MAVLink for the types with char fields, made when first needed

    def pack(self, msg: Any) -> bytes:
        """One MAVLink 2 frame of msg (a dialect message object), the next sequence number."""
        cls = type(msg)
        try:
            payload_of = self._payload[cls.id]
        except KeyError:
            payload_of = self._payload[cls.id] = _payload_function(cls)
        if payload_of is None:
            return self._pymavlink_pack(msg)
        return self._frame(cls, payload_of(msg))

    def pack_fields(self, cls: Any, *args: Any) -> bytes:
        """``pack(cls(*args))``'s frame, without making the message (args: the constructor's, in its order)."""
        try:
            fields_of = self._fields[cls.id]
        except KeyError:
            fields_of = self._fields[cls.id] = _fields_function(cls)
        if fields_of is None:
            return self.pack(cls(*args))
        return self._frame(cls, fields_of(*args))

    def _frame(self, cls: Any, payload: bytes) -> bytes:
        payload = payload.rstrip(b"\x00")
        if not payload:
            payload = b"\x00"  # MAVLink 2 keeps at least one payload byte
        msg_id = cls.id
        head = _HEADER.pack(0xFD, len(payload), 0, 0, self.seq, self.src_system, self.src_component,
                            msg_id & 0xFFFF, msg_id >> 16)
        self.seq = (self.seq + 1) & 0xFF
        body = head + payload
        return body + _CRC.pack(_crc(body[1:], cls.crc_extra))

    def _pymavlink_pack(self, msg: Any) -> bytes:
        if self._mav is None:
            self._mav = mavlink.MAVLink(None, srcSystem=self.src_system, srcComponent=self.src_component)
        self._mav.seq = self.seq
        self.seq = (self.seq + 1) & 0xFF
        return bytes(msg.pack(self._mav))
