"""Every frame the autopilot sends a ground station carries the next MAVLink sequence number.

Ground stations count lost frames from the gaps (pymavlink's ``mav_loss``, MAVProxy's ``link``, QGC's
link statistics). pymavlink's ``msg.pack(mav)`` does not advance ``mav.seq`` (its ``MAVLink.send``
does), and GcsLink packed with it: every frame had sequence 0 and MAVProxy counted 255 lost per
frame received. The oracle here is pymavlink's own ``MAVLink.send`` on the same messages.

The sequence is the link's, not the airframe's: the SIL check flies one airframe (the default).
"""

from __future__ import annotations

import io
from typing import Any

import pytest

from autopilot.gcs.link import GcsLink
from autopilot.gcs.signing import LinkSigning
from gcs_tools.sil_session import SilSession
from mavlink_dialect import mavlink as ml
from mavlink_dialect import new_mav

KEY = bytes(range(32))


class Capture:
    """A transport that keeps what it is given, and can address one peer (for send_variants)."""

    datagrams = True

    def __init__(self) -> None:
        self.sent: list[bytes] = []

    def send(self, data: bytes, exclude: set[Any] | None = None) -> None:
        self.sent.append(bytes(data))

    def send_to(self, peer: Any, data: bytes) -> None:
        self.sent.append(bytes(data))


def messages(n: int) -> list[Any]:
    """A mix: fixed-size, arrays, a char[] field (pymavlink packs those), a dialect message, zeros."""
    out = []
    for k in range(n):
        kind = k % 5
        if kind == 0:
            out.append(ml.MAVLink_heartbeat_message(ml.MAV_TYPE_TRICOPTER, ml.MAV_AUTOPILOT_GENERIC, 1, k, 3, 3))
        elif kind == 1:
            out.append(ml.MAVLink_attitude_message(k, 0.1 * k, -0.2, 0.3, 0.0, 0.0, 0.0))
        elif kind == 2:
            out.append(ml.MAVLink_statustext_message(6, f"text {k}".encode(), 0, 0))
        elif kind == 3:
            out.append(ml.MAVLink_servo_output_raw_message(k, 0, *([1500] * 8)))
        else:
            out.append(ml.MAVLink_attitude_message(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))  # trimmed to one byte
    return out


def test_unsigned_frames_are_pymavlinks_send_byte_for_byte() -> None:
    cap = Capture()
    link = GcsLink([cap])  # type: ignore[list-item]
    oracle_out = io.BytesIO()
    oracle = ml.MAVLink(oracle_out, srcSystem=1, srcComponent=1)
    msgs = messages(600)  # more than 256: the counter wraps
    for m in msgs:
        link.send(m)
        oracle.send(m)
    assert b"".join(cap.sent) == oracle_out.getvalue()
    assert link.tx_frames == 600


def test_variants_take_their_own_sequence_numbers() -> None:
    cap = Capture()
    link = GcsLink([cap])  # type: ignore[list-item]
    peer = ("127.0.0.1", 14551)
    for k in range(300):
        hb = ml.MAVLink_heartbeat_message(ml.MAV_TYPE_TRICOPTER, ml.MAV_AUTOPILOT_GENERIC, 1, k, 3, 3)
        variant = ml.MAVLink_heartbeat_message(ml.MAV_TYPE_TRICOPTER, ml.MAV_AUTOPILOT_GENERIC, 1, 4, 3, 3)
        link.send_variants(hb, {(0, peer): variant})
    parser = new_mav(255, 190)
    seqs = [m.get_seq() for d in cap.sent for m in parser.parse_buffer(d) or []]
    assert len(seqs) == 600
    assert seqs == [k % 256 for k in range(600)]


@pytest.mark.parametrize("n", [1, 255, 256, 700])
def test_signed_frames_count_on_and_verify(n: int) -> None:
    cap = Capture()
    link = GcsLink([cap], signing=LinkSigning(KEY))  # type: ignore[list-item]
    for m in messages(n):
        link.send(m)
    station = new_mav(255, 190)
    station.signing.secret_key = KEY
    station.signing.allow_unsigned_callback = lambda *_: False
    got = [m for d in cap.sent for m in station.parse_buffer(d) or []]
    assert [m.get_type() for m in got] == [m.get_type() for m in messages(n)]  # every signature verified
    assert all(m.get_msgbuf()[2] & ml.MAVLINK_IFLAG_SIGNED for m in got)
    assert [m.get_seq() for m in got] == [k % 256 for k in range(n)]


def test_a_ground_station_counts_no_lost_frames() -> None:
    """pymavlink's own loss counter on real telemetry from tri-sil (255 per frame before the fix). A
    loaded machine may drop a datagram: the bound allows that, not a counter that stands still."""
    with SilSession(speed="max", seed=0) as (_sil, gs):
        gs.wait_sim_time(3.0)
        received, lost = gs.conn.mav_count, gs.conn.mav_loss
    assert received > 200
    assert lost <= received // 100, f"{lost} frames counted lost of {received} received"
