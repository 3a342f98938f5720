"""The ground-station link's transports: kept here for the names the link and the tests import.
The interface and its UDP, TCP and zenoh implementations live in autopilot/transports/."""

from autopilot.transports.base import LinkLost, Peer, Transport
from autopilot.transports.endpoints import gcs_transport, parse_endpoint
from autopilot.transports.udp import UdpTransport

__all__ = ["LinkLost", "Peer", "Transport", "UdpTransport", "gcs_transport", "parse_endpoint"]
