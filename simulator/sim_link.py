"""The simulator's side of the sim link: a byte transport plus MAVLink framing.

``SimTransport`` is the one small interface a transport implements (the TCP server here, the
zenoh bus in simulator/zenoh_link.py; tri-sim --link picks one): wait for a peer, send bytes,
receive bytes with a timeout, close. ``SimLink``
frames MAVLink 2 on top of any transport with the dialect's parser, drops and counts
malformed frames, and never raises on input.
"""

from __future__ import annotations

import os
import select
import socket
from collections.abc import Callable, Sequence
from time import perf_counter
from typing import Any, Protocol

from mavlink_dialect import mavlink, new_mav
from mavlink_dialect.fast_packer import FramePacker
from mavlink_dialect.fast_parser import FastParser
from mavlink_dialect.period_costs import PeriodCosts

RECV_BYTES = 65536
SIM_SYSTEM_ID = 1
SIM_COMPONENT_ID = 25

Log = Callable[[str], None]


class SimTransport(Protocol):
    description: str  # e.g. "tcp:127.0.0.1:4560"

    @property
    def connected(self) -> bool: ...

    def wait_for_peer(self, timeout_s: float) -> bool:
        """True once a peer is connected (returns at once if one is); False on timeout."""
        ...

    def send(self, data: bytes) -> bool:
        """Send all of ``data``; False (and disconnected) if the peer is gone."""
        ...

    def recv(self, timeout_s: float) -> bytes | None:
        """Bytes received within ``timeout_s`` (b"" if none); None if the peer is gone."""
        ...

    def close(self) -> None: ...


class TcpServerTransport:
    """Listens on host:port (0 = ephemeral) and serves one peer at a time, as PX4's TCP 4560."""

    def __init__(self, host: str, port: int, log: Log, listener: socket.socket | None = None) -> None:
        self._log = log
        if listener is None:
            listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            listener.bind((host, port))
            listener.listen(1)
        self._listener = listener
        self.host, self.port = self._listener.getsockname()[:2]
        self.description = f"tcp:{self.host}:{self.port}"
        self._peer: socket.socket | None = None
        # recv polls this long, yielding the core between polls, before it sleeps: waking from a sleep
        # costs some 40-90 µs on each side of a period's round trip (lockstep at --speed max sets it)
        self.spin_s = 0.0

    @classmethod
    def from_listening_fd(cls, fd: int, log: Log) -> TcpServerTransport:
        """Serve a socket our parent bound and put in the listening state (tri-sil's parallel start)."""
        listener = socket.socket(fileno=fd)
        if listener.type != socket.SOCK_STREAM or not listener.getsockopt(socket.SOL_SOCKET, socket.SO_ACCEPTCONN):
            listener.detach()
            raise OSError("expected a listening TCP socket")
        return cls("", 0, log, listener)

    @property
    def connected(self) -> bool:
        return self._peer is not None

    def wait_for_peer(self, timeout_s: float) -> bool:
        if self._peer is not None:
            return True
        ready, _, _ = select.select([self._listener], [], [], max(0.0, timeout_s))
        if not ready:
            return False
        conn, addr = self._listener.accept()
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        conn.setblocking(True)
        self._peer = conn
        self._log(f"autopilot connected from {addr[0]}:{addr[1]}")
        return True

    def _drop(self, why: str) -> None:
        if self._peer is not None:
            try:
                self._peer.close()
            finally:
                self._peer = None
            self._log(f"autopilot disconnected ({why}); state frozen, waiting for a new connection")

    def _refuse_extra_peers(self) -> None:
        ready, _, _ = select.select([self._listener], [], [], 0.0)
        if ready:
            conn, addr = self._listener.accept()
            conn.close()
            self._log(f"refused a second connection from {addr[0]}:{addr[1]} (one autopilot at a time)")

    def send(self, data: bytes) -> bool:
        if self._peer is None:
            return False
        try:
            self._peer.sendall(data)
            return True
        except OSError as e:
            self._drop(str(e) or type(e).__name__)
            return False

    def recv(self, timeout_s: float) -> bytes | None:
        peer = self._peer
        if peer is None:
            return None
        if self.spin_s > 0.0:
            end = perf_counter() + min(self.spin_s, timeout_s)
            while not select.select([peer], [], [], 0.0)[0] and perf_counter() < end:
                os.sched_yield()  # a process that shares our core (the ground station, the autopilot) runs
        ready, _, _ = select.select([peer, self._listener], [], [], max(0.0, timeout_s))
        if self._listener in ready:
            self._refuse_extra_peers()
        if peer not in ready:
            return b""
        try:
            data = peer.recv(RECV_BYTES)
        except OSError as e:
            self._drop(str(e) or type(e).__name__)
            return None
        if not data:
            self._drop("closed by peer")
            return None
        return data

    def close(self) -> None:
        if self._peer is not None:
            try:
                self._peer.close()
            finally:
                self._peer = None
        self._listener.close()


def _new_parser() -> FastParser:
    """The autopilot's answer every period takes the lean decode path; the rest, pymavlink's."""
    return FastParser([mavlink.MAVLink_hil_actuator_controls_message], new_mav(SIM_SYSTEM_ID, SIM_COMPONENT_ID))


class SimLink:
    """MAVLink 2 framing over a SimTransport; source ids 1/25."""

    def __init__(self, transport: SimTransport) -> None:
        self.transport = transport
        self._tx = FramePacker(SIM_SYSTEM_ID, SIM_COMPONENT_ID)  # pymavlink's bytes, a fifth of its time
        self._rx = _new_parser()
        self.bad_frames = 0
        self.frames_received = 0
        self.costs: PeriodCosts | None = None  # the loop's, to tell waiting from decoding

    @property
    def connected(self) -> bool:
        return self.transport.connected

    def wait_for_peer(self, timeout_s: float) -> bool:
        was = self.transport.connected
        ok = self.transport.wait_for_peer(timeout_s)
        if ok and not was:
            # a new peer: forget any half frame of the old one
            self._rx = _new_parser()
        return ok

    def spin(self, spin_s: float) -> None:
        """Poll for up to spin_s before sleeping in receive, where the transport can (TCP)."""
        if hasattr(self.transport, "spin_s"):
            self.transport.spin_s = spin_s

    def pack_fields(self, cls: Any, *args: Any) -> bytes:
        """pack(cls(*args)) without making the message (the lockstep batch, every period)."""
        return self._tx.pack_fields(cls, *args)

    def send_frames(self, frames: Sequence[bytes]) -> bool:
        return self.transport.send(b"".join(frames))

    def receive(self, timeout_s: float) -> list[Any] | None:
        """Decoded messages (possibly none) within ``timeout_s``; None if the peer is gone.

        Bad CRCs, unknown ids and garbage come back from the robust parser as BAD_DATA /
        UNKNOWN pseudo-messages: they are counted and dropped here.
        """
        data = self.transport.recv(timeout_s)
        costs = self.costs
        if costs is not None:
            costs.lap("wait")
        if data is None:
            return None
        if not data:
            return []
        try:
            msgs = self._rx.parse_buffer(data) or []
            if costs is not None:
                costs.lap("decode")
        except Exception:  # the parser must never take the loop down; resynchronise from scratch
            self.bad_frames += 1
            self._rx = _new_parser()
            return []
        good = []
        for m in msgs:
            kind = m.get_type()
            if kind == "BAD_DATA" or kind.startswith("UNKNOWN"):
                self.bad_frames += 1
            else:
                good.append(m)
        self.frames_received += len(good)
        return good

    def close(self) -> None:
        self.transport.close()


def write_port_file(path: str, port: int) -> None:
    """Write the port atomically, so a reader never sees a partial number."""
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as f:
        f.write(f"{port}\n")
    os.replace(tmp, path)
