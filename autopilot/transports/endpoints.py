"""Endpoint strings -> transports: the only place that knows which kinds exist.

Ground-station link (``--mavlink ENDPOINT``, repeatable):

    udpout:HOST:PORT   send there from a local port (``--mavlink-port``; 0: ephemeral), answer whoever writes
    udpin:HOST:PORT    listen there, answer whoever writes
    tcpin:HOST:PORT    serve ground stations that connect over TCP (MAVProxy ``--master tcp:HOST:PORT``)
    zenoh:SPEC         the bus, tri/<sysid>/mavlink/{out,in} (SPEC: see mavlink_dialect/zenoh_bus.py)
    script:FILE        a ground station that is a file: messages at vehicle times (transports/script.py)

Sim link (``--sim ENDPOINT``):

    tcp:HOST:PORT      connect to tri-sim listening there (PX4's TCP 4560)
    zenoh:SPEC         the bus, tri/<sysid>/sim/... (tri-sim --link zenoh:SPEC --sysid N)

zenoh is imported only when a zenoh endpoint is used.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from autopilot.transports.base import Transport
from autopilot.transports.tcp import TcpClientTransport, TcpServerTransport
from autopilot.transports.udp import UdpTransport

if TYPE_CHECKING:
    from mavlink_dialect.zenoh_bus import Buses

GCS_KINDS = ("udpin", "udpout", "tcpin", "zenoh", "script")
SIM_KINDS = ("tcp", "zenoh")


def _host_port(spec: str, kinds: tuple[str, ...]) -> tuple[str, str, int]:
    kind, _, rest = spec.partition(":")
    host, _, port_s = rest.rpartition(":")
    if kind not in kinds or not host or not port_s.isdigit() or int(port_s) > 65535:
        raise ValueError(f"bad endpoint {spec!r}: expected " + " or ".join(f"{k}:HOST:PORT" for k in kinds))
    return kind, host, int(port_s)


def _zenoh_spec(spec: str) -> str:
    from mavlink_dialect.zenoh_bus import BusError, parse_spec

    rest = spec.partition(":")[2]
    try:
        parse_spec(rest)
    except BusError as e:
        raise ValueError(str(e)) from None
    return rest


def parse_endpoint(spec: str, default_bind_port: int) -> UdpTransport:
    """'udpout:HOST:PORT' sends there from default_bind_port (0: ephemeral); 'udpin:HOST:PORT' listens there."""
    kind, host, port = _host_port(spec, ("udpin", "udpout"))
    if kind == "udpin":
        return UdpTransport((host, port), [], name=spec)
    return UdpTransport(("127.0.0.1" if host in ("127.0.0.1", "localhost") else "0.0.0.0", default_bind_port),
                        [(host, port)], name=spec)


def check_gcs_endpoint(spec: str) -> None:
    """Raise ValueError unless spec is a ground-station endpoint this autopilot can open."""
    if spec.startswith("zenoh:"):
        _zenoh_spec(spec)
    elif spec.startswith("script:"):
        from autopilot.transports.script import load_script

        load_script(spec.partition(":")[2])  # every item checked before anything opens
    else:
        _host_port(spec, ("udpin", "udpout", "tcpin"))


def gcs_transport(spec: str, default_bind_port: int, sysid: int, buses: Buses | None) -> Transport:
    if spec.startswith("zenoh:"):
        from autopilot.transports.zenoh_link import ZenohGcsTransport

        if buses is None:
            raise ValueError(f"{spec}: no zenoh sessions in this process")
        return ZenohGcsTransport(buses.get(_zenoh_spec(spec)), sysid)
    if spec.startswith("script:"):
        from autopilot.transports.script import ScriptTransport

        return ScriptTransport(spec.partition(":")[2])
    if spec.startswith("tcpin:"):
        _, host, port = _host_port(spec, ("tcpin",))
        return TcpServerTransport(host, port, name=spec)
    return parse_endpoint(spec, default_bind_port)


def check_sim_endpoint(spec: str) -> None:
    if spec.startswith("zenoh:"):
        _zenoh_spec(spec)
    elif spec.startswith("script:"):
        from autopilot.transports.script import load_script

        load_script(spec.partition(":")[2])  # every item checked before anything opens
    else:
        _host_port(spec, ("tcp",))


def sim_transport(spec: str, sysid: int, buses: Buses | None, connect_timeout_s: float = 20.0) -> Transport:
    """The autopilot's end of the sim link; raises base.Unreachable when no simulator answers in time."""
    if spec.startswith("zenoh:"):
        from autopilot.transports.zenoh_link import ZenohSimTransport

        if buses is None:
            raise ValueError(f"{spec}: no zenoh sessions in this process")
        return ZenohSimTransport(buses.get(_zenoh_spec(spec)), sysid, connect_timeout_s)
    _, host, port = _host_port(spec, ("tcp",))
    return TcpClientTransport(host, port, connect_timeout_s, peer_name="the simulator")
