"""How the autopilot's sim link fails (raised by autopilot/sim_client.py, caught by autopilot/main.py).

Apart from the client because the client is compiled (native/build.py) and a compiled class cannot
derive from ConnectionError; these are ordinary classes, re-exported by autopilot.sim_client."""

from __future__ import annotations


class SimLinkError(ConnectionError):
    """The simulator cannot be reached, or closed the link."""


class SimLinkLost(SimLinkError):
    """The link ended mid-run. ``cause``: RESET, CLOSED, SILENT or GARBAGE; str(): why, for people."""

    def __init__(self, cause: str, reason: str) -> None:
        super().__init__(reason)
        self.cause = cause
        self.reason = reason
