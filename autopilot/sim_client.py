"""Autopilot side of the sim link: a TCP client speaking MAVLink 2 (TCP_NODELAY).

TCP gives ordered, loss-free delivery, so lockstep cannot desynchronise on a lost or
duplicated frame; every HIL_ACTUATOR_CONTROLS carries the stamp of the HIL_SENSOR it answers.
"""

from __future__ import annotations

import contextlib
import socket
import time
from typing import Any

from mavlink_dialect import mavlink, new_mav
from mavlink_dialect.fast_parser import FastParser

# decoded by the lean path: the batch the simulator sends every period
HOT_MESSAGES = (mavlink.MAVLink_hil_sensor_message, mavlink.MAVLink_hil_state_quaternion_message,
                mavlink.MAVLink_tri_local_truth_message, mavlink.MAVLink_tri_actuator_state_message)

SIM_LINK_SYSID, SIM_LINK_COMPID = 1, 1


class SimLinkError(ConnectionError):
    """The simulator cannot be reached, or closed the link."""


class SimClient:
    def __init__(self, host: str, port: int, connect_timeout_s: float = 20.0) -> None:
        deadline = time.monotonic() + connect_timeout_s
        last_err: Exception | None = None
        while True:
            try:
                self.sock = socket.create_connection((host, port), timeout=2.0)
                break
            except OSError as e:
                last_err = e
                if time.monotonic() > deadline:
                    raise SimLinkError(f"cannot reach the simulator at tcp:{host}:{port}: {last_err}") from e
                time.sleep(0.1)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.mav = new_mav(SIM_LINK_SYSID, SIM_LINK_COMPID)
        self.parser = FastParser(HOT_MESSAGES, new_mav(SIM_LINK_SYSID, SIM_LINK_COMPID))
        self.bad_frames = 0

    def set_timeout(self, seconds: float | None) -> None:
        self.sock.settimeout(seconds)

    def receive(self) -> list[Any]:
        """Block (up to the socket timeout) for bytes; return the complete messages in them."""
        try:
            data = self.sock.recv(65536)
        except (TimeoutError, BlockingIOError):
            return []
        if not data:
            raise SimLinkError("the simulator closed the link")
        out = []
        for m in self.parser.parse_buffer(data) or []:
            if m.get_type() == "BAD_DATA":
                self.bad_frames += 1
            else:
                out.append(m)
        return out

    def send(self, msg: Any) -> None:
        self.sock.sendall(msg.pack(self.mav))

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self.sock.close()
