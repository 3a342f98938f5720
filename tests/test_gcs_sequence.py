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
    """A transport that keeps what it is given, and what each of its peers receives (for send_variants)."""

    datagrams = True

    def __init__(self, peers: tuple[Any, ...] = ()) -> None:
        self.sent: list[bytes] = []
        self.to: dict[Any, list[bytes]] = {p: [] for p in peers}

    def send(self, data: bytes, exclude: set[Any] | None = None) -> None:
        self.sent.append(bytes(data))
        for p, got in self.to.items():
            if not exclude or p not in exclude:
                got.append(bytes(data))

    def send_to(self, peer: Any, data: bytes) -> None:
        self.sent.append(bytes(data))
        self.to[peer].append(bytes(data))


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


def test_every_peer_sees_a_whole_sequence_with_variants() -> None:
    """A HEARTBEAT variant (ArduPilot's mode number for a MAVProxy) replaces the frame for its peer, under
    the same number: the peer that gets the variant and the peers that get the original both count on."""
    ardupilot, px4 = ("127.0.0.1", 14551), ("127.0.0.1", 14552)
    cap = Capture((ardupilot, px4))
    link = GcsLink([cap])  # type: ignore[list-item]
    for k in range(300):
        link.send(ml.MAVLink_attitude_message(k, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0))
        hb = ml.MAVLink_heartbeat_message(ml.MAV_TYPE_TRICOPTER, ml.MAV_AUTOPILOT_GENERIC, 1, k, 3, 3)
        variant = ml.MAVLink_heartbeat_message(ml.MAV_TYPE_TRICOPTER, ml.MAV_AUTOPILOT_GENERIC, 1, 4, 3, 3)
        link.send_variants(hb, {(0, ardupilot): variant})
    for peer, custom_mode in ((ardupilot, lambda k: 4), (px4, lambda k: k)):
        parser = new_mav(255, 190)
        got = [m for d in cap.to[peer] for m in parser.parse_buffer(d) or []]
        assert [m.get_seq() for m in got] == [k % 256 for k in range(600)], peer
        assert [m.custom_mode for m in got if m.get_type() == "HEARTBEAT"] == [custom_mode(k) for k in range(300)]
    assert link.tx_frames == 900  # the variants are frames of their own (and in the tlog)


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
