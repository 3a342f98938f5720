"""The simulator's side of the sim link over the zenoh bus (``tri-sim --link zenoh:SPEC --sysid N``).

A ``SimTransport`` (simulator/sim_link.py) on the keys of mavlink_dialect/zenoh_bus.py: a period's
batch is one sample on ``tri/<N>/sim/sensors``; the autopilot's frames arrive on
``tri/<N>/sim/actuators``. zenoh has no connections, so "connected" means the autopilot's liveliness
token (``tri/<N>/sim/alive/autopilot``) is present; it vanishes when the autopilot's session closes,
when the autopilot dies, or when the router between us goes, and the link then behaves as a
closed TCP connection: the state is frozen until an autopilot comes back. The simulator's own token
is declared after its subscriber, so an autopilot that sees it can be heard. Samples are published
reliably, in order, blocking rather than dropping when zenoh's queue is full.

One autopilot at a time, as on TCP: a second token on the same key is reported, not served apart
(both would hear the same batch; give each vehicle its own --sysid).
"""

from __future__ import annotations

import threading
from typing import Any

from mavlink_dialect import zenoh_bus as zb

Log = Any  # Callable[[str], None]


class ZenohServerTransport:
    def __init__(self, spec: str, sysid: int, log: Log) -> None:
        self._log = log
        self.bus = zb.Bus(spec, log=log)
        self.sysid = sysid
        self.inbox = zb.Inbox()
        self._peers: set[str] = set()
        self._changed = threading.Event()
        self._connected = False
        self._pub = self.bus.publisher(zb.sim_sensors(sysid), express=True, block=True)
        self.bus.subscribe(zb.sim_actuators(sysid), self._on_sample)
        self.bus.watch_liveliness(zb.sim_alive(sysid, "autopilot"), self._on_token)
        self.bus.token(zb.sim_alive(sysid, "simulator"))
        where = spec
        if self.bus.mode == "listen":  # port 0 resolved: what an autopilot has to be given
            locators = self.bus.locators()
            if locators:
                where = "listen:" + ",".join(locators)
        self.description = f"zenoh:{where}"
        self.key = zb.sim_sensors(sysid).rsplit("/", 1)[0]

    def _on_sample(self, sample: Any) -> None:  # a zenoh thread
        self.inbox.push(sample.payload.to_bytes())

    def _on_token(self, key: str, alive: bool) -> None:  # a zenoh thread
        if alive:
            if self._peers:
                self._log(f"a second autopilot token on {key}: one autopilot per --sysid")
            self._peers.add(key)
        else:
            self._peers.discard(key)
        self._changed.set()
        self.inbox.wake()

    @property
    def connected(self) -> bool:
        now = bool(self._peers)
        if now != self._connected:
            self._connected = now
            if now:
                self.inbox.clear()  # whatever an earlier autopilot left is not for this one
                self._log(f"autopilot on the bus ({self.key})")
            else:
                self._log("autopilot left the bus; state frozen, waiting for it to come back")
        return now

    def wait_for_peer(self, timeout_s: float) -> bool:
        if self.connected:
            return True
        self._changed.clear()
        if self.connected:
            return True
        self._changed.wait(max(0.0, timeout_s))
        return self.connected

    def send(self, data: bytes) -> bool:
        if not self.connected:
            return False
        return self._pub.put(data)

    def recv(self, timeout_s: float) -> bytes | None:
        if not self.connected:
            return None
        self.inbox.wait(timeout_s)
        data = b"".join(self.inbox.drain())
        if not data and not self.connected:
            return None
        return data

    def close(self) -> None:
        self.bus.close()
