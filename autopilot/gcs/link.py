"""The ground-station link: MAVLink framing over one or more transports, plus the tlog.

Outgoing messages are packed once (our sysid, default 1, tri-autopilot --sysid; compid 1) and written
to every transport.
Incoming bytes: on a datagram transport (UDP, ``Transport.datagrams``) every datagram is parsed on
its own, as UDP carries whole frames: a partial frame left at its end is dropped and counted, never
joined to the next datagram (else a datagram ending in a header that promises 240 bytes would eat
the valid frames that follow from the same sender). One parser per transport serves every sender
then: its buffer is cleared after each datagram, so a flood from many source ports costs no memory.
A stream transport (TCP, serial) keeps one parser per peer, whose buffer carries a frame split
across reads. Bad frames are dropped and counted (``rx_bad``, SYS_STATUS.errors_comm), never raised.
The tlog holds every frame in and out, each prefixed by the autopilot clock in µs
(big-endian uint64, the .tlog convention; in lockstep that clock is sim time).
With MAVLink 2 signing on (signing.py) every outgoing frame is signed and an incoming one is
handled only when correctly signed; the rest are counted and dropped.
"""

from __future__ import annotations

import struct
from typing import Any, BinaryIO

from autopilot.gcs.signing import LinkSigning
from autopilot.gcs.transport import Peer, Transport
from mavlink_dialect import mavlink, new_mav
from mavlink_dialect.fast_packer import FramePacker

SYSID, COMPID = 1, 1  # SYSID: the default; a link's own is GcsLink.sysid
STATUSTEXT_LEN = 50  # characters in one STATUSTEXT
STATUSTEXT_MAX = 200  # longest text sent (four chunks)


class GcsLink:
    def __init__(self, transports: list[Transport], tlog: BinaryIO | None = None,
                 signing: LinkSigning | None = None, sysid: int = SYSID) -> None:
        self.transports = transports
        self.sysid = sysid
        self.mav = new_mav(sysid, COMPID)
        self._packer = FramePacker(sysid, COMPID)
        self._parsers: dict[tuple[int, Peer | None], Any] = {}  # peer None: a datagram transport's
        self.tlog = tlog
        self.clock_us = 0
        self.rx_frames = 0
        self.rx_bad = 0
        self.tx_frames = 0
        self._statustext_id = 0  # id of the last chunked STATUSTEXT
        self.signing = signing or LinkSigning()  # off unless given a key
        self.signing.attach(self.mav)
        for t in transports:  # a transport paced by vehicle time (a script) reads the link's clock
            bind = getattr(t, "bind_clock", None)
            if bind is not None:
                bind(lambda: self.clock_us)

    def _log(self, data: bytes | bytearray) -> None:
        if self.tlog is not None:
            self.tlog.write(struct.pack(">Q", self.clock_us) + data)

    def _pack(self, msg: Any, instead_of_last: bool = False) -> bytes:
        """msg's frame with the link's next sequence number. pymavlink's ``msg.pack`` leaves
        ``mav.seq`` where it was (its ``MAVLink.send`` counts it), and ground stations count lost frames
        from the gaps: MAVProxy's link statistics showed 255 lost per frame received. Unsigned frames
        come from the lean packer (the same bytes, a fraction of the time: tests/test_fast_packer.py);
        signed ones from pymavlink, which signs. ``instead_of_last``: a variant of the frame packed just
        before, for the peers that do not get that one, under its number (each peer's sequence stays whole)."""
        mav = self.mav
        if instead_of_last:
            mav.seq = (mav.seq - 1) & 0xFF
        if self.signing.enabled:
            self.signing.before_send()
            data = msg.pack(mav)
        else:
            packer = self._packer
            packer.seq = mav.seq
            data = packer.pack(msg)
        mav.seq = (mav.seq + 1) & 0xFF
        self.tx_frames += 1
        self._log(data)
        return data

    def send(self, msg: Any) -> None:
        data = self._pack(msg)
        for t in self.transports:
            t.send(data)

    def begin_batch(self) -> list[Any]:
        """Frames sent until end_batch(these) go out together: one datagram per station on UDP (what PX4
        sends per loop iteration), instead of one per frame. Other transports send as they go. Two calls,
        not a context manager: the generator and contextlib's wrapper cost the tick ~4 % of its time."""
        batching = [t for t in self.transports if hasattr(t, "begin_batch")]
        for t in batching:
            t.begin_batch()
        return batching

    @staticmethod
    def end_batch(batching: list[Any]) -> None:
        for t in batching:
            t.flush()

    def send_variants(self, msg: Any, variants: dict[tuple[int, Peer], Any]) -> None:
        """msg to everyone but the peers in variants, which get their own message instead (a
        HEARTBEAT with ArduPilot's mode numbers for a ground station that speaks them). A transport
        that cannot address peers (no send_to) gets msg only."""
        if not variants:
            self.send(msg)
            return
        data = self._pack(msg)
        packed: dict[int, bytes] = {}
        for ti, t in enumerate(self.transports):
            mine = {peer: v for (tj, peer), v in variants.items() if tj == ti}
            if not mine or not hasattr(t, "send_to"):
                t.send(data)
                continue
            t.send(data, exclude=set(mine))  # type: ignore[call-arg]
            for peer, v in mine.items():
                key = id(v)
                if key not in packed:
                    packed[key] = self._pack(v, instead_of_last=True)
                t.send_to(peer, packed[key])  # type: ignore[attr-defined]

    def _parser(self, key: tuple[int, Peer | None]) -> Any:
        parser = self._parsers.get(key)
        if parser is None:
            parser = self._parsers[key] = new_mav(self.sysid, COMPID)
        return parser

    def receive(self) -> list[Any]:
        msgs: list[Any] = []
        for ti, t in enumerate(self.transports):
            whole_frames = getattr(t, "datagrams", False)  # a transport that does not say is a stream
            for data, peer in t.receive():
                parser = self._parser((ti, None) if whole_frames else (ti, peer))
                try:
                    parsed = parser.parse_buffer(data) or ()
                except Exception:  # pymavlink raises on some malformed input even when robust
                    self.rx_bad += 1
                    _clear(parser)
                    continue
                if whole_frames and parser.buf_len():  # a frame cut off at the datagram's end
                    self.rx_bad += 1
                    _clear(parser)
                for m in parsed:
                    if m.get_type() == "BAD_DATA":
                        self.rx_bad += 1
                        continue
                    self.rx_frames += 1
                    self._log(m.get_msgbuf())
                    if not self.signing.admit(m):  # signing on: unsigned / wrongly signed, counted
                        continue
                    m.link_peer = (ti, peer)  # where it came from: a reply or a variant goes back there
                    if m.get_type() == "SETUP_SIGNING":  # the link's own business: it owns the key
                        severity, text = self.signing.setup(m, peer, self.sysid)
                        if text:
                            self.statustext(severity, text)
                        continue
                    msgs.append(m)
        return msgs

    def statustext(self, severity: int, text: str) -> None:
        """STATUSTEXT; a text longer than one message's 50 characters goes out in MAVLink 2 chunks
        (same id, chunk_seq 0, 1, ...; the last chunk shorter than 50, an empty one if need be), which
        QGroundControl and MAVSDK join; a reason is never cut short."""
        data = text.encode()[:STATUSTEXT_MAX]
        if len(data) <= STATUSTEXT_LEN:
            self.send(mavlink.MAVLink_statustext_message(severity, data, 0, 0))
            return
        self._statustext_id = self._statustext_id % 65535 + 1
        chunks = [data[i:i + STATUSTEXT_LEN] for i in range(0, len(data), STATUSTEXT_LEN)]
        if len(chunks[-1]) == STATUSTEXT_LEN:
            chunks.append(b"")
        for seq, chunk in enumerate(chunks):
            self.send(mavlink.MAVLink_statustext_message(severity, chunk, self._statustext_id, seq))

    def close(self) -> None:
        for t in self.transports:
            t.close()
        if self.tlog is not None:
            self.tlog.close()


def _clear(parser: Any) -> None:
    """Forget a pymavlink parser's partial frame: the state of a freshly made one, without making one."""
    parser.buf = bytearray()
    parser.buf_index = 0
    parser.expected_length = mavlink.HEADER_LEN_V1 + 2
    parser.have_prefix_error = False
