"""MAVLink FTP (FILE_TRANSFER_PROTOCOL) is not offered: every request is refused at once.

There is no file system to serve, and the capability bit MAV_PROTOCOL_CAPABILITY_FTP is not
set. Clients probe anyway (MAVProxy asks for @PARAM/param.pck before PARAM_REQUEST_LIST), so
each request gets an immediate NAK in the spec's format (https://mavlink.io/en/services/ftp.html):
same session, seq + 1, req_opcode = the request's opcode, one payload byte with the error.
MAVProxy then marks FTP failed and falls back to the parameter protocol on its next check.
"""

from __future__ import annotations

import struct
from typing import TYPE_CHECKING, Any

from autopilot.gcs.handlers import for_us, handles
from mavlink_dialect import mavlink as ml

if TYPE_CHECKING:
    from autopilot.app import Autopilot

HEADER = struct.Struct("<HBBBBBBI")  # seq, session, opcode, size, req_opcode, burst_complete, padding, offset
PAYLOAD_LEN = 251

OP_TERMINATE_SESSION, OP_RESET_SESSIONS, OP_READ_FILE, OP_WRITE_FILE, OP_BURST_READ_FILE = 1, 2, 5, 7, 15
OP_ACK, OP_NAK = 128, 129
ERR_INVALID_SESSION, ERR_UNKNOWN_COMMAND, ERR_FILE_NOT_FOUND = 4, 7, 10
PATH_OPCODES = {3, 4, 6, 8, 9, 10, 11, 12, 13, 14, 16}  # list, open, create, remove, mkdir, rmdir, rename, crc...


def reply_for(opcode: int) -> tuple[int, int | None]:
    """(reply opcode, error code or None for an ACK)."""
    if opcode in (OP_TERMINATE_SESSION, OP_RESET_SESSIONS):
        return OP_ACK, None  # nothing is open, so closing succeeds
    if opcode in PATH_OPCODES:
        return OP_NAK, ERR_FILE_NOT_FOUND
    if opcode in (OP_READ_FILE, OP_WRITE_FILE, OP_BURST_READ_FILE):
        return OP_NAK, ERR_INVALID_SESSION  # no session was ever opened
    return OP_NAK, ERR_UNKNOWN_COMMAND


def ftp_reply(request_payload: bytes) -> list[int]:
    seq, session, opcode, *_ = HEADER.unpack(request_payload[:HEADER.size])
    reply_op, err = reply_for(opcode)
    data = b"" if err is None else bytes([err])
    out = HEADER.pack((seq + 1) & 0xFFFF, session, reply_op, len(data), opcode, 0, 0, 0) + data
    return list(out.ljust(PAYLOAD_LEN, b"\x00"))


@handles("FILE_TRANSFER_PROTOCOL")
def file_transfer_protocol(ap: Autopilot, msg: Any) -> None:
    if not for_us(ap, msg):
        return
    payload = bytes(msg.payload)
    if len(payload) < HEADER.size:
        return
    ap.counters["ftp_refused"] += 1
    ap.gcs.send(ml.MAVLink_file_transfer_protocol_message(0, msg.get_srcSystem(), msg.get_srcComponent(),
                                                          ftp_reply(payload)))
