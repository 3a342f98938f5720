"""The zenoh bus: its key space, the endpoint strings that open a session, and a session that
outlives its router. Shared by the autopilot, the simulator and the ground-station tools, as the
rest of this package is: it is part of the wire contract, not of either process.

Key space (``<sysid>``: the vehicle's MAVLink system id, 1..255):

    tri/<sysid>/mavlink/out           every MAVLink 2 frame the vehicle sends; one sample holds whole frames
    tri/<sysid>/mavlink/in            frames for the vehicle (a bridge, or any publisher)
    tri/<sysid>/mavlink/to/<bridge>   a frame for one ground station behind one bridge (its HEARTBEAT in
                                      ArduPilot's mode numbers); the attachment names the station
    tri/<sysid>/state/<topic>         decoded state, JSON (keys and units: autopilot/gcs/bus_state.py)
    tri/<sysid>/sim/sensors           sim link, simulator -> autopilot: one period's batch, HIL_SENSOR last
    tri/<sysid>/sim/actuators         sim link, autopilot -> simulator: HIL_ACTUATOR_CONTROLS (and faults)
    tri/<sysid>/sim/alive/simulator   liveliness tokens: the sim link's "connection" (a token vanishes when
    tri/<sysid>/sim/alive/autopilot   its session closes or its link to the router breaks)

Attachments (UTF-8). On ``mavlink/in``: the sender's reply address ``<bridge>.<n>`` (n: one UDP client
of that bridge), so an answer meant for one station can reach it alone. On ``mavlink/out``:
``x=<addr>,<addr>``: the stations that get their own variant of this frame on ``mavlink/to`` instead.
A sample without an attachment is for, or from, everyone.

Endpoint strings (SPEC; written ``zenoh:SPEC`` where a transport is chosen by its endpoint):

    tcp/HOST:PORT[,LOCATOR...]    a client of the router(s) there: the usual way, everything through a router
    client:LOCATOR[,...]          the same, spelled out (any zenoh locator: tcp/, udp/, tls/, quic/ ...)
    peer:LOCATOR[,...]            peer mode, connecting to these (a router, or a peer that listens)
    listen:LOCATOR[,...]          peer mode, listening there (others connect to it; port 0: any free port)
    peer                          peer mode with zenoh's multicast scouting (one LAN, no router)
    config:PATH                   a zenoh JSON5 configuration file: anything else zenoh offers

Multicast scouting is off except for a bare ``peer``, so two runs on one machine never find each
other by accident. A client whose router is not up yet keeps retrying (``Bus``); what it publishes
meanwhile is dropped and counted. Once connected, zenoh itself reconnects after a router restart
and re-declares the subscriptions.

An open zenoh session keeps the interpreter alive (its runtime threads call back into Python):
``Bus.close`` undeclares everything declared through it and closes the session; every command
that opens one closes it in a ``finally``.
"""

from __future__ import annotations

import contextlib
import json
import threading
from collections import deque
from collections.abc import Callable
from typing import Any

import zenoh

PREFIX = "tri"
RETRY_S = 0.5
MAX_SYSID = 255
ADMIN_READ = {"enabled": True, "permissions": {"read": True, "write": False}}
# zenoh's own reconnection to a router that went away: every 0.25 s at first, then at most every 1 s
# (zenoh's default backs off to 4 s: a bridge would stay deaf for seconds after its router is back)
RECONNECT = {"period_init_ms": 250, "period_max_ms": 1000, "period_increase_factor": 1.5}

Log = Callable[[str], None]


class BusError(ValueError):
    """A bad endpoint string, or a session zenoh refused to open."""


# --- the key space ---------------------------------------------------------------------------

def _vehicle(sysid: int) -> str:
    if not 1 <= sysid <= MAX_SYSID:
        raise BusError(f"sysid {sysid} outside 1..{MAX_SYSID}")
    return f"{PREFIX}/{sysid}"


def mavlink_out(sysid: int) -> str:
    return f"{_vehicle(sysid)}/mavlink/out"


def mavlink_in(sysid: int) -> str:
    return f"{_vehicle(sysid)}/mavlink/in"


def mavlink_to(sysid: int | str, bridge: str) -> str:
    """Frames for the stations of one bridge; sysid "*" subscribes to every vehicle's."""
    base = f"{PREFIX}/*" if sysid == "*" else _vehicle(int(sysid))
    return f"{base}/mavlink/to/{bridge}"


def state_key(sysid: int, topic: str) -> str:
    return f"{_vehicle(sysid)}/state/{topic}"


def sim_sensors(sysid: int) -> str:
    return f"{_vehicle(sysid)}/sim/sensors"


def sim_actuators(sysid: int) -> str:
    return f"{_vehicle(sysid)}/sim/actuators"


def sim_alive(sysid: int, who: str) -> str:
    return f"{_vehicle(sysid)}/sim/alive/{who}"


ALL_MAVLINK_OUT = f"{PREFIX}/*/mavlink/out"
ALL_STATE = f"{PREFIX}/*/state/**"


def sysid_of(key: str) -> int | None:
    """The vehicle a key belongs to ("tri/3/state/pose" -> 3), None if it is not a vehicle's key."""
    parts = str(key).split("/")
    if len(parts) < 2 or parts[0] != PREFIX or not parts[1].isdigit():
        return None
    n = int(parts[1])
    return n if 1 <= n <= MAX_SYSID else None


# --- endpoint strings -> zenoh configuration -------------------------------------------------

def parse_spec(spec: str) -> tuple[str, dict[str, Any]]:
    """(mode, {json key: value}) for an endpoint string; raises BusError when it is not one."""
    spec = spec.strip()
    kind, sep, rest = spec.partition(":")
    if spec == "peer":
        return "peer", {"mode": "peer", "scouting/multicast/enabled": True}
    if kind == "config" and rest:
        return "config", {"__file__": rest}
    if sep and kind in ("client", "peer", "listen"):
        locators = _locators(rest, spec)
    elif "/" in spec and not sep or "/" in kind:  # a bare locator: tcp/host:port
        kind, locators = "client", _locators(spec, spec)
    else:
        raise BusError(f"bad zenoh endpoint {spec!r}: expected tcp/HOST:PORT, client:LOCATOR, peer:LOCATOR, "
                       "listen:LOCATOR, peer or config:PATH")
    base: dict[str, Any] = {"scouting/multicast/enabled": False, "scouting/delay": 0}
    if kind == "client":
        return "client", {**base, "mode": "client", "connect/endpoints": locators, "connect/retry": RECONNECT}
    if kind == "peer":
        return "peer", {**base, "mode": "peer", "connect/endpoints": locators, "listen/endpoints": [],
                        "connect/retry": RECONNECT}
    return "listen", {**base, "mode": "peer", "listen/endpoints": locators, "adminspace": ADMIN_READ}


def _locators(text: str, spec: str) -> list[str]:
    locs = [s.strip() for s in text.split(",") if s.strip()]
    for loc in locs:
        proto, _, addr = loc.partition("/")
        if not proto or not addr or ":" not in addr:
            raise BusError(f"bad zenoh locator {loc!r} in {spec!r}: expected PROTO/HOST:PORT, e.g. tcp/10.0.0.2:7447")
    if not locs:
        raise BusError(f"no locator in zenoh endpoint {spec!r}")
    return locs


def make_config(settings: dict[str, Any]) -> zenoh.Config:
    path = settings.get("__file__")
    if path is not None:
        try:
            return zenoh.Config.from_file(path)
        except (zenoh.ZError, OSError) as e:
            raise BusError(f"zenoh configuration {path}: {e}") from e
    config = zenoh.Config()
    for key, value in settings.items():
        config.insert_json5(key, json.dumps(value))
    return config


def router_config(listen: list[str]) -> zenoh.Config:
    """zenoh's own router (what zenohd runs), listening on these locators; its admin space says where."""
    for loc in listen:
        _locators(loc, loc)
    return make_config({"mode": "router", "listen/endpoints": listen, "scouting/multicast/enabled": False,
                        "scouting/delay": 0, "adminspace": ADMIN_READ})


def listening_locators(session: zenoh.Session, timeout_s: float = 2.0) -> list[str]:
    """Where a listening session actually listens (port 0 resolved), read from its admin space."""
    zid = str(session.zid())
    for reply in session.get(f"@/{zid}/*", timeout=timeout_s):
        sample = reply.ok
        if sample is None or str(sample.key_expr).rsplit("/", 1)[-1] not in ("router", "peer"):
            continue
        with contextlib.suppress(ValueError):
            return list(json.loads(sample.payload.to_string()).get("locators", []))
    return []


# --- received samples, handed from zenoh's threads to the loop -------------------------------

class Inbox:
    """Samples pushed by zenoh's callback threads, drained by the loop; ``wait`` blocks until one is
    here (or ``wake`` is called). Bounded when given ``maxlen``: the oldest is dropped and counted."""

    def __init__(self, maxlen: int | None = None) -> None:
        self._q: deque[Any] = deque(maxlen=maxlen)
        self._maxlen = maxlen
        self._event = threading.Event()
        self.overflow = 0

    def push(self, item: Any) -> None:
        if self._maxlen is not None and len(self._q) >= self._maxlen:
            self.overflow += 1
        self._q.append(item)
        self._event.set()

    def wake(self) -> None:
        self._event.set()

    def wait(self, timeout_s: float) -> bool:
        if self._q:
            return True
        return self._event.wait(max(0.0, timeout_s))

    def drain(self) -> list[Any]:
        self._event.clear()  # before popping: a push after this sets it again, so none is missed
        out = []
        while self._q:
            out.append(self._q.popleft())
        return out

    def clear(self) -> None:
        self.drain()


def attachment_text(sample: Any) -> str:
    a = sample.attachment
    if a is None:
        return ""
    return a.to_bytes().decode("utf-8", errors="replace")


# --- a session that outlives its router ------------------------------------------------------

class Declared:
    """A subscription, publisher or token declared through a Bus (declared again if the session
    opens late); ``undeclare`` withdraws it before the session closes."""

    def __init__(self, bus: Bus, declare: Callable[[zenoh.Session], Any]) -> None:
        self.bus = bus
        self.declare = declare
        self.entity: Any = None

    def undeclare(self) -> None:
        self.bus._undeclare(self)


class BusPublisher:
    """A publisher declared through a Bus: ``put`` publishes once the session is open; before that,
    and after close, it drops the sample and counts it (``dropped``)."""

    def __init__(self, key: str, express: bool, block: bool, encoding: str | None = None) -> None:
        self.key = key
        self.encoding = encoding
        self.express = express
        self.block = block
        self._pub: Any = None
        self.dropped = 0
        self.declared: Declared | None = None

    def undeclare(self) -> None:
        if self.declared is not None:
            self.declared.undeclare()
        self._pub = None

    def put(self, payload: bytes, attachment: str | None = None) -> bool:
        pub = self._pub
        if pub is None:
            self.dropped += 1
            return False
        try:
            if attachment is None:
                pub.put(payload)
            else:
                pub.put(payload, attachment=attachment.encode())
        except zenoh.ZError:
            self.dropped += 1
            return False
        return True


class Bus:
    """One zenoh session opened from an endpoint string, and everything declared through it.

    A client whose router does not answer yet is retried every ``retry_s`` in a thread; the
    subscriptions, publishers and tokens declared meanwhile are declared when it opens. ``close``
    undeclares them all and closes the session (idempotent)."""

    def __init__(self, spec: str, log: Log | None = None, retry_s: float = RETRY_S, retry: bool = True) -> None:
        self.spec = spec
        self.mode, self._settings = parse_spec(spec)
        self._log = log or (lambda s: None)
        self._retry_s = retry_s
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._session: zenoh.Session | None = None
        self._declared: list[Declared] = []
        self._thread: threading.Thread | None = None
        config = make_config(self._settings)
        try:
            self._opened(zenoh.open(config))
        except zenoh.ZError as e:
            if not retry or self.mode != "client":
                raise BusError(f"cannot open zenoh session {spec!r}: {e}") from e
            self._log(f"zenoh: no router at {spec} yet; retrying every {retry_s:g} s")
            self._thread = threading.Thread(target=self._retry, name=f"zenoh-retry {spec}", daemon=True)
            self._thread.start()

    # --- opening -------------------------------------------------------------------------

    def _retry(self) -> None:
        while not self._stop.wait(self._retry_s):
            try:
                session = zenoh.open(make_config(self._settings))
            except zenoh.ZError:
                continue
            with self._lock:
                if self._stop.is_set():
                    session.close()
                    return
                self._opened(session)
            self._log(f"zenoh: connected to {self.spec}")
            return

    def _opened(self, session: zenoh.Session) -> None:
        with self._lock:
            self._session = session
            for d in self._declared:
                d.entity = d.declare(session)

    def _add(self, declare: Callable[[zenoh.Session], Any]) -> Declared:
        with self._lock:
            if self._stop.is_set():
                raise BusError("the zenoh session is closed")
            d = Declared(self, declare)
            self._declared.append(d)
            if self._session is not None:
                d.entity = declare(self._session)
            return d

    def _undeclare(self, d: Declared) -> None:
        with self._lock:
            if d in self._declared:
                self._declared.remove(d)
            entity, d.entity = d.entity, None
        if entity is not None:
            with contextlib.suppress(zenoh.ZError, AttributeError):
                entity.undeclare()

    # --- declarations ----------------------------------------------------------------------

    def subscribe(self, key: str, callback: Callable[[Any], None]) -> Declared:
        return self._add(lambda s: s.declare_subscriber(key, callback))

    def watch_liveliness(self, key: str, callback: Callable[[str, bool], None]) -> Declared:
        """callback(token key, alive) for every token matching key, those already there included."""
        def on_sample(sample: Any) -> None:
            callback(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)
        return self._add(lambda s: s.liveliness().declare_subscriber(key, on_sample, history=True))

    def token(self, key: str) -> Declared:
        return self._add(lambda s: s.liveliness().declare_token(key))

    def publisher(self, key: str, express: bool = True, block: bool = False,
                  encoding: str | None = None) -> BusPublisher:
        """express: no batching (latency first); block: wait for room rather than drop (the sim link);
        encoding: a MIME type for consumers ("application/json"); none: raw bytes (MAVLink frames)."""
        pub = BusPublisher(key, express, block, encoding)

        def declare(s: zenoh.Session) -> Any:
            cc = zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP
            enc = zenoh.Encoding(encoding) if encoding else zenoh.Encoding.ZENOH_BYTES
            pub._pub = s.declare_publisher(key, express=express, congestion_control=cc, encoding=enc)
            return pub._pub

        pub.declared = self._add(declare)
        return pub

    # --- state ---------------------------------------------------------------------------

    @property
    def session(self) -> zenoh.Session | None:
        return self._session

    @property
    def opened(self) -> bool:
        return self._session is not None

    @property
    def connected(self) -> bool:
        """Open and linked to a router or a peer (a listening peer with no one yet is not)."""
        s = self._session
        if s is None or self._stop.is_set():
            return False
        try:
            info = s.info
            return bool(info.routers_zid() or info.peers_zid())
        except zenoh.ZError:
            return False

    def routers(self) -> list[str]:
        s = self._session
        if s is None:
            return []
        with contextlib.suppress(zenoh.ZError):
            return [str(z) for z in s.info.routers_zid()]
        return []

    def locators(self) -> list[str]:
        """Where this session listens (listen: endpoints, port 0 resolved)."""
        s = self._session
        return [] if s is None else listening_locators(s)

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)
        with self._lock:
            for d in reversed(self._declared):
                entity, d.entity = d.entity, None
                if entity is not None:
                    with contextlib.suppress(zenoh.ZError, AttributeError):
                        entity.undeclare()
            self._declared.clear()
            session, self._session = self._session, None
        if session is not None:
            with contextlib.suppress(zenoh.ZError):
                session.close()


class Buses:
    """The sessions of one process, one per endpoint string: the ground-station link, the decoded
    state and the sim link share a session when they name the same endpoint."""

    def __init__(self, log: Log | None = None) -> None:
        self._log = log
        self._buses: dict[str, Bus] = {}

    def get(self, spec: str) -> Bus:
        bus = self._buses.get(spec)
        if bus is None:
            bus = self._buses[spec] = Bus(spec, log=self._log)
        return bus

    def __iter__(self) -> Any:
        return iter(list(self._buses.values()))

    def close(self) -> None:
        for bus in self._buses.values():
            bus.close()
        self._buses.clear()
