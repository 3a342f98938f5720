"""The simulator's link ending is a failsafe of the autopilot, not its crash (issue 9, item 2).

Unit level: SimClient against a TCP server socket the test controls, for each way a link ends
(EOF, reset on recv and on send, garbage only, silence, frames but no HIL_SENSOR), and the
watchdog's limits on synthetic clocks. Process level: tri-sim and tri-autopilot started apart,
a pymavlink ground station on an ephemeral port flies, tri-sim is SIGKILLed (or SIGSTOPped)
mid-flight; then through tri-sil. Every wall-clock bound below only guards against a hang.
"""

from __future__ import annotations

import contextlib
import os
import random
import select
import signal
import socket
import struct
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from autopilot.sim_client import CLOSED, GARBAGE, RESET, SILENT, SimClient, SimLinkLost
from autopilot.timing import LOCKSTEP_FLOOR_S, REALTIME_FLOOR_S, SILENCE_PERIODS, SilenceWatchdog
from gcs_tools.client import GroundStation
from gcs_tools.flight import ensure_airborne
from gcs_tools.sil_session import free_udp_port
from mavlink_dialect import mavlink as ml
from mavlink_dialect import new_mav

PERIOD_S = 0.004
EXIT_SIM_LINK_LOST = 3
HANG_S = 10.0  # far beyond any limit: only a hang gets there


# --- the watchdog, on a synthetic clock ------------------------------------------------------

def test_realtime_limit_is_three_periods_or_the_floor():
    wd = SilenceWatchdog(PERIOD_S, lockstep=False, now=0.0)
    assert wd.limit_s == wd.start_s and wd.deadline == wd.start_s  # nothing heard yet: start-up
    wd.heard(1.0)
    assert wd.limit_s == max(SILENCE_PERIODS * PERIOD_S, REALTIME_FLOOR_S)
    assert wd.deadline == pytest.approx(1.0 + wd.limit_s)
    wd.answered(1.05)  # real time: our own sends say nothing about the simulator
    assert wd.deadline == pytest.approx(1.0 + wd.limit_s)
    slow = SilenceWatchdog(0.1, lockstep=False, now=0.0)  # a 10 Hz loop: 3 periods exceed the floor
    slow.heard(0.0)
    assert slow.limit_s == pytest.approx(0.3)


def test_lockstep_limit_counts_from_the_answer_and_follows_the_pacing():
    wd = SilenceWatchdog(PERIOD_S, lockstep=True, now=0.0)
    t = 0.0
    for _ in range(5):
        wd.heard(t)
        wd.answered(t + 0.002)  # the autopilot's own tick took 2 ms
        t += 0.004
    assert wd.limit_s == LOCKSTEP_FLOOR_S
    assert wd.deadline == pytest.approx(t - 0.004 + 0.002 + LOCKSTEP_FLOOR_S)
    for _ in range(100):  # --speed 0.01: a tick every 0.4 s of wall time
        t += 0.4
        wd.heard(t)
        wd.answered(t)
    assert wd.limit_s == pytest.approx(SILENCE_PERIODS * 0.4, rel=0.01)
    assert wd.longest_silence_s == pytest.approx(0.402)  # from the last 2 ms-late answer at 250 Hz


# --- SimClient against a server socket the test controls -----------------------------------

class FakeSim:
    """A listening socket standing in for tri-sim; frames from sysid 1 / compid 25."""

    def __init__(self) -> None:
        self.listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.listener.bind(("127.0.0.1", 0))
        self.listener.listen(1)
        self.port = int(self.listener.getsockname()[1])
        self.peer: socket.socket | None = None
        self.mav = new_mav(1, 25)
        self.t_us = 0

    def accept(self) -> None:
        self.listener.settimeout(HANG_S)
        self.peer, _ = self.listener.accept()

    def send(self, data: bytes) -> None:
        assert self.peer is not None
        self.peer.sendall(data)

    def batch(self) -> bytes:
        """One period's frames, HIL_SENSOR last, as tri-sim sends them."""
        self.t_us += 4000
        truth = ml.MAVLink_tri_local_truth_message(self.t_us, 0, 0, 0, 0, 0, 0, 1)
        sensor = ml.MAVLink_hil_sensor_message(self.t_us, 0, 0, -9.81, 0, 0, 0, 0.2, 0, 0.4, 1013, 0, 0, 20,
                                               0x1FFF, 0)
        return truth.pack(self.mav) + sensor.pack(self.mav)

    def other_frame(self) -> bytes:
        return ml.MAVLink_tri_local_truth_message(self.t_us, 0, 0, 0, 0, 0, 0, 1).pack(self.mav)

    def reset(self) -> None:
        """Close with an RST (SO_LINGER 0), as a killed process with unread input does."""
        assert self.peer is not None
        self.peer.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        self.peer.close()
        self.peer = None

    def close(self) -> None:
        for s in (self.peer, self.listener):
            if s is not None:
                s.close()


@contextlib.contextmanager
def linked(lockstep: bool = False, floor_s: float = 0.05) -> Iterator[tuple[FakeSim, SimClient]]:
    sim = FakeSim()
    client = None
    try:
        client = SimClient.connect("127.0.0.1", sim.port, connect_timeout_s=5.0)
        sim.accept()
        client.watch(PERIOD_S, lockstep=lockstep, floor_s=floor_s)
        sim.send(sim.batch())
        ticks = [m for m in receive_until_tick(client)]
        assert ticks, "the first batch did not arrive"
        yield sim, client
    finally:
        if client is not None:
            client.close()
        sim.close()


def receive_until_tick(client: SimClient) -> list[Any]:
    deadline = time.monotonic() + HANG_S
    while time.monotonic() < deadline:
        msgs = client.receive(0.05)
        if any(m.get_type() == "HIL_SENSOR" for m in msgs):
            return msgs
    return []


def lost_while_receiving(client: SimClient, feed=None) -> tuple[SimLinkLost, float]:
    """Poll as the real-time loop does (feed() once per period) until the link is declared lost."""
    start = time.monotonic()
    while time.monotonic() - start < HANG_S:
        if feed is not None:
            feed()
        try:
            client.receive(PERIOD_S)
        except SimLinkLost as e:
            return e, time.monotonic() - start
    raise AssertionError("the link was never declared lost")


def test_eof_is_closed():
    with linked() as (sim, client):
        assert sim.peer is not None
        sim.peer.close()
        sim.peer = None
        lost, _ = lost_while_receiving(client)
        assert lost.cause == CLOSED and "EOF" in lost.reason


def test_reset_on_recv():
    with linked() as (sim, client):
        sim.reset()
        lost, _ = lost_while_receiving(client)
        assert lost.cause == RESET and "ConnectionResetError" in lost.reason


def test_reset_on_send():
    with linked() as (sim, client):
        sim.reset()
        time.sleep(0.05)  # the RST has arrived; nothing has read it yet
        answer = ml.MAVLink_hil_actuator_controls_message(4000, [0.0] * 16, 0, 1)
        with pytest.raises(SimLinkLost) as e:
            for _ in range(3):  # the first send after an RST may still be accepted by the kernel
                client.send(answer)
        assert e.value.cause == RESET and "on send" in e.value.reason
        assert not client.try_send(answer)  # the last word to a dead link never raises


@pytest.mark.parametrize("with_markers", [False, True])
def test_garbage_only(with_markers):
    rng = random.Random(4)

    def feed() -> None:
        junk = bytearray(b"\x55" * 64 if not with_markers else rng.randbytes(64))
        if with_markers:  # headers promising long frames, and frames with bad CRCs
            junk += bytes([0xFD, 250, 0, 0, 0, 1, 25, 0x6B, 0, 0])
        sim.send(bytes(junk))

    with linked(floor_s=0.05) as (sim, client):
        lost, waited = lost_while_receiving(client, feed)
        assert lost.cause == GARBAGE and "no valid frame" in lost.reason, lost.reason
        assert waited >= 0.05 * 0.9  # not before the limit
        assert client.bad_frames > 0


def test_silence():
    with linked(floor_s=0.05) as (sim, client):
        lost, waited = lost_while_receiving(client)
        assert lost.cause == SILENT and "no data" in lost.reason
        assert waited >= 0.05 * 0.9


def test_frames_but_no_hil_sensor_is_silence():
    with linked(floor_s=0.05) as (sim, client):
        lost, _ = lost_while_receiving(client, lambda: sim.send(sim.other_frame()))
        assert lost.cause == SILENT and "no HIL_SENSOR" in lost.reason


def test_a_healthy_link_is_not_lost():
    with linked(floor_s=0.05) as (sim, client):
        for _ in range(50):
            sim.send(sim.batch())
            assert receive_until_tick(client)


def test_lockstep_silence_counts_from_the_answer():
    with linked(lockstep=True, floor_s=0.05) as (sim, client):
        time.sleep(0.2)  # the autopilot's own tick is slow: the simulator is not to blame
        client.send(ml.MAVLink_hil_actuator_controls_message(sim.t_us, [0.0] * 16, 0, 1))
        assert client.watchdog.deadline > time.monotonic()
        lost, waited = lost_while_receiving(client)
        assert lost.cause == SILENT and waited >= 0.05 * 0.9


def test_nothing_ever_sent_is_silence_after_the_start_up_limit():
    sim = FakeSim()
    client = SimClient.connect("127.0.0.1", sim.port, connect_timeout_s=5.0, watchdog=SilenceWatchdog(
        PERIOD_S, lockstep=True, start_s=0.2))
    try:
        sim.accept()
        lost, waited = lost_while_receiving(client)
        assert lost.cause == SILENT and waited >= 0.2 * 0.9
    finally:
        client.close()
        sim.close()


# --- real processes ---------------------------------------------------------------------------

PY = sys.executable


class Pair:
    """tri-sim and tri-autopilot as separate processes, a GroundStation on an ephemeral UDP port."""

    def __init__(self, tmp: Path, mode: str, grace_s: float = 1.0) -> None:
        self.mode = mode
        sim_cmd = [PY, "-m", "simulator.main", "--port", "0", "--quiet", "--seed", "2"]
        ap_extra = ["--sim-loss-grace", str(grace_s)]
        if mode == "realtime":
            sim_cmd.append("--realtime")
            ap_extra.append("--realtime")
        else:
            sim_cmd += ["--speed", mode]
        self.procs: list[subprocess.Popen[Any]] = []
        self.gs: GroundStation | None = None
        self.sim_err = open(tmp / "sim.err", "w+")  # noqa: SIM115 (closed in close())
        self.ap_err = open(tmp / "ap.err", "w+")  # noqa: SIM115
        self.sim = self._start(sim_cmd, stdout=subprocess.PIPE, stderr=self.sim_err)
        assert self.sim.stdout is not None
        ready, _, _ = select.select([self.sim.stdout], [], [], 20.0)
        assert ready, "tri-sim did not print its listening line"
        port = int(self.sim.stdout.readline().strip().rsplit(":", 1)[1])
        gcs_port = free_udp_port()
        self.gs = GroundStation(f"udpin:127.0.0.1:{gcs_port}", link_timeout_s=20.0)
        self.ap = self._start([PY, "-m", "autopilot.main", "--sim", f"tcp:127.0.0.1:{port}", "--mavlink",
                               f"udpout:127.0.0.1:{gcs_port}", "--mavlink-port", "0", "--quiet", *ap_extra],
                              stdout=subprocess.DEVNULL, stderr=self.ap_err)

    def _start(self, cmd: list[str], **kw: Any) -> subprocess.Popen[Any]:
        p = subprocess.Popen(cmd, text=True, **kw)
        self.procs.append(p)
        return p

    def ap_stderr(self) -> str:
        self.ap_err.flush()
        self.ap_err.seek(0)
        return self.ap_err.read()

    def close(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                p.kill()  # also ends a SIGSTOPped process
            p.wait(timeout=HANG_S)
            if p.stdout is not None:
                p.stdout.close()
        if self.gs is not None:
            self.gs.close()
        self.sim_err.close()
        self.ap_err.close()


@contextlib.contextmanager
def flying_pair(tmp: Path, mode: str, grace_s: float = 1.0, fly: bool = True) -> Iterator[Pair]:
    pair = Pair(tmp, mode, grace_s)
    try:
        assert pair.gs is not None
        pair.gs.wait_heartbeat()
        if fly:
            ensure_airborne(pair.gs, 2.0)
            pair.gs.wait_sim_time(0.5)
            assert pair.gs.armed
        pair.gs.statustexts.clear()
        yield pair
    finally:
        pair.close()


def watch_failsafe(pair: Pair, t0: float) -> dict[str, float]:
    """Pump the ground station until the autopilot has exited; the wall times of what it saw."""
    gs = pair.gs
    assert gs is not None
    seen: dict[str, float] = {}
    status_after: list[int] = []

    def on(msg: Any) -> None:  # the HEARTBEATs that follow the announcement
        if msg.get_type() == "HEARTBEAT" and any("simulator link lost" in s for s in gs.statustexts):
            status_after.append(int(msg.system_status))

    gs.listeners.append(on)
    while time.monotonic() - t0 < 2 * HANG_S:
        gs.pump(0.002)
        if "statustext" not in seen and any("simulator link lost" in s for s in gs.statustexts):
            seen["statustext"] = time.monotonic() - t0
        if pair.ap.poll() is not None:
            seen["exit"] = time.monotonic() - t0
            break
    gs.pump(0.05)
    assert "statustext" in seen, gs.statustexts
    assert "exit" in seen, "tri-autopilot did not exit"
    assert status_after and status_after[0] == ml.MAV_STATE_EMERGENCY  # it was flying
    assert "HEARTBEAT" in gs.latest and not gs.armed
    health = gs.latest["SYS_STATUS"].onboard_control_sensors_health
    assert health & ~ml.MAV_SYS_STATUS_GEOFENCE == 0  # every sensor unhealthy (no fence: none breached)
    return seen


@pytest.mark.parametrize("mode", ["4", "max", "realtime"])
def test_sigkill_of_the_simulator_mid_flight(tmp_path, mode):
    with flying_pair(tmp_path, mode) as pair:
        t0 = time.monotonic()
        pair.sim.send_signal(signal.SIGKILL)
        seen = watch_failsafe(pair, t0)
        assert pair.ap.returncode == EXIT_SIM_LINK_LOST
        err = pair.ap_stderr()
        assert "Traceback" not in err, err
        assert "tri-autopilot: simulator link lost: " in err
        assert "tri-autopilot: stopped after" in err and "sim link lost (" in err
        assert pair.gs is not None
        assert any(s.startswith("simulator link lost: ") for s in pair.gs.statustexts)
        print(f"\n--speed {mode}: STATUSTEXT {seen['statustext'] * 1e3:.1f} ms and exit "
              f"{seen['exit'] * 1e3:.0f} ms after SIGKILL (grace 1 s)")


@pytest.mark.parametrize("mode", ["4", "realtime"])
def test_a_stalled_simulator_is_lost_by_silence(tmp_path, mode):
    """SIGSTOP: the socket stays open, nothing comes; the watchdog, not the kernel, must see it."""
    with flying_pair(tmp_path, mode) as pair:
        t0 = time.monotonic()
        pair.sim.send_signal(signal.SIGSTOP)
        seen = watch_failsafe(pair, t0)
        assert pair.ap.returncode == EXIT_SIM_LINK_LOST
        err = pair.ap_stderr()
        assert "Traceback" not in err and "simulator link lost: no data for" in err, err
        print(f"\nSIGSTOP at --speed {mode}: STATUSTEXT {seen['statustext'] * 1e3:.1f} ms, "
              f"exit {seen['exit'] * 1e3:.0f} ms (grace 1 s)")


def test_commands_during_the_grace_are_denied(tmp_path):
    with flying_pair(tmp_path, "4", grace_s=2.0, fly=False) as pair:
        gs = pair.gs
        assert gs is not None
        pair.sim.send_signal(signal.SIGKILL)
        gs.wait_until(lambda: any("simulator link lost" in s for s in gs.statustexts), 5, "the STATUSTEXT")
        gs.conn.mav.command_long_send(1, 1, ml.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        deadline = time.monotonic() + HANG_S
        while not any(a.command == ml.MAV_CMD_COMPONENT_ARM_DISARM for a in gs.acks) and time.monotonic() < deadline:
            gs.pump(0.02)
        acks = [a for a in gs.acks if a.command == ml.MAV_CMD_COMPONENT_ARM_DISARM]
        assert acks and acks[-1].result == ml.MAV_RESULT_DENIED
        assert gs.latest["HEARTBEAT"].system_status == ml.MAV_STATE_CRITICAL  # on the ground: not EMERGENCY
        assert pair.ap.wait(timeout=HANG_S) == EXIT_SIM_LINK_LOST


def test_tri_sil_says_which_process_died(tmp_path):
    gcs_port = free_udp_port()
    gs = GroundStation(f"udpin:127.0.0.1:{gcs_port}", link_timeout_s=20.0)
    out = open(tmp_path / "sil.out", "w+")  # noqa: SIM115
    sil = subprocess.Popen([PY, "-m", "autopilot.sil", "--speed", "4", "--mavlink", f"udpout:127.0.0.1:{gcs_port}",
                            "--mavlink-port", "0"], stdout=out, stderr=subprocess.STDOUT, text=True)
    try:
        gs.wait_heartbeat()
        ensure_airborne(gs, 2.0)
        out.flush()
        text = Path(out.name).read_text()
        sim_pid = int(text.split("tri-sil: simulator pid ", 1)[1].split()[0])
        gs.statustexts.clear()
        os.kill(sim_pid, signal.SIGKILL)
        deadline = time.monotonic() + 2 * HANG_S
        while sil.poll() is None and time.monotonic() < deadline:
            gs.pump(0.02)
        assert sil.poll() is not None, "tri-sil did not exit"
        assert sil.returncode == 128 + signal.SIGKILL
        text = Path(out.name).read_text()
        assert "tri-sil: tri-sim was killed by SIGKILL" in text, text
        assert "tri-sil: tri-autopilot exited with code 3 (simulator link lost)" in text, text
        assert "Traceback" not in text, text
        assert any(s.startswith("simulator link lost: ") for s in gs.statustexts)
    finally:
        if sil.poll() is None:
            sil.send_signal(signal.SIGINT)
            try:
                sil.wait(timeout=HANG_S)
            except subprocess.TimeoutExpired:
                sil.kill()
                sil.wait()
        gs.close()
        out.close()
