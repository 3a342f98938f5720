"""Autopilot side of the sim link: MAVLink 2 framing and the silence watchdog over a transport.

The transport is chosen by the --sim endpoint (autopilot/transports/endpoints.py): TCP (``tcp:HOST:PORT``,
TCP_NODELAY, as PX4 connects to the simulator's 4560) or the zenoh bus (``zenoh:SPEC``, reliable and
in order). Both deliver every frame once, in order, so lockstep cannot desynchronise on a lost or
duplicated frame; every HIL_ACTUATOR_CONTROLS carries the stamp of the HIL_SENSOR it answers.

The link can end in four ways, each raised as ``SimLinkLost`` with its cause, never as a bare
socket error: ``reset`` (ConnectionResetError, BrokenPipeError or another socket error on recv or
send: a killed simulator often ends this way, its unread input turning the close into an RST; on
zenoh, the router going away), ``closed`` (recv returns b"": EOF; on zenoh, the simulator's liveliness
token vanishing), ``silent`` (no HIL_SENSOR within the watchdog's limit, see
``autopilot.timing.SilenceWatchdog``; also a simulator that stops reading) and ``garbage`` (bytes
keep coming but no valid frame among them for that long). Reset and EOF are seen at the first
recv or send after them; silence when the limit runs out, as ``receive`` never waits past it.
"""

from __future__ import annotations

import contextlib
import time
from typing import Any

from autopilot.sim_link_errors import SimLinkError, SimLinkLost
from autopilot.timing import SilenceWatchdog
from autopilot.transports.base import CLOSED, GARBAGE, RESET, SILENT, LinkLost, Transport, Unreachable
from autopilot.transports.tcp import TcpClientTransport
from mavlink_dialect import mavlink, new_mav
from mavlink_dialect.fast_packer import FramePacker
from mavlink_dialect.fast_parser import FastParser
from mavlink_dialect.period_costs import PeriodCosts

# decoded by the lean path: the batch the simulator sends every period
HOT_MESSAGES = (mavlink.MAVLink_hil_sensor_message, mavlink.MAVLink_hil_state_quaternion_message,
                mavlink.MAVLink_tri_local_truth_message, mavlink.MAVLink_tri_actuator_state_message)

SIM_LINK_SYSID, SIM_LINK_COMPID = 1, 1

__all__ = ["CLOSED", "GARBAGE", "RESET", "SILENT", "SimClient", "SimLinkError", "SimLinkLost"]


# poll this long, and only while the last wait was shorter: --speed max, never a paced run (its waits are
# most of a period). 1 ms as the simulator's: with 0.25 ms, an hour when this VM runs at half speed pushed
# the simulator's answers past it, and every wait became a sleep with a wake-up of up to a millisecond
SPIN_S = 0.001


def _new_parser() -> FastParser:
    return FastParser(HOT_MESSAGES, new_mav(SIM_LINK_SYSID, SIM_LINK_COMPID))


class SimClient:
    def __init__(self, transport: Transport, watchdog: SilenceWatchdog | None = None) -> None:
        """Over a transport already made (autopilot/transports/endpoints.py: sim_transport)."""
        self.transport = transport
        self.packer = FramePacker(SIM_LINK_SYSID, SIM_LINK_COMPID)  # pymavlink's bytes, a fifth of its time
        self.parser = _new_parser()
        self.bad_frames = 0
        # period and mode are the runner's to set (watch()); until then only the start-up limit applies
        self.watchdog = watchdog or SilenceWatchdog(1.0, lockstep=True)
        self._bytes_since_tick = 0
        self._frames_since_tick = 0
        self.costs: PeriodCosts | None = None  # the runner's, to tell waiting from decoding
        # poll (TCP) instead of sleeping while the simulator's frames come within SPIN_S of asking (lockstep
        # at --speed max: a 1.4x faster SIL); at real time the waits are longer and nothing is polled
        self._spins = isinstance(transport, TcpClientTransport)
        self._last_wait_s = SPIN_S

    @classmethod
    def connect(cls, host: str, port: int, connect_timeout_s: float = 20.0,
                watchdog: SilenceWatchdog | None = None) -> SimClient:
        """Over TCP to tri-sim at host:port (retried until connect_timeout_s)."""
        try:
            transport = TcpClientTransport(host, port, connect_timeout_s, peer_name="the simulator")
        except Unreachable as e:
            raise SimLinkError(f"cannot reach the simulator at tcp:{host}:{port}: {e}") from e
        return cls(transport, watchdog)

    def watch(self, period_s: float, lockstep: bool, floor_s: float | None = None) -> None:
        """Start the silence watchdog for this control period and mode (see autopilot.timing)."""
        self.watchdog = SilenceWatchdog(period_s, lockstep, floor_s)

    def receive(self, wait_s: float = 0.0) -> list[Any]:
        """The complete messages in what arrives within ``wait_s`` (0: only what is already here).

        Never waits past the watchdog's deadline; raises SimLinkLost when the link is gone.
        """
        wd = self.watchdog
        wait = min(wait_s, wd.deadline - time.monotonic())
        if wait > 0.0:
            started = time.perf_counter()
            if self._spins and self._last_wait_s < SPIN_S:  # the simulator answers fast: --speed max
                self.transport.wait(wait, SPIN_S)  # type: ignore[call-arg]
            else:
                self.transport.wait(wait)
            self._last_wait_s = time.perf_counter() - started
        try:
            data = b"".join(chunk for chunk, _ in self.transport.receive())
        except LinkLost as e:
            raise SimLinkLost(e.cause, e.reason) from e
        costs = self.costs
        if costs is not None:
            costs.lap("wait")
        out: list[Any] = []
        ticked = False
        if data:
            try:
                msgs = self.parser.parse_buffer(data) or []
            except Exception:  # the parser must never take the loop down; resynchronise from scratch
                self.bad_frames += 1
                self.parser = _new_parser()
                msgs = []
            for m in msgs:
                kind = m.get_type()
                if kind == "BAD_DATA":
                    self.bad_frames += 1
                    continue
                if kind == "HIL_SENSOR":
                    ticked = True
                out.append(m)
        if costs is not None:
            costs.lap("decode")
        now = time.monotonic()
        if ticked:
            wd.heard(now)
            self._bytes_since_tick = self._frames_since_tick = 0
        else:
            self._bytes_since_tick += len(data)
            self._frames_since_tick += len(out)
            if now >= wd.deadline:
                raise self._silence(now)
        return out

    def _silence(self, now: float) -> SimLinkLost:
        ms = self.watchdog.silent_for(now) * 1e3
        if self._frames_since_tick:
            return SimLinkLost(SILENT, f"no HIL_SENSOR for {ms:.0f} ms ({self._frames_since_tick} other frames)")
        if self._bytes_since_tick:
            return SimLinkLost(GARBAGE, f"{self._bytes_since_tick} bytes but no valid frame for {ms:.0f} ms")
        return SimLinkLost(SILENT, f"no data for {ms:.0f} ms")

    def send(self, msg: Any) -> None:
        self._send_frame(self.packer.pack(msg))

    def send_fields(self, cls: Any, *args: Any) -> None:
        """send(cls(*args)) without making the message (FramePacker.pack_fields): the answer of every period."""
        self._send_frame(self.packer.pack_fields(cls, *args))

    def _send_frame(self, frame: bytes) -> None:
        try:
            self.transport.send(frame)
        except LinkLost as e:
            raise SimLinkLost(e.cause, e.reason) from e
        self.watchdog.answered(time.monotonic())

    def try_send(self, msg: Any) -> bool:
        """Send if the link still takes it (a last word to a stalled simulator); never raises."""
        try:
            self.transport.send(self.packer.pack(msg))
            return True
        except (LinkLost, OSError):
            return False

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self.transport.close()
