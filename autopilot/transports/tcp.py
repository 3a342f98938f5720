"""TCP, both ways a link uses it.

``TcpClientTransport`` (``tcp:HOST:PORT``): the sim link's autopilot side, as PX4 connects to the
simulator's TCP 4560. TCP_NODELAY; one peer, so its loss is raised (``LinkLost``): ``reset``
(ConnectionResetError, BrokenPipeError or any socket error on recv or send: a killed simulator often
ends this way, its unread input turning the close into an RST), ``closed`` (recv returns b"": EOF),
``silent`` on send when the peer stopped reading and both buffers are full. Non-blocking: every wait is
a bounded poll (``wait``).

``TcpServerTransport`` (``tcpin:HOST:PORT``): the ground-station link served on TCP (MAVProxy's
``--master tcp:HOST:PORT``, QGroundControl's TCP link). Any number of stations connect and leave; a
station that stops reading is dropped once MAX_PENDING bytes wait for it, never blocking the loop.
"""

from __future__ import annotations

import contextlib
import os
import select
import socket
import time

from autopilot.transports.base import CLOSED, RESET, SILENT, LinkLost, Peer, Unreachable

RECV_BYTES = 65536


class TcpClientTransport:
    datagrams = False

    def __init__(self, host: str, port: int, connect_timeout_s: float = 20.0, peer_name: str = "the peer") -> None:
        self.name = f"tcp:{host}:{port}"
        self.peer_name = peer_name
        deadline = time.monotonic() + connect_timeout_s
        while True:
            try:
                self.sock = socket.create_connection((host, port), timeout=2.0)
                break
            except OSError as e:
                if time.monotonic() > deadline:
                    raise Unreachable(f"{e}") from e
                time.sleep(0.1)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock.setblocking(False)
        self._poll = select.poll()
        self._poll.register(self.sock, select.POLLIN)
        self._peer: Peer = (host, port)

    def wait(self, timeout_s: float, spin_s: float = 0.0) -> bool:
        """Until data is here or timeout_s passed; polling for the first spin_s (yielding the core between
        polls) instead of sleeping: a sleeping process takes 40-90 µs to wake on this kind of machine."""
        if spin_s > 0.0:
            end = time.perf_counter() + min(spin_s, timeout_s)
            poll = self._poll.poll
            while time.perf_counter() < end:
                if poll(0):
                    return True
                os.sched_yield()
        return bool(self._poll.poll(max(0.0, timeout_s) * 1000.0))

    def receive(self) -> list[tuple[bytes, Peer]]:
        try:
            data = self.sock.recv(RECV_BYTES)
        except (BlockingIOError, InterruptedError):
            return []
        except OSError as e:  # ConnectionResetError and the like
            raise LinkLost(RESET, f"connection reset ({type(e).__name__} on recv)") from e
        if not data:
            raise LinkLost(CLOSED, f"{self.peer_name} closed the connection (EOF)")
        return [(data, self._peer)]

    def send(self, data: bytes) -> None:
        try:
            self.sock.sendall(data)
        except BlockingIOError as e:  # its receive buffer and our send buffer are full
            raise LinkLost(SILENT, f"{self.peer_name} stopped reading (send buffer full)") from e
        except OSError as e:  # BrokenPipeError, ConnectionResetError
            raise LinkLost(RESET, f"connection reset ({type(e).__name__} on send)") from e

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self.sock.close()


class TcpServerTransport:
    MAX_CLIENTS = 8
    MAX_PENDING = 1 << 20  # bytes queued for one station before it is dropped
    datagrams = False

    def __init__(self, host: str, port: int, name: str | None = None) -> None:
        self._listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._listener.bind((host, port))
        self._listener.listen(self.MAX_CLIENTS)
        self._listener.setblocking(False)
        self.local_port = int(self._listener.getsockname()[1])
        self.name = name or f"tcpin:{host}:{port}"
        self._clients: dict[Peer, socket.socket] = {}
        self._pending: dict[Peer, bytearray] = {}
        self.dropped_clients = 0

    def _accept(self) -> None:
        while True:
            try:
                conn, addr = self._listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            if len(self._clients) >= self.MAX_CLIENTS:
                conn.close()
                self.dropped_clients += 1
                continue
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            conn.setblocking(False)
            peer = (str(addr[0]), int(addr[1]))
            self._clients[peer] = conn
            self._pending[peer] = bytearray()

    def _drop(self, peer: Peer) -> None:
        conn = self._clients.pop(peer, None)
        self._pending.pop(peer, None)
        if conn is not None:
            with contextlib.suppress(OSError):
                conn.close()

    @property
    def peers(self) -> list[Peer]:
        return list(self._clients)

    def wait(self, timeout_s: float) -> bool:
        ready, _, _ = select.select([self._listener, *self._clients.values()], [], [], max(0.0, timeout_s))
        return bool(ready)

    def receive(self) -> list[tuple[bytes, Peer]]:
        self._accept()
        out = []
        for peer, conn in list(self._clients.items()):
            try:
                data = conn.recv(RECV_BYTES)
            except (BlockingIOError, InterruptedError):
                continue
            except OSError:
                self._drop(peer)
                continue
            if not data:
                self._drop(peer)
                continue
            out.append((data, peer))
        return out

    def send(self, data: bytes, exclude: frozenset[Peer] | set[Peer] = frozenset()) -> None:
        for peer in list(self._clients):
            if peer not in exclude:
                self.send_to(peer, data)

    def send_to(self, peer: Peer, data: bytes) -> None:
        conn = self._clients.get(peer)
        if conn is None:
            return
        pending = self._pending[peer]
        pending += data
        try:
            sent = conn.send(pending)
        except (BlockingIOError, InterruptedError):
            sent = 0
        except OSError:
            self._drop(peer)
            return
        del pending[:sent]
        if len(pending) > self.MAX_PENDING:  # a station that stopped reading: let it go
            self._drop(peer)
            self.dropped_clients += 1

    def close(self) -> None:
        for peer in list(self._clients):
            self._drop(peer)
        with contextlib.suppress(OSError):
            self._listener.close()
