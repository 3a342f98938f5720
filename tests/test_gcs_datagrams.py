"""UDP carries whole frames: every datagram is parsed on its own (issue 9, item 1).

A partial frame at the end of a datagram is dropped and counted (SYS_STATUS.errors_comm), never
joined to the next datagram, so garbage from a sender cannot swallow that sender's next valid
frames. Stream transports (TCP, serial) keep joining frames split across reads.

In process through a real UDP socket pair into GcsLink (exact counts), then through tri-sil with a
pymavlink ground station that sends garbage from its own socket, the address its commands come from.
"""

from __future__ import annotations

import math
import random
import socket
import time
from typing import Any

import pytest

from autopilot.gcs.link import GcsLink
from autopilot.gcs.signing import LinkSigning, now_timestamp
from autopilot.gcs.transport import UdpTransport
from gcs_tools.sil_session import SilSession
from mavlink_dialect import mavlink as ml
from mavlink_dialect import new_mav

FIRST_PROBE_CMD = 60000  # unknown command ids: each is answered UNSUPPORTED with its own id
KNOWN_COMMANDS = {v for n, v in vars(ml).items() if n.startswith("MAV_CMD_") and isinstance(v, int)}
KEY = bytes(range(32))


def probe(k: int) -> Any:
    """A COMMAND_LONG that identifies itself: its command id and confirmation number."""
    assert FIRST_PROBE_CMD + k not in KNOWN_COMMANDS
    return ml.MAVLink_command_long_message(1, 1, FIRST_PROBE_CMD + k, k % 256, k, 0, 0, 0, 0, 0, 0)


def nan_setpoint() -> Any:
    return ml.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, ml.MAV_FRAME_LOCAL_NED, 0b110111111000, math.nan, 1.0, -3.0, 0, 0, 0, 0, 0, 0, 0, 0)


def header_promising(n: int) -> bytes:
    """A MAVLink 2 header (marker, length n, ...) with nothing after it."""
    return bytes([0xFD, n, 0, 0, 7, 255, 190, 76, 0, 0])


def designed_garbage(tx: Any) -> list[tuple[bytes, int]]:
    """(datagram, how many bad frames it holds): one of each kind of bad datagram."""
    cut = probe(5000).pack(tx)
    return [
        (header_promising(240), 1),  # ends in a header that promises 240 bytes
        (cut[: len(cut) // 2], 1),  # a truncated frame
        (cut[:3], 1),  # only the start of a header
        (b"\x55" * 37, 1),  # no marker at all: one run of bad bytes
        (b"\x55" * 11 + header_promising(200), 2),  # a bad run, then a partial frame
        (bytes([0xFD, 9]) + bytes(8) + bytes(9) + b"\xff\xff", 1),  # a whole HEARTBEAT with a bad CRC
    ]


def random_garbage(rng: random.Random) -> bytes:
    data = bytearray(rng.randbytes(rng.randint(1, 300)))
    if rng.random() < 0.5:
        data += header_promising(rng.randint(100, 255))[: rng.randint(1, 10)]
    return bytes(data)


def reference_count(datagram: bytes) -> tuple[int, int]:
    """(bad frames, unknown frames) pymavlink itself finds in one datagram parsed alone; a cut-off
    tail is one more bad frame. An "unknown" is a MAVLink 1 header with an id this dialect lacks:
    pymavlink cannot check its CRC without the id's CRC_EXTRA and hands it on as UNKNOWN_<id>, which
    the link treats as a frame (it has no handler), not as garbage."""
    mav = new_mav(1, 1)
    kinds = [m.get_type() for m in mav.parse_buffer(datagram) or []]
    assert all(k == "BAD_DATA" or k.startswith("UNKNOWN_") for k in kinds)
    return kinds.count("BAD_DATA") + (1 if mav.buf_len() else 0), sum(k.startswith("UNKNOWN_") for k in kinds)


class CountingUdp:
    """The autopilot's UDP transport, counting the datagrams it hands to the link (around it: a compiled
    class cannot be subclassed by a test)."""

    def __init__(self) -> None:
        self.udp = UdpTransport(("127.0.0.1", 0), [])
        self.datagrams_received = 0

    def __getattr__(self, name: str) -> Any:
        return getattr(self.udp, name)

    def receive(self) -> list[tuple[bytes, Any]]:
        out = self.udp.receive()
        self.datagrams_received += len(out)
        return out


class UdpPair:
    """A GcsLink on a real UDP socket and one sender socket: everything comes from one address."""

    def __init__(self, signing: LinkSigning | None = None) -> None:
        self.transport = CountingUdp()
        self.link = GcsLink([self.transport], signing=signing)
        self.sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sender.bind(("127.0.0.1", 0))
        self.addr = ("127.0.0.1", self.transport.local_port)
        self.received: list[Any] = []
        self.sent = 0

    def send(self, data: bytes) -> None:
        self.sender.sendto(data, self.addr)
        self.sent += 1

    def drain(self) -> None:
        """Receive until the link has been handed every datagram sent (bounded in wall time)."""
        deadline = time.monotonic() + 5.0
        while self.transport.datagrams_received < self.sent and time.monotonic() < deadline:
            self.received += self.link.receive()
            time.sleep(0.001)
        assert self.transport.datagrams_received == self.sent

    def close(self) -> None:
        self.sender.close()
        self.link.close()


@pytest.mark.parametrize("signed", [False, True])
def test_every_valid_frame_survives_garbage_from_the_same_sender(signed):
    rng = random.Random(9)
    tx = new_mav(255, 190)
    if signed:
        tx.signing.secret_key, tx.signing.sign_outgoing, tx.signing.timestamp = KEY, True, now_timestamp()
    pair = UdpPair(LinkSigning(KEY) if signed else None)
    try:
        designed = designed_garbage(tx)
        expected: list[tuple[str, int]] = []
        bad = unknown = 0
        for k in range(300):
            if k % 3 == 0:
                garbage, n_bad = designed[(k // 3) % len(designed)]
            else:
                garbage = random_garbage(rng)
                n_bad, n_unknown = reference_count(garbage)
                unknown += n_unknown
            pair.send(garbage)
            bad += n_bad
            if k % 7 == 0:  # several valid frames and garbage in one datagram
                frames = probe(k).pack(tx) + nan_setpoint().pack(tx)
                pair.send(frames + b"\x55" * 9 + header_promising(240)[:5])
                expected += [("COMMAND_LONG", k), ("SET_POSITION_TARGET_LOCAL_NED", -1)]
                bad += 2
            else:
                pair.send(probe(k).pack(tx))
                expected.append(("COMMAND_LONG", k))
            if k % 10 == 9:  # paced: the kernel's receive buffer must not overflow
                pair.drain()
        pair.drain()
        valid = [m for m in pair.received if not m.get_type().startswith("UNKNOWN_")]
        got = [(m.get_type(), int(m.param1) if m.get_type() == "COMMAND_LONG" else -1) for m in valid]
        assert got == expected  # every valid frame, in order, none lost and none invented
        assert [int(m.confirmation) for m in valid if m.get_type() == "COMMAND_LONG"] == \
            [k % 256 for t, k in expected if t == "COMMAND_LONG"]
        assert pair.link.rx_bad == bad  # every bad one counted
        assert pair.link.rx_frames == len(expected) + unknown
        if signed:  # unsigned UNKNOWN_ frames from the garbage are refused by signing, not handled
            assert pair.link.signing.accepted_signed == len(expected) and len(valid) == len(pair.received)
            assert pair.link.signing.rejected == unknown
    finally:
        pair.close()


def test_a_datagram_ending_in_a_long_header_does_not_eat_the_next():
    pair = UdpPair()
    tx = new_mav(255, 190)
    try:
        for k in range(20):
            pair.send(header_promising(240))
            pair.send(probe(k).pack(tx))
        pair.drain()
        assert [int(m.param1) for m in pair.received] == list(range(20))
        assert pair.link.rx_bad == 20
    finally:
        pair.close()


class StreamChunks:
    """A stream transport: chunks of one byte stream, frames split anywhere."""

    name = "stream"
    datagrams = False

    def __init__(self) -> None:
        self.inbox: list[tuple[bytes, tuple[str, int]]] = []

    def receive(self) -> list[tuple[bytes, tuple[str, int]]]:
        out, self.inbox = self.inbox, []
        return out

    def send(self, data: bytes) -> None:
        pass

    def close(self) -> None:
        pass


def test_a_stream_transport_still_joins_frames_split_across_reads():
    t = StreamChunks()
    link = GcsLink([t])
    tx = new_mav(255, 190)
    stream = b"".join(probe(k).pack(tx) for k in range(10))
    peer = ("127.0.0.1", 5760)
    rng = random.Random(3)
    cuts = sorted(rng.sample(range(1, len(stream)), 25))
    got = []
    for a, b in zip([0, *cuts], [*cuts, len(stream)], strict=True):
        t.inbox.append((stream[a:b], peer))
        got += link.receive()
    assert [int(m.param1) for m in got] == list(range(10)) and link.rx_bad == 0


def test_the_tlog_holds_every_valid_frame_and_no_garbage(tmp_path):
    path = tmp_path / "link.tlog"
    pair = UdpPair()
    pair.link.tlog = open(path, "wb")  # noqa: SIM115 (closed by GcsLink.close)
    tx = new_mav(255, 190)
    try:
        frames = [probe(k).pack(tx) for k in range(5)]
        for f in frames:
            pair.send(header_promising(240))
            pair.send(f)
        pair.drain()
    finally:
        pair.close()
    data = path.read_bytes()
    records, i = [], 0
    while i < len(data):
        n = 8 + data[i + 9] + 12
        records.append(data[i + 8:i + n])
        i += n
    assert records == frames


# --- through the real processes --------------------------------------------------------------

SPEED = "4"


def test_sil_answers_every_command_sent_between_garbage_datagrams():
    """The ground station's own socket sends garbage, probes and NaN setpoints, interleaved; every
    probe gets its COMMAND_ACK, every NaN setpoint is refused and counted, every bad frame counted."""
    rng = random.Random(21)
    n_probes = 120
    with SilSession(speed=SPEED, seed=8) as (sil, gs):
        gs.wait_heartbeat()
        gs.wait_until(lambda: "SYS_STATUS" in gs.latest, 10, "SYS_STATUS")
        sock = gs.conn.port  # the address the ground station's own frames come from
        ap_addr = next(iter(gs.conn.clients))  # pymavlink udpin learns the autopilot address
        tx = new_mav(255, 190)
        designed = designed_garbage(tx)
        bad_before = gs.latest["SYS_STATUS"].errors_comm
        refused_before = gs.latest["SYS_STATUS"].errors_count1
        gs.statustexts.clear()
        bad = nan = 0
        for k in range(n_probes):
            if k % 2 == 0:
                garbage, n_bad = designed[(k // 2) % len(designed)]
            else:
                garbage = random_garbage(rng)
                n_bad = reference_count(garbage)[0]
            sock.sendto(garbage, ap_addr)
            bad += n_bad
            if k % 5 == 0:
                sock.sendto(nan_setpoint().pack(tx) + probe(k).pack(tx) + header_promising(240)[:4], ap_addr)
                nan += 1
                bad += 1
            else:
                sock.sendto(probe(k).pack(tx), ap_addr)
            gs.pump(0.002)
        answered: set[int] = set()

        def all_answered() -> bool:
            answered.update(int(a.command) - FIRST_PROBE_CMD for a in gs.acks
                            if FIRST_PROBE_CMD <= a.command < FIRST_PROBE_CMD + n_probes)
            return len(answered) == n_probes

        gs.wait_until(all_answered, 20, "an ACK for every probe")
        assert all(a.result == ml.MAV_RESULT_UNSUPPORTED for a in gs.acks if a.command >= FIRST_PROBE_CMD)
        t_sent = gs.t
        gs.wait_until(lambda: gs.latest["SYS_STATUS"].errors_comm - bad_before >= bad and gs.t > t_sent + 1.5,
                      10, "SYS_STATUS to count the bad frames")
        status = gs.latest["SYS_STATUS"]
        assert status.errors_comm - bad_before == bad
        assert status.errors_count1 - refused_before == nan
        assert any("refused" in s and "non-finite" in s for s in gs.statustexts), gs.statustexts
        assert sil.alive()


def test_a_batch_leaves_as_whole_frame_datagrams_in_order() -> None:
    """GcsLink.begin_batch / end_batch (the autopilot's serve step): the frames for one station share datagrams of whole
    frames, at most MAX_DATAGRAM bytes, in the order sent; outside a batch each frame is its own datagram."""
    from autopilot.transports.udp import MAX_DATAGRAM

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as station:
        station.bind(("127.0.0.1", 0))
        station.settimeout(2.0)
        udp = UdpTransport(("127.0.0.1", 0), [station.getsockname()])
        link = GcsLink([udp])
        texts = [f"batched {k:03d} " + "x" * 30 for k in range(60)]
        batching = link.begin_batch()
        for k, t in enumerate(texts):
            link.send(ml.MAVLink_statustext_message(6, t.encode(), 0, 0))
            if k == 9:
                assert udp.datagrams_sent == 0  # under MAX_DATAGRAM nothing leaves before the end
        link.end_batch(batching)
        link.send(ml.MAVLink_statustext_message(6, b"alone", 0, 0))
        datagrams = []
        while len(datagrams) < udp.datagrams_sent:
            datagrams.append(station.recv(65535))
        udp.close()
    assert 1 < len(datagrams) < 60 and all(len(d) <= MAX_DATAGRAM for d in datagrams)
    got = []
    for d in datagrams:
        parser = new_mav(255, 190)  # each datagram parsed on its own, as a ground station does
        msgs = parser.parse_buffer(d) or []
        assert parser.buf_len() == 0 and all(m.get_type() == "STATUSTEXT" for m in msgs)
        got.append([m.text for m in msgs])
    assert [t for group in got[:-1] for t in group] == texts and got[-1] == ["alone"]
