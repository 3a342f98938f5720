"""PX4-SITL style UDP for the ground-station link: bound locally, sends to fixed targets and to
every peer that wrote to it (at most MAX_PEERS learnt, so a flood of source ports costs nothing).

Between ``begin_batch()`` and ``flush()`` the frames for one peer are gathered into datagrams of
at most MAX_DATAGRAM bytes, in order, as PX4's mavlink module fills one datagram per loop: a
datagram of whole frames is what every ground station parses (MAVLink over UDP), and one sendto
instead of several saves tens of µs each on the loop (waking the receiver is the costly part)."""

from __future__ import annotations

import select
import socket

from autopilot.transports.base import Peer

MAX_DATAGRAM = 1400  # bytes of frames in one datagram: within an Ethernet MTU, so never fragmented


class UdpTransport:
    MAX_PEERS = 16
    datagrams = True

    def __init__(self, bind: Peer, targets: list[Peer], name: str = "udp") -> None:
        self.name = name
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(bind)
        self.sock.setblocking(False)
        self._poll = select.poll()  # asked before each drain: an empty recvfrom raises (2.2 µs here, a poll 1.1 µs)
        self._poll.register(self.sock, select.POLLIN)
        self.targets: list[Peer] = list(targets)
        self.peers: list[Peer] = []
        self.send_errors = 0
        self.datagrams_sent = 0
        self._batch: dict[Peer, bytearray] | None = None  # frames waiting per peer, between begin and flush

    @property
    def local_port(self) -> int:
        return int(self.sock.getsockname()[1])

    def receive(self) -> list[tuple[bytes, Peer]]:
        out: list[tuple[bytes, Peer]] = []
        if not self._poll.poll(0):  # the usual period: nothing from any station
            return out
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

    def wait(self, timeout_s: float) -> bool:
        ready, _, _ = select.select([self.sock], [], [], max(0.0, timeout_s))
        return bool(ready)

    def send(self, data: bytes, exclude: frozenset[Peer] | set[Peer] = frozenset()) -> None:
        """To every target and learnt peer (but those in exclude, which get a variant: send_to)."""
        for peer in self.targets + self.peers:
            if peer in exclude:
                continue
            self.send_to(peer, data)

    def send_to(self, peer: Peer, data: bytes) -> None:
        batch = self._batch
        if batch is None:
            self._sendto(peer, data)
            return
        waiting = batch.get(peer)
        if waiting is None:
            batch[peer] = bytearray(data)
        elif len(waiting) + len(data) > MAX_DATAGRAM:
            self._sendto(peer, bytes(waiting))
            batch[peer] = bytearray(data)
        else:
            waiting += data

    def begin_batch(self) -> None:
        if self._batch is None:
            self._batch = {}

    def flush(self) -> None:
        batch, self._batch = self._batch, None
        for peer, waiting in (batch or {}).items():
            self._sendto(peer, bytes(waiting))

    def _sendto(self, peer: Peer, data: bytes) -> None:
        try:
            self.sock.sendto(data, peer)
            self.datagrams_sent += 1
        except OSError:
            self.send_errors += 1

    def close(self) -> None:
        self.flush()
        self.sock.close()
