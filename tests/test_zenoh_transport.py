"""The zenoh bus below the processes: endpoint strings, keys, the vehicle's two zenoh transports, the
simulator's, the bridge's routing, the decoded state, a session whose router comes late. Sessions
are in this process, around an in-process router on a free port (port 0, read back)."""

from __future__ import annotations

import json
import socket
import time
from collections.abc import Callable, Iterator

import pytest

zenoh = pytest.importorskip("zenoh")

from airframes import load_airframe  # noqa: E402
from autopilot.app import Autopilot  # noqa: E402
from autopilot.gcs.bus_state import TOPICS, encode  # noqa: E402
from autopilot.gcs.link import GcsLink  # noqa: E402
from autopilot.transports.base import CLOSED, LinkLost, Unreachable  # noqa: E402
from autopilot.transports.endpoints import check_gcs_endpoint, check_sim_endpoint  # noqa: E402
from autopilot.transports.zenoh_link import EVERYONE, ZenohGcsTransport, ZenohSimTransport  # noqa: E402
from gcs_tools.bridge import Bridge  # noqa: E402
from mavlink_dialect import mavlink as ml  # noqa: E402
from mavlink_dialect import new_mav  # noqa: E402
from mavlink_dialect import zenoh_bus as zb  # noqa: E402
from simulator.zenoh_link import ZenohServerTransport  # noqa: E402


def eventually(cond: Callable[[], bool], timeout_s: float = 5.0) -> bool:
    end = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > end:
            return False
        time.sleep(0.01)
    return True


@pytest.fixture(scope="module")
def router() -> Iterator[str]:
    session = zenoh.open(zb.router_config(["tcp/127.0.0.1:0"]))
    try:
        yield zb.listening_locators(session)[0]
    finally:
        session.close()


@pytest.fixture
def buses() -> Iterator[list[zb.Bus]]:
    opened: list[zb.Bus] = []
    try:
        yield opened
    finally:
        for b in opened:
            b.close()


def bus(buses: list[zb.Bus], spec: str) -> zb.Bus:
    b = zb.Bus(spec)
    buses.append(b)
    return b


def frame(msg, sysid: int = 255, compid: int = 190) -> bytes:
    return bytes(msg.pack(new_mav(sysid, compid)))


def heartbeat(sysid: int = 255) -> bytes:
    return frame(ml.MAVLink_heartbeat_message(ml.MAV_TYPE_GCS, ml.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3), sysid)


def arm(target: int) -> bytes:
    return frame(ml.MAVLink_command_long_message(target, 1, ml.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))


# --- endpoint strings and keys ------------------------------------------------------------------

def test_endpoint_strings() -> None:
    assert zb.parse_spec("tcp/10.0.0.1:7447")[0] == "client"
    mode, settings = zb.parse_spec("tcp/10.0.0.1:7447,tcp/10.0.0.2:7447")
    assert settings["connect/endpoints"] == ["tcp/10.0.0.1:7447", "tcp/10.0.0.2:7447"]
    assert settings["scouting/multicast/enabled"] is False  # no accidental discovery
    assert zb.parse_spec("peer:tcp/h:1")[1]["mode"] == "peer"
    assert zb.parse_spec("listen:tcp/127.0.0.1:0")[0] == "listen"
    assert zb.parse_spec("peer")[1]["scouting/multicast/enabled"] is True
    assert zb.parse_spec("config:/etc/zenoh.json5")[0] == "config"
    for bad in ("", "tcp", "udpout:1.2.3.4:5", "peer:", "tcp/host", "listen:nothing"):
        with pytest.raises(zb.BusError):
            zb.parse_spec(bad)
    check_gcs_endpoint("zenoh:tcp/10.0.0.1:7447")
    check_gcs_endpoint("tcpin:0.0.0.0:5760")
    check_sim_endpoint("zenoh:peer:tcp/127.0.0.1:9")
    for bad in ("zenoh:tcp", "tcp:host", "udpout:h:1"):
        with pytest.raises(ValueError):
            check_sim_endpoint(bad)


def test_keys() -> None:
    assert zb.mavlink_out(7) == "tri/7/mavlink/out" and zb.mavlink_in(7) == "tri/7/mavlink/in"
    assert zb.state_key(3, "pose") == "tri/3/state/pose"
    assert zb.sysid_of("tri/42/sim/sensors") == 42
    assert zb.sysid_of("tri/x/state") is None and zb.sysid_of("other/1/a") is None and zb.sysid_of("tri/0/a") is None
    with pytest.raises(zb.BusError):
        zb.mavlink_out(256)


# --- the vehicle's ground-station transport -----------------------------------------------------

def test_gcs_transport_takes_only_its_own_key_and_counts_garbage(router: str, buses: list[zb.Bus]) -> None:
    vehicle = ZenohGcsTransport(bus(buses, router), sysid=1)
    link = GcsLink([vehicle], sysid=1)
    other = bus(buses, router)
    heard: list[bytes] = []
    other.subscribe(zb.mavlink_out(1), lambda s: heard.append(s.payload.to_bytes()))
    # blocking publishers here and below: a test counts every frame it sends (drop mode loses bursts
    # when zenoh's sender thread is starved of CPU)
    to_1 = other.publisher(zb.mavlink_in(1), block=True)
    to_2 = other.publisher(zb.mavlink_in(2), block=True)
    assert eventually(lambda: to_1.put(heartbeat()) and link.receive() != [])  # subscriptions propagated
    to_2.put(arm(2))  # another vehicle's key: never reaches vehicle 1
    to_1.put(b"\xfd\x09garbage" + bytes(range(40)))  # garbage, then a good sample
    to_1.put(arm(1))
    got: list = []
    assert eventually(lambda: bool(got.extend(link.receive())) or any(m.get_type() == "COMMAND_LONG" for m in got))
    time.sleep(0.2)
    got += link.receive()
    commands = [m for m in got if m.get_type() == "COMMAND_LONG"]
    assert [m.target_system for m in commands] == [1]
    assert link.rx_bad >= 1  # the garbage, counted
    assert commands[0].link_peer == (0, EVERYONE)  # no reply address: a station without a bridge
    link.send(ml.MAVLink_heartbeat_message(ml.MAV_TYPE_TRICOPTER, ml.MAV_AUTOPILOT_GENERIC, 0, 0, 0, 3))
    assert eventually(lambda: heard != [])
    assert heard[0][5] == 1  # packed with our sysid


def test_gcs_transport_reaches_one_station_behind_a_bridge(router: str, buses: list[zb.Bus]) -> None:
    vehicle = ZenohGcsTransport(bus(buses, router), sysid=4)
    station = bus(buses, router)
    everyone: list[tuple[bytes, str]] = []
    mine: list[tuple[bytes, str]] = []
    station.subscribe(zb.mavlink_out(4), lambda s: everyone.append((s.payload.to_bytes(), zb.attachment_text(s))))
    station.subscribe(zb.mavlink_to(4, "ab12"), lambda s: mine.append((s.payload.to_bytes(), zb.attachment_text(s))))
    pub = station.publisher(zb.mavlink_in(4), block=True)
    assert eventually(lambda: pub.put(heartbeat(), attachment="ab12.3") and vehicle.receive() != [], 5.0)
    pub.put(heartbeat(), attachment="ab12.3")
    assert eventually(lambda: bool(vehicle.inbox.wait(0.05)))
    (_, peer), *_ = vehicle.receive()
    assert peer == ("ab12.3", 0)
    vehicle.send(b"main", exclude={peer, ("not an address", 0)})
    vehicle.send_to(peer, b"variant")
    vehicle.send_to(EVERYONE, b"nobody")  # no reply address: nothing to send it to
    assert eventually(lambda: everyone and mine)
    assert everyone[-1] == (b"main", "x=ab12.3") and mine == [(b"variant", "ab12.3")]


def test_session_waits_for_its_router(buses: list[zb.Bus]) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    late = bus(buses, f"tcp/127.0.0.1:{port}")
    assert not late.opened and not late.connected
    pub = late.publisher("tri/9/mavlink/out")
    assert not pub.put(b"x") and pub.dropped == 1  # counted, not raised
    session = zenoh.open(zb.router_config([f"tcp/127.0.0.1:{port}"]))
    try:
        assert eventually(lambda: late.connected, 10.0)
        listener = zb.Bus(f"tcp/127.0.0.1:{port}")
        got: list[bytes] = []
        listener.subscribe("tri/9/mavlink/out", lambda smp: got.append(smp.payload.to_bytes()))
        assert eventually(lambda: pub.put(b"y") and got != [])
        listener.close()
    finally:
        late.close()
        session.close()


# --- the sim link: the autopilot's end and the simulator's ---------------------------------------

def test_sim_link_over_the_bus(router: str, buses: list[zb.Bus]) -> None:
    with pytest.raises(Unreachable):
        ZenohSimTransport(bus(buses, router), sysid=5, connect_timeout_s=0.3)
    sim = ZenohServerTransport(router, 5, log=lambda s: None)
    try:
        assert not sim.connected and not sim.wait_for_peer(0.05)
        ap = ZenohSimTransport(bus(buses, router), sysid=5, connect_timeout_s=5.0)
        assert sim.wait_for_peer(5.0)
        assert eventually(lambda: sim.send(b"batch-1") and ap.wait(0.05))
        assert [d for d, _ in ap.receive()][0].startswith(b"batch-1")
        ap.send(b"answer")
        assert eventually(lambda: (data := sim.recv(0.05)) is not None and b"answer" in data)
        sim.close()  # its token goes with its session: the link closes, as a TCP EOF
        end = time.monotonic() + 5.0
        with pytest.raises(LinkLost) as lost:
            while time.monotonic() < end:
                ap.wait(0.05)
                ap.receive()
        assert lost.value.cause == CLOSED and "token" in lost.value.reason
    finally:
        sim.close()


# --- the bridge's routing ------------------------------------------------------------------------

def test_bridge_routes_by_target_and_drops_garbage(router: str, buses: list[zb.Bus]) -> None:
    bridge_bus = bus(buses, router)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as station:
        station.bind(("127.0.0.1", 0))
        bridge = Bridge(bridge_bus, [f"udpout:127.0.0.1:{station.getsockname()[1]}"], sysids=None)
        try:
            watcher = bus(buses, router)
            inbound: dict[int, list[tuple[bytes, str]]] = {1: [], 2: []}
            for n in (1, 2):
                watcher.subscribe(zb.mavlink_in(n), lambda s, n=n: inbound[n].append(
                    (s.payload.to_bytes(), zb.attachment_text(s))))
            outbound = {n: watcher.publisher(zb.mavlink_out(n), block=True) for n in (1, 2)}
            station.settimeout(0.2)

            def hears_both() -> bool:
                for pub in outbound.values():
                    pub.put(heartbeat(7))
                return bridge.vehicles == {1, 2}

            assert eventually(hears_both)  # vehicles are learnt from what they publish
            assert station.recv(2048)  # ... and relayed to the station
            addr = ("127.0.0.1", station.getsockname()[1])
            bridge.from_station(0, addr, arm(2) + heartbeat())  # one to vehicle 2, one for everyone
            bridge.from_station(0, addr, b"\xfd\x30" + b"\x00" * 10)  # cut off: garbage
            bridge.from_station(0, addr, arm(77))  # nobody's
            assert eventually(lambda: len(inbound[1]) >= 1 and len(inbound[2]) >= 1)
            time.sleep(0.2)
            assert [d for d, _ in inbound[2]] == [arm(2) + heartbeat()]
            assert [d for d, _ in inbound[1]] == [heartbeat()]
            assert inbound[1][0][1] == f"{bridge.id}.0"  # the station's reply address
            assert bridge.garbage == 1 and bridge.not_served == 0  # 77 is sent on: the bridge serves all
        finally:
            bridge.close()


# --- decoded state ---------------------------------------------------------------------------------

def test_decoded_state_is_documented_json() -> None:
    ap = Autopilot(load_airframe("tilt_tri_2dof"), GcsLink([], sysid=3))
    ap.sysid = 3
    ap.tick(4000)
    state = encode(ap, bus_connected=True, bus_dropped=0)
    assert set(state) == set(TOPICS)
    text = json.dumps(state, allow_nan=False)  # strict JSON: no NaN
    back = json.loads(text)
    assert set(back["pose"]) == {"t", "pos_ned", "vel_ned", "euler", "quat", "omega_frd"}
    assert back["status"]["sysid"] == 3 and back["status"]["mode"] == "AUTO.LOITER"
    assert back["status"]["armed"] is False and back["status"]["landed"] == "on_ground"
    assert back["allocation"]["active"] is False and back["allocation"]["requested"] is None
    assert back["health"]["bus_connected"] is True and "gcs_rx_bad" in back["health"]["counters"]


# --- the third implementation: TCP for ground stations (tcpin:) ------------------------------------

def test_tcp_ground_station_transport_keeps_a_stream_per_station() -> None:
    from autopilot.transports.endpoints import gcs_transport

    server = gcs_transport("tcpin:127.0.0.1:0", 0, 1, None)
    link = GcsLink([server], sysid=1)
    try:
        with socket.create_connection(("127.0.0.1", server.local_port)) as station:  # type: ignore[attr-defined]
            hb = heartbeat()
            station.sendall(hb[:7])  # a frame split across two reads is joined on a stream
            got: list = []
            assert eventually(lambda: bool(got.extend(link.receive())) or server.peers != [])  # type: ignore[attr-defined]
            station.sendall(hb[7:] + arm(1))
            assert eventually(lambda: bool(got.extend(link.receive())) or len(got) >= 2)
            assert [m.get_type() for m in got] == ["HEARTBEAT", "COMMAND_LONG"] and link.rx_bad == 0
            link.send(ml.MAVLink_heartbeat_message(ml.MAV_TYPE_TRICOPTER, ml.MAV_AUTOPILOT_GENERIC, 0, 0, 0, 3))
            station.settimeout(2.0)
            assert station.recv(512)[5] == 1  # from sysid 1
        assert eventually(lambda: not link.receive() and server.peers == [])  # type: ignore[attr-defined]
    finally:
        link.close()
