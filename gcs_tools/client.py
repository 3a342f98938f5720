"""A small pymavlink ground station, used by tri-gcs, the demo and the SIL tests.

Time: everything that waits does so on the *vehicle's* clock (time_boot_ms of its telemetry,
sim time in lockstep), so the same script works at --speed 1 and --speed max. Setpoint
streams are paced by that clock too. Wall-clock time-outs only guard against a dead link.
"""

from __future__ import annotations

import contextlib
import math
import select
import socket
import time
from collections.abc import Callable
from typing import Any

from mavlink_dialect import mavlink as ml
from mavlink_dialect import mavutil_connection
from mavlink_dialect.fast_parser import FastParser

PX4_OFFBOARD = (6, 0)
PX4_HOLD = (4, 3)
PX4_LAND = (4, 6)
PX4_ORBIT = (3, 1)  # POSCTL / ORBIT: circle motion of an airframe that cannot hover
RESULT_NAMES = {0: "ACCEPTED", 1: "TEMPORARILY_REJECTED", 2: "DENIED", 3: "UNSUPPORTED", 4: "FAILED",
                5: "IN_PROGRESS", 6: "CANCELLED"}


class GcsError(RuntimeError):
    """The vehicle refused a request, or the link went silent."""


def euler_to_quat(roll: float, pitch: float, yaw: float) -> list[float]:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy]


class GroundStation:
    def __init__(self, device: str = "udpin:0.0.0.0:14550", source_system: int = 255,
                 source_component: int = 190, link_timeout_s: float = 30.0, signing_key: bytes | None = None) -> None:
        self.conn = mavutil_connection(device, source_system=source_system, source_component=source_component)
        self.signing = signing_key is not None
        if signing_key is not None:  # MAVLink 2 signing: sign what we send, drop unsigned frames we receive
            self.conn.setup_signing(signing_key, sign_outgoing=True)
        self.vehicle_signs = False  # its HEARTBEAT arrives signed
        port = getattr(self.conn, "port", None)
        if isinstance(port, socket.socket):  # telemetry at loop rate in lockstep bursts: a deep buffer
            with contextlib.suppress(OSError):
                port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.link_timeout = link_timeout_s
        # UDP (udpin/udpout): pump() decodes its datagrams itself while the link is unsigned
        self._datagrams = FastParser(None, self.conn.mav) if isinstance(port, socket.socket) and hasattr(
            self.conn, "udp_server") else None
        self.latest: dict[str, Any] = {}
        self.statustexts: list[str] = []
        self._chunks: dict[int, dict[int, str]] = {}
        self.acks: list[Any] = []
        self.listeners: list[Callable[[Any], None]] = []
        self.time_boot_ms = 0
        self.target_system, self.target_component = 1, 1

    # --- receiving -------------------------------------------------------------------------

    @property
    def t(self) -> float:
        """The vehicle's clock in seconds (sim time in lockstep)."""
        return self.time_boot_ms * 1e-3

    def pump(self, timeout_s: float = 0.05) -> int:
        """Read every pending message (waiting up to timeout_s for the first); returns how many."""
        if self._datagrams is not None and self.conn.mav.signing.secret_key is None:
            return self._pump_datagrams(self._datagrams, timeout_s)
        n = 0
        msg = self.conn.recv_match(blocking=True, timeout=timeout_s) if timeout_s > 0 else self.conn.recv_match()
        while msg is not None:
            self._on(msg)
            n += 1
            msg = self.conn.recv_match(blocking=False)
        return n

    def _pump_datagrams(self, parser: FastParser, timeout_s: float) -> int:
        """pump() on an unsigned UDP link: each datagram parsed whole by the lean decoder (pymavlink's
        fields, a third of its time: tests/test_fast_parser.py), then handed to mavutil's own bookkeeping
        (its latest messages, the vehicle's ids, the sequence-gap loss count). At --speed max this
        station's parsing competes with the simulator and the autopilot for two cores. A partial frame at
        a datagram's end is dropped, not joined to the next datagram (UDP carries whole frames)."""
        conn = self.conn
        sock = conn.port
        if timeout_s > 0 and not select.select([sock], [], [], timeout_s)[0]:
            return 0
        n = 0
        while True:
            try:
                data, addr = sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError, ConnectionRefusedError):
                return n
            if conn.udp_server:  # as mavutil's mavudp.recv: the address replies go to
                conn.clients.add(addr)
                conn.clients_last_alive[addr] = time.time()
            elif conn.broadcast:
                conn.last_address = addr
            if conn.first_byte:
                conn.auto_mavlink_version(data)  # as mavutil does with a link's first bytes
            for msg in parser.parse_buffer(data):
                conn.post_message(msg)
                self._on(msg)
                n += 1
            parser.buf.clear()

    def _on(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            return
        if msg.get_srcSystem() == self.target_system and msg.get_srcComponent() == self.target_component:
            self.latest[kind] = msg
            if kind == "HEARTBEAT":
                self.vehicle_signs = bool(msg.get_msgbuf()[2] & ml.MAVLINK_IFLAG_SIGNED)
            tb = getattr(msg, "time_boot_ms", None)
            if tb is not None and tb > self.time_boot_ms:
                self.time_boot_ms = tb
        if kind == "STATUSTEXT":
            self._statustext(msg)
        elif kind == "COMMAND_ACK":
            self.acks.append(msg)
        for fn in self.listeners:
            fn(msg)

    def _statustext(self, msg: Any) -> None:
        """Whole texts into statustexts: MAVLink 2 chunks (id != 0) are joined until a short one."""
        if not getattr(msg, "id", 0):
            self.statustexts.append(msg.text)
            return
        parts = self._chunks.setdefault(msg.id, {})
        parts[msg.chunk_seq] = msg.text
        if len(msg.text) < 50:  # the last chunk
            self.statustexts.append("".join(parts[k] for k in sorted(parts)))
            del self._chunks[msg.id]

    @property
    def unsigned_hint(self) -> str:
        """Why the vehicle may be ignoring us, for error messages."""
        if self.vehicle_signs and not self.signing:
            return " (the vehicle signs its messages and ignores unsigned ones: give its --signing-key-file)"
        return ""

    def wait_heartbeat(self) -> Any:
        deadline = time.monotonic() + self.link_timeout
        while time.monotonic() < deadline:
            self.pump(0.2)
            hb = self.latest.get("HEARTBEAT")
            if hb is not None:
                return hb
        raise GcsError(f"no HEARTBEAT from {self.target_system}/{self.target_component} "
                       f"within {self.link_timeout:.0f} s")

    def wait_until(self, condition: Callable[[], bool], sim_timeout_s: float, what: str,
                   each: Callable[[], None] | None = None) -> None:
        """Pump until condition() holds; the time-out counts vehicle seconds."""
        start = self.t
        wall_deadline = time.monotonic() + self.link_timeout
        last_t = self.t
        while not condition():
            if self.pump(0.05):
                wall_deadline = time.monotonic() + self.link_timeout
            if each is not None:
                each()
            if self.t - start > sim_timeout_s:
                raise GcsError(f"timed out after {sim_timeout_s:.0f} s (vehicle time) waiting for {what}")
            if self.t != last_t:
                last_t = self.t
            if time.monotonic() > wall_deadline:
                raise GcsError(f"link silent for {self.link_timeout:.0f} s while waiting for {what}")

    def wait_sim_time(self, seconds: float, each: Callable[[], None] | None = None) -> None:
        """Let ``seconds`` more of vehicle time pass (a duration from now, not a time stamp to wait for),
        calling ``each`` at every message batch meanwhile."""
        end = self.t + seconds
        self.wait_until(lambda: self.t >= end, seconds + 5.0, f"{seconds:.1f} s to pass", each)

    # --- commands --------------------------------------------------------------------------

    def command(self, cmd: int, *params: float, retries: int = 3, ack_timeout_s: float = 1.5,
                each: Callable[[], None] | None = None) -> int:
        """COMMAND_LONG, sent again (confirmation + 1) until its ACK; ``each`` is called while waiting."""
        p = list(params) + [0.0] * (7 - len(params))
        for attempt in range(retries + 1):
            self.acks.clear()
            self.conn.mav.command_long_send(self.target_system, self.target_component, cmd, attempt, *p)
            result = self._await_ack(cmd, ack_timeout_s, each)
            if result is not None:
                return result
        raise GcsError(f"no COMMAND_ACK for command {cmd}{self.unsigned_hint}")

    def _await_ack(self, cmd: int, timeout_s: float, each: Callable[[], None] | None = None) -> int | None:
        """The final COMMAND_ACK result for cmd (IN_PROGRESS keeps waiting), or None on time-out."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.pump(0.05)
            if each is not None:
                each()
            for a in self.acks:
                if a.command == cmd and a.result != ml.MAV_RESULT_IN_PROGRESS:
                    return int(a.result)
        return None

    def command_int(self, cmd: int, frame: int, p1: float, p2: float, p3: float, p4: float, x: int, y: int,
                    z: float, retries: int = 3, ack_timeout_s: float = 1.5) -> int:
        """COMMAND_INT: x, y are degE7 in global frames, metres * 1e4 in MAV_FRAME_LOCAL_NED."""
        for _ in range(retries + 1):
            self.acks.clear()
            self.conn.mav.command_int_send(self.target_system, self.target_component, frame, cmd, 0, 0,
                                           p1, p2, p3, p4, x, y, z)
            result = self._await_ack(cmd, ack_timeout_s)
            if result is not None:
                return result
        raise GcsError(f"no COMMAND_ACK for command {cmd}{self.unsigned_hint}")

    def require(self, cmd: int, *params: float, what: str, each: Callable[[], None] | None = None) -> None:
        result = self.command(cmd, *params, each=each)
        if result != ml.MAV_RESULT_ACCEPTED:
            reason = self.statustexts[-1] if self.statustexts else ""
            raise GcsError(f"{what}: {RESULT_NAMES.get(result, result)} {reason}".strip())

    @property
    def ready_to_arm(self) -> bool:
        """SYS_STATUS says the pre-arm checks pass (the estimator is healthy), as MAVSDK's is_armable."""
        s = self.latest.get("SYS_STATUS")
        return bool(s and s.onboard_control_sensors_health & ml.MAV_SYS_STATUS_PREARM_CHECK)

    def arm(self, ready_timeout_s: float = 30.0) -> None:
        """Wait (vehicle time) for the pre-arm checks to pass, as a pilot waits for QGC's "Ready To
        Fly", then arm; a TEMPORARILY_REJECTED (the estimator still aligning: SYS_STATUS may be older
        than an EST_TYPE change) is asked again every half second within the same wait. Past it the
        refusal is raised with the vehicle's reason."""
        start = self.t
        with contextlib.suppress(GcsError):
            self.wait_until(lambda: self.ready_to_arm, ready_timeout_s, "the pre-arm checks (SYS_STATUS)")
        while True:
            result = self.command(ml.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            if result != ml.MAV_RESULT_TEMPORARILY_REJECTED or self.t - start > ready_timeout_s:
                break
            self.wait_sim_time(0.5)
        if result != ml.MAV_RESULT_ACCEPTED:
            reason = self.statustexts[-1] if self.statustexts else ""
            raise GcsError(f"arm: {RESULT_NAMES.get(result, result)} {reason}".strip())

    def disarm(self) -> None:
        self.require(ml.MAV_CMD_COMPONENT_ARM_DISARM, 0, what="disarm")

    def set_mode(self, main: int, sub: int, each: Callable[[], None] | None = None) -> None:
        self.require(ml.MAV_CMD_DO_SET_MODE, ml.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub, what="set mode",
                     each=each)

    def takeoff(self, altitude_m: float) -> None:
        self.require(ml.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, altitude_m, what="takeoff")

    def land(self) -> None:
        self.require(ml.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, 0, what="land")

    # --- state ----------------------------------------------------------------------------

    @property
    def armed(self) -> bool:
        hb = self.latest.get("HEARTBEAT")
        return bool(hb and hb.base_mode & ml.MAV_MODE_FLAG_SAFETY_ARMED)

    @property
    def px4_mode(self) -> tuple[int, int]:
        hb = self.latest.get("HEARTBEAT")
        if hb is None:
            return (0, 0)
        return ((hb.custom_mode >> 16) & 0xFF, (hb.custom_mode >> 24) & 0xFF)

    @property
    def landed_state(self) -> int:
        ess = self.latest.get("EXTENDED_SYS_STATE")
        return int(ess.landed_state) if ess is not None else 0

    def position(self) -> tuple[float, float, float]:
        p = self.latest.get("LOCAL_POSITION_NED")
        if p is None:
            return (math.nan, math.nan, math.nan)
        return (p.x, p.y, p.z)

    def attitude(self) -> tuple[float, float, float]:
        a = self.latest.get("ATTITUDE")
        if a is None:
            return (math.nan, math.nan, math.nan)
        return (a.roll, a.pitch, a.yaw)

    # --- offboard ---------------------------------------------------------------------------

    def send_position_target(self, pos: tuple[float, float, float], yaw: float | None = None,
                             vel: tuple[float, float, float] | None = None,
                             acc: tuple[float, float, float] | None = None, frame: int = 1) -> None:
        mask = 0
        if vel is None:
            mask |= 8 | 16 | 32
        if acc is None:
            mask |= 64 | 128 | 256
        mask |= 2048  # yaw rate ignored
        if yaw is None:
            mask |= 1024
        v = vel or (0.0, 0.0, 0.0)
        a = acc or (0.0, 0.0, 0.0)
        self.conn.mav.set_position_target_local_ned_send(
            self.time_boot_ms, self.target_system, self.target_component, frame, mask,
            pos[0], pos[1], pos[2], v[0], v[1], v[2], a[0], a[1], a[2], yaw or 0.0, 0.0)

    def send_attitude_target(self, roll: float, pitch: float, yaw: float) -> None:
        # body rates and thrust ignored (bits 0-2 and 6): the over-actuated vehicle holds attitude
        self.conn.mav.set_attitude_target_send(self.time_boot_ms, self.target_system, self.target_component,
                                               0b01000111, euler_to_quat(roll, pitch, yaw), 0, 0, 0, 0)

    def offboard_stream(self, setpoint: Callable[[float], tuple[Any, ...]], rate_hz: float = 20.0
                        ) -> SetpointStream:
        """A callback for wait_until(): sends setpoint(t) -> (pos, euler|None) at rate_hz (SetpointStream)."""

        def send(t: float) -> None:
            pos, euler = setpoint(t)[:2]
            self.send_position_target(pos, yaw=None if euler is None else euler[2])
            if euler is not None:
                self.send_attitude_target(*euler)

        return SetpointStream(self, send, rate_hz)

    def start_offboard(self, setpoint: Callable[[float], tuple[Any, ...]]) -> SetpointStream:
        """Stream, then switch to OFFBOARD (a setpoint must come first, as MAVSDK does)."""
        stream = self.offboard_stream(setpoint)
        self.wait_sim_time(0.2, stream)
        self.enter_offboard(stream)
        return stream

    def enter_offboard(self, stream: SetpointStream) -> None:
        """Ask for OFFBOARD with a setpoint sent just before and the stream kept up while the ACK is
        awaited, as MAVSDK's own thread keeps streaming: the vehicle wants one within COM_OF_LOSS_T of
        vehicle time, and a station whose telemetry came in a late burst (a loaded host, a bridge) has
        otherwise let more than that pass since its last one."""
        stream.send()
        self.set_mode(*PX4_OFFBOARD, each=stream)

    def close(self) -> None:
        self.conn.close()


class SetpointStream:
    """An offboard setpoint stream: calling it calls send(t) once 1/rate of vehicle time has passed since
    the last one, or 1/rate of wall time when the vehicle's clock (which only telemetry moves) has not
    got there: a station whose telemetry stalls keeps streaming, as MAVSDK's wall-clock thread does,
    while the vehicle's clock runs on. ``send()`` sends one now."""

    def __init__(self, gs: GroundStation, send: Callable[[float], None], rate_hz: float) -> None:
        self.gs = gs
        self._send = send
        self.period = 1.0 / rate_hz
        self.next_t = -1.0
        self.next_wall = -math.inf

    def __call__(self) -> None:
        if self.gs.t >= self.next_t or time.monotonic() >= self.next_wall:
            self.send()

    def send(self) -> None:
        gs = self.gs
        self.next_t = gs.t + self.period
        self.next_wall = time.monotonic() + self.period
        self._send(gs.t)
