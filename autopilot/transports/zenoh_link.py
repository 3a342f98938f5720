"""The autopilot's two links over the zenoh bus (keys: mavlink_dialect/zenoh_bus.py).

``ZenohGcsTransport`` (``--zenoh SPEC`` or ``--mavlink zenoh:SPEC``): every frame the ground-station
link sends is published on ``tri/<sysid>/mavlink/out``; frames are taken from ``tri/<sysid>/mavlink/in``
only, so a frame published on another vehicle's key never reaches this one (and one on ours that
names another target_system is refused by the handlers, as on UDP). A sample is a datagram: whole
frames, parsed on its own by the link, garbage dropped and counted there (SYS_STATUS.errors_comm).
A sample's attachment is the reply address of the station behind a bridge; ``send_to`` reaches that
station alone (``tri/<sysid>/mavlink/to/<bridge>``), which is how an ArduPilot-speaking MAVProxy behind
a bridge gets its own HEARTBEAT. A station with no reply address gets what everyone gets. Input is
bounded (MAX_QUEUED samples between two ticks; beyond that the oldest are dropped and counted).
The bus being down (a router restart) loses nothing but the frames published meanwhile.

``ZenohSimTransport`` (``--sim zenoh:SPEC``): the sim link. Frames from the simulator on
``tri/<sysid>/sim/sensors``, ours on ``tri/<sysid>/sim/actuators`` (reliable, in order, blocking
rather than dropping when zenoh's queue is full: a lost frame would cost lockstep a resend). zenoh
has no connection, so each side holds a liveliness token (``tri/<sysid>/sim/alive/<who>``) and
watches the other's: the simulator's token vanishing (its session closed, it was killed, or the
router between us went away) is the link closing, raised as ``LinkLost`` as a TCP EOF would be.
"""

from __future__ import annotations

import threading
from typing import Any

from autopilot.transports.base import CLOSED, RESET, LinkLost, Peer, Unreachable
from mavlink_dialect import zenoh_bus as zb

EVERYONE: Peer = ("zenoh", 0)
MAX_QUEUED = 4096


class ZenohGcsTransport:
    datagrams = True

    def __init__(self, bus: zb.Bus, sysid: int) -> None:
        self.bus = bus
        self.sysid = sysid
        self.name = f"zenoh:{bus.spec}"
        self.inbox = zb.Inbox(maxlen=MAX_QUEUED)
        self.rx_samples = 0
        self._out = bus.publisher(zb.mavlink_out(sysid))
        self._to: dict[str, zb.BusPublisher] = {}
        bus.subscribe(zb.mavlink_in(sysid), self._on_sample)

    def _on_sample(self, sample: Any) -> None:  # a zenoh thread
        self.inbox.push((sample.payload.to_bytes(), zb.attachment_text(sample)))

    @property
    def dropped(self) -> int:
        """Samples lost: published while the bus was down, or queued beyond MAX_QUEUED."""
        return self._out.dropped + self.inbox.overflow + sum(p.dropped for p in self._to.values())

    def receive(self) -> list[tuple[bytes, Peer]]:
        out = []
        for data, reply_to in self.inbox.drain():
            self.rx_samples += 1
            out.append((data, (reply_to, 0) if _addressable(reply_to) else EVERYONE))
        return out

    def wait(self, timeout_s: float) -> bool:
        return self.inbox.wait(timeout_s)

    def send(self, data: bytes, exclude: frozenset[Peer] | set[Peer] = frozenset()) -> None:
        skip = sorted(p[0] for p in exclude if _addressable(p[0]))
        self._out.put(data, attachment="x=" + ",".join(skip) if skip else None)

    def send_to(self, peer: Peer, data: bytes) -> None:
        address = peer[0]
        if not _addressable(address):
            return  # not excluded from send() either: it got the frame everyone got
        bridge = address.split(".", 1)[0]
        pub = self._to.get(bridge)
        if pub is None:
            if len(self._to) >= 16:  # bounded: made-up bridge names cannot grow it
                return
            pub = self._to[bridge] = self.bus.publisher(zb.mavlink_to(self.sysid, bridge))
        pub.put(data, attachment=address)

    def close(self) -> None:
        """The session is the process's (Buses): closed there, with every declaration."""


def _addressable(address: str) -> bool:
    """A bridge's reply address: "<bridge>.<n>", both parts usable in a key."""
    bridge, dot, n = address.partition(".")
    return bool(dot) and n.isdigit() and bridge.isalnum() and len(bridge) <= 32


class ZenohSimTransport:
    datagrams = True

    def __init__(self, bus: zb.Bus, sysid: int, connect_timeout_s: float = 20.0) -> None:
        self.bus = bus
        self.name = f"zenoh:{bus.spec} ({zb.sim_sensors(sysid).rsplit('/', 1)[0]})"
        self.inbox = zb.Inbox()
        self._sim_alive = threading.Event()
        self._sim_gone = False
        self._out = bus.publisher(zb.sim_actuators(sysid), express=True, block=True)
        self._declared = [bus.subscribe(zb.sim_sensors(sysid), self._on_sample),
                          bus.watch_liveliness(zb.sim_alive(sysid, "simulator"), self._on_token),
                          bus.token(zb.sim_alive(sysid, "autopilot"))]  # last: once we can hear, be seen
        if not self._sim_alive.wait(connect_timeout_s):
            self.close()
            raise Unreachable(f"no simulator on the bus (no token {zb.sim_alive(sysid, 'simulator')} "
                              f"within {connect_timeout_s:g} s)")

    def _on_sample(self, sample: Any) -> None:  # a zenoh thread
        self.inbox.push(sample.payload.to_bytes())

    def _on_token(self, key: str, alive: bool) -> None:  # a zenoh thread
        if alive:
            self._sim_alive.set()
        elif self._sim_alive.is_set():
            self._sim_gone = True
            self.inbox.wake()

    def _check(self, op: str) -> None:
        if self._sim_gone:
            if self.bus.mode == "client" and not self.bus.connected:  # through a router, and it is gone
                raise LinkLost(RESET, f"the zenoh router went away ({op})")
            raise LinkLost(CLOSED, f"the simulator left the bus (its liveliness token is gone, {op})")

    def wait(self, timeout_s: float) -> bool:
        return self.inbox.wait(timeout_s)

    def receive(self) -> list[tuple[bytes, Peer]]:
        items = self.inbox.drain()
        if not items:
            self._check("on recv")
        return [(data, EVERYONE) for data in items]

    def send(self, data: bytes) -> None:
        self._check("on send")
        if not self._out.put(data):
            raise LinkLost(RESET, "the zenoh session refused the frame (closed)")

    def close(self) -> None:
        """Withdraw from the bus (the token first: the simulator sees us leave); the session is the process's."""
        for d in reversed(self._declared):
            d.undeclare()
        self._out.undeclare()

