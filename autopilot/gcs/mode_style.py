"""Which mode numbers a ground station speaks, learnt per client from what it sends.

PX4 and ArduPilot number their modes differently and collide on three DO_SET_MODE values
(autopilot/modes.py). A client is known by its MAVLink (sysid, compid): MAVProxy, DroneKit and
ArduPilot's autotest send ArduPilot numbers, MAVSDK and QGroundControl (on a non-ArduPilot
vehicle) PX4's. The first number only one table has fixes the client's style; until then a client
is PX4's (MAVSDK's offboard must work from its first command).
"""

from __future__ import annotations

from typing import Any

Client = tuple[int, int]
PX4, ARDUPILOT = "px4", "ardupilot"


class ModeStyles:
    MAX_CLIENTS = 64  # bounded: a flood of made-up system ids cannot grow it without end

    def __init__(self) -> None:
        self._styles: dict[Client, str] = {}
        self._peers: dict[Client, set[Any]] = {}  # the link addresses each client wrote from

    @staticmethod
    def client_of(msg: Any) -> Client:
        return (int(msg.get_srcSystem()), int(msg.get_srcComponent()))

    def learn(self, msg: Any, style: str | None) -> None:
        if style is None:
            return
        client = self.client_of(msg)
        if client in self._styles or len(self._styles) < self.MAX_CLIENTS:
            self._styles[client] = style
            peer = getattr(msg, "link_peer", None)
            if peer is not None:
                peers = self._peers.setdefault(client, set())
                if len(peers) < 8:
                    peers.add(peer)

    def style(self, msg: Any) -> str:
        return self._styles.get(self.client_of(msg), PX4)

    def speaks_ardupilot(self, msg: Any) -> bool:
        return self.style(msg) == ARDUPILOT

    def any_ardupilot(self) -> bool:
        return ARDUPILOT in self._styles.values()

    def ardupilot_peers(self) -> set[Any]:
        """Link addresses of the clients that speak ArduPilot's numbers: their HEARTBEAT carries those."""
        return {p for c, s in self._styles.items() if s == ARDUPILOT for p in self._peers.get(c, ())}
