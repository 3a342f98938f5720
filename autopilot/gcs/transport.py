"""Byte transports behind one small interface, so UDP, TCP and (later) zenoh are interchangeable.

A transport moves whole datagrams or stream chunks; MAVLink framing is the caller's job
(one parser per peer, because a stream may split frames).
"""

from __future__ import annotations

import socket
from typing import Protocol

Peer = tuple[str, int]


class Transport(Protocol):
    name: str

    def receive(self) -> list[tuple[bytes, Peer]]: ...

    def send(self, data: bytes) -> None: ...

    def close(self) -> None: ...


class UdpTransport:
    """PX4-SITL style UDP: bound locally, sends to fixed targets and to every peer that wrote to it."""

    MAX_PEERS = 16

    def __init__(self, bind: Peer, targets: list[Peer], name: str = "udp") -> None:
        self.name = name
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(bind)
        self.sock.setblocking(False)
        self.targets: list[Peer] = list(targets)
        self.peers: list[Peer] = []
        self.send_errors = 0

    @property
    def local_port(self) -> int:
        return int(self.sock.getsockname()[1])

    def receive(self) -> list[tuple[bytes, Peer]]:
        out = []
        for _ in range(256):  # bounded: a flood cannot starve the control loop
            try:
                data, peer = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # e.g. ICMP port unreachable surfaced on Linux
                continue
            if peer not in self.peers and peer not in self.targets and len(self.peers) < self.MAX_PEERS:
                self.peers.append(peer)
            out.append((data, peer))
        return out

    def send(self, data: bytes) -> None:
        for peer in self.targets + self.peers:
            try:
                self.sock.sendto(data, peer)
            except OSError:
                self.send_errors += 1

    def close(self) -> None:
        self.sock.close()


def parse_endpoint(spec: str, default_bind_port: int) -> UdpTransport:
    """'udpout:HOST:PORT' sends there from an ephemeral port; 'udpin:HOST:PORT' listens there."""
    kind, _, rest = spec.partition(":")
    host, _, port_s = rest.rpartition(":")
    if kind not in ("udpin", "udpout") or not host or not port_s.isdigit():
        raise ValueError(f"bad endpoint {spec!r}: expected udpin:HOST:PORT or udpout:HOST:PORT")
    port = int(port_s)
    if kind == "udpin":
        return UdpTransport((host, port), [], name=spec)
    return UdpTransport(("127.0.0.1", default_bind_port), [(host, port)], name=spec)
