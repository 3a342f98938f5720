"""The transport interface: whole datagrams or stream chunks in, bytes out; MAVLink framing is the caller's.

A transport says which it carries (``datagrams``). On a datagram transport (UDP, zenoh: one sample is
one publication of whole frames) each item received holds whole frames, so a partial frame at its end
is garbage; on a stream (TCP) a frame may be split across reads and the caller keeps one parser per
peer. ``receive`` never blocks; ``wait`` blocks until something may be there (or the time is up), so a
loop that has nothing else to do (the sim link in lockstep) can sleep on the link, whatever it is.

A transport with one peer it cannot do without (the sim link's TCP connection, its zenoh counterpart)
raises ``LinkLost`` from receive or send when that peer is gone, with the cause; one that serves any
number of ground stations (UDP, a TCP server, the zenoh bus) never does: stations come and go.
A transport that can address one peer has ``send(data, exclude=...)`` and ``send_to(peer, data)``
(a HEARTBEAT variant for one station, autopilot/gcs/link.py).
"""

from __future__ import annotations

from typing import Protocol

Peer = tuple[str, int]  # an address: (host, port) on IP, (reply address, 0) on the zenoh bus

RESET, CLOSED, SILENT, GARBAGE = "reset", "closed", "silent", "garbage"


class Transport(Protocol):
    name: str
    datagrams: bool  # True: every item from receive() is one datagram (whole frames); False: a stream

    def receive(self) -> list[tuple[bytes, Peer]]: ...

    def wait(self, timeout_s: float) -> bool:
        """Block until data may be there (True) or timeout_s passes (False)."""
        ...

    def send(self, data: bytes) -> None: ...

    def close(self) -> None: ...


class LinkLost(ConnectionError):
    """The one peer of a connected transport is gone. ``cause``: RESET, CLOSED, SILENT (it stopped
    reading) or GARBAGE (set by the caller that parses); ``reason``: why, for people."""

    def __init__(self, cause: str, reason: str) -> None:
        super().__init__(reason)
        self.cause = cause
        self.reason = reason


class Unreachable(ConnectionError):
    """The peer could not be reached when the transport was made."""
