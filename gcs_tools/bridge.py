"""``tri-gcs bridge``: ground stations on UDP, vehicles on the zenoh bus, so QGroundControl, MAVProxy or
MAVSDK on one host fly vehicles on others, across a router, unmodified.

    tri-gcs bridge --zenoh tcp/ROUTER:7447                 # every vehicle, sent to 127.0.0.1:14550 and :14540
    tri-gcs bridge --zenoh tcp/ROUTER:7447 --sysid 2       # one vehicle (repeatable)
    tri-gcs bridge --zenoh tcp/ROUTER:7447 --udp udpin:0.0.0.0:14550   # stations write to us first

The UDP side behaves as a PX4 SITL vehicle does (``udpout:HOST:PORT``: send there, answer whoever
writes; ``udpin:HOST:PORT``: listen, answer whoever writes), so a station needs no setting it would not
need for PX4. Every vehicle keeps its own sysid: frames are relayed as they are (signatures included,
so signing works end to end and the bridge needs no key).

* bus -> UDP: every sample on ``tri/<sysid>/mavlink/out`` (of the vehicles chosen) goes to every
  station, except those the attachment ``x=...`` excludes; those get their own frame from
  ``tri/<sysid>/mavlink/to/<this bridge>`` (an ArduPilot-speaking MAVProxy's HEARTBEAT). Sent from
  zenoh's callback thread, straight to the socket: no hop through the main loop.
* UDP -> bus: each datagram is parsed on its own (a frame cut off at its end is dropped, as the
  vehicles do); each frame goes to the vehicle its target_system names (``tri/<n>/mavlink/in``), or,
  for target 0 and for messages without one (a station's HEARTBEAT), to every vehicle heard so far
  (and every one chosen by --sysid). A target the bridge does not serve, and garbage, are dropped and
  counted. The attachment is the station's reply address, ``<bridge>.<n>``. These are published
  reliably (blocking for room rather than dropping): a station's frames are few, and each counts.

SIGINT / SIGTERM: the session is closed, the counts printed, exit 0. The summary line counts frames
each way, garbage, and frames for vehicles not served.
"""

from __future__ import annotations

import argparse
import contextlib
import secrets
import select
import socket
import sys
import threading
import time
from typing import Any

from gcs_tools.bus_session import stop_on_signals
from mavlink_dialect import mavlink, new_mav
from mavlink_dialect import zenoh_bus as zb

DEFAULT_UDP = ["udpout:127.0.0.1:14550", "udpout:127.0.0.1:14540"]
MAX_STATIONS = 32
Station = tuple[int, tuple[str, int]]  # (socket index, (host, port))


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    b = sub.add_parser("bridge", help="relay UDP ground stations to vehicles on the zenoh bus")
    b.add_argument("--zenoh", default="tcp/127.0.0.1:7447", metavar="SPEC",
                   help="the bus: a router's tcp/HOST:PORT (default tcp/127.0.0.1:7447), peer:, listen:, config:")
    b.add_argument("--udp", action="append", default=None, metavar="ENDPOINT",
                   help="udpout:HOST:PORT or udpin:HOST:PORT (repeatable; default: send to 127.0.0.1:14550 "
                        "and :14540, as PX4 SITL does)")
    b.add_argument("--sysid", type=int, action="append", default=None,
                   help="relay this vehicle only (repeatable; default: every vehicle on the bus)")
    b.add_argument("--seconds", type=float, default=None, help="stop after this long (default: until Ctrl-C)")


def _udp_socket(spec: str) -> tuple[socket.socket, list[tuple[str, int]]]:
    kind, _, rest = spec.partition(":")
    host, _, port = rest.rpartition(":")
    if kind not in ("udpin", "udpout") or not host or not port.isdigit():
        raise ValueError(f"bad --udp {spec!r}: expected udpin:HOST:PORT or udpout:HOST:PORT")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    if kind == "udpin":
        sock.bind((host, int(port)))
        targets = []
    else:
        sock.bind(("127.0.0.1" if host in ("127.0.0.1", "localhost") else "0.0.0.0", 0))
        targets = [(socket.gethostbyname(host), int(port))]
    sock.setblocking(False)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    return sock, targets


class Bridge:
    def __init__(self, bus: zb.Bus, udp_specs: list[str], sysids: list[int] | None = None) -> None:
        self.bus = bus
        self.id = secrets.token_hex(4)
        self.sockets: list[socket.socket] = []
        self._lock = threading.Lock()
        self._address: dict[Station, str] = {}
        self._stations: tuple[tuple[str, int, tuple[str, int]], ...] = ()  # (address, socket index, peer)
        for i, spec in enumerate(udp_specs):
            sock, targets = _udp_socket(spec)
            self.sockets.append(sock)
            for peer in targets:
                self._learn((i, peer))
        self.only = None if sysids is None else set(sysids)
        self.vehicles: set[int] = set(self.only or ())
        self.to_udp = self.to_bus = self.garbage = self.not_served = self.send_errors = 0
        self._in: dict[int, zb.BusPublisher] = {}
        self._parser = new_mav(255, 0)
        for n in sorted(self.only) if self.only else ["*"]:
            key = zb.ALL_MAVLINK_OUT if n == "*" else zb.mavlink_out(int(n))
            bus.subscribe(key, self._from_vehicle)
        bus.subscribe(zb.mavlink_to("*", self.id), self._to_one)

    # --- bus -> UDP (zenoh's threads) ---------------------------------------------------------

    def _from_vehicle(self, sample: Any) -> None:
        sysid = zb.sysid_of(str(sample.key_expr))
        if sysid is not None and sysid not in self.vehicles:
            with self._lock:
                self.vehicles = self.vehicles | {sysid}
        data = sample.payload.to_bytes()
        note = zb.attachment_text(sample)
        skip = set(note[2:].split(",")) if note.startswith("x=") else set()
        for address, i, peer in self._stations:
            if address not in skip:
                self._sendto(i, peer, data)

    def _to_one(self, sample: Any) -> None:
        address = zb.attachment_text(sample)
        for a, i, peer in self._stations:
            if a == address:
                self._sendto(i, peer, sample.payload.to_bytes())

    def _sendto(self, i: int, peer: tuple[str, int], data: bytes) -> None:
        try:
            self.sockets[i].sendto(data, peer)
            self.to_udp += 1
        except OSError:  # nobody listening there (yet): ICMP port unreachable, and the like
            self.send_errors += 1

    # --- UDP -> bus (the main thread) ---------------------------------------------------------

    def _learn(self, station: Station) -> str | None:
        address = self._address.get(station)
        if address is None and len(self._address) < MAX_STATIONS:
            address = self._address[station] = f"{self.id}.{len(self._address)}"
            with self._lock:
                self._stations = (*self._stations, (address, station[0], station[1]))
        return address

    def _publisher(self, sysid: int) -> zb.BusPublisher:
        pub = self._in.get(sysid)
        if pub is None:
            # block, not drop: a station's frames are few and each counts (a command, a mission item, a
            # setpoint); a drop-mode publisher loses whole bursts when zenoh's sender thread is starved
            # of CPU, while put() still reports them sent. A put waits at most zenoh's
            # congestion_control.block.wait_before_close (5 s) for a congested router, which then closes
            # the link (reopened by the Bus); meanwhile the stations' sockets are not read
            pub = self._in[sysid] = self.bus.publisher(zb.mavlink_in(sysid), block=True)
        return pub

    def from_station(self, i: int, peer: tuple[str, int], data: bytes) -> None:
        address = self._learn((i, peer))
        try:
            msgs = self._parser.parse_buffer(data) or []
        except Exception:  # pymavlink raises on some malformed input even when robust
            msgs = []
            self.garbage += 1
        if self._parser.buf_len():  # a frame cut off at the datagram's end
            self.garbage += 1
            _clear(self._parser)
        out: dict[int, bytearray] = {}
        for m in msgs:
            if m.get_type() == "BAD_DATA":
                self.garbage += 1
                continue
            target = int(getattr(m, "target_system", 0) or 0)
            if target == 0:
                dests = sorted(self.vehicles)
            elif self.only is None or target in self.only:
                dests = [target] if 1 <= target <= zb.MAX_SYSID else []
            else:
                dests = []
            if not dests:
                self.not_served += 1
            for n in dests:
                out.setdefault(n, bytearray()).extend(m.get_msgbuf())
        for n, frames in out.items():
            if self._publisher(n).put(bytes(frames), attachment=address):
                self.to_bus += 1

    def pump(self, timeout_s: float) -> None:
        ready, _, _ = select.select(self.sockets, [], [], timeout_s)
        for sock in ready:
            i = self.sockets.index(sock)
            for _ in range(256):
                try:
                    data, peer = sock.recvfrom(65535)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    continue
                self.from_station(i, (str(peer[0]), int(peer[1])), data)

    def summary(self) -> str:
        return (f"tri-gcs bridge: vehicles {sorted(self.vehicles)}, frames to stations {self.to_udp}, "
                f"samples to vehicles {self.to_bus}, garbage {self.garbage}, for vehicles not served "
                f"{self.not_served}, stations {len(self._address)}")

    def close(self) -> None:
        for sock in self.sockets:
            with contextlib.suppress(OSError):
                sock.close()


def _clear(parser: Any) -> None:
    parser.buf = bytearray()
    parser.buf_index = 0
    parser.expected_length = mavlink.HEADER_LEN_V1 + 2
    parser.have_prefix_error = False


def run(args: argparse.Namespace) -> int:
    with stop_on_signals() as stop:
        return _run(args, stop)


def _run(args: argparse.Namespace, stop: threading.Event) -> int:
    def log(text: str) -> None:
        print(f"tri-gcs bridge: {text}", file=sys.stderr, flush=True)

    try:
        bus = zb.Bus(args.zenoh, log=log)
    except zb.BusError as e:
        print(f"tri-gcs bridge: {e}", file=sys.stderr)
        return 2
    bridge = None
    try:
        bridge = Bridge(bus, args.udp or DEFAULT_UDP, args.sysid)
        print(f"tri-gcs bridge: {bridge.id} on zenoh:{args.zenoh}, vehicles "
              f"{'all' if args.sysid is None else sorted(args.sysid)}, udp "
              + ", ".join(f"{spec} (port {s.getsockname()[1]})" for spec, s in zip(args.udp or DEFAULT_UDP,
                                                                                  bridge.sockets, strict=True)),
              flush=True)
        end = time.monotonic() + args.seconds if args.seconds is not None else None
        while not stop.is_set() and (end is None or time.monotonic() < end):
            bridge.pump(0.1)
    except (ValueError, OSError) as e:
        print(f"tri-gcs bridge: {e}", file=sys.stderr)
        return 2
    finally:
        bus.close()
        if bridge is not None:
            bridge.close()
            print(bridge.summary(), file=sys.stderr, flush=True)
    return 0
