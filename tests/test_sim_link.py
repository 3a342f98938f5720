"""tri-sim as a real process, driven over TCP by a scripted fake autopilot."""

from __future__ import annotations

import os
import random
import re
import select
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

from mavlink_dialect import mavlink, new_mav

PERIOD_US = 4000
EVERY_PERIOD = ["TRI_LOCAL_TRUTH", "TRI_ACTUATOR_STATE"]
SLOW = ["HIL_STATE_QUATERNION", "TRI_SIM_STATUS", "HIL_GPS"]


@contextmanager
def tri_sim(*extra: str) -> Iterator[tuple[subprocess.Popen[str], int]]:
    """Start ``python -m simulator.main --port 0 ...``; always reaped, never orphaned."""
    cmd = [sys.executable, "-m", "simulator.main", "--port", "0", "--speed", "max", *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        ready, _, _ = select.select([proc.stdout], [], [], 20.0)
        assert ready, "tri-sim did not print its listening line"
        line = proc.stdout.readline()
        assert line.startswith("tri-sim: listening on tcp:127.0.0.1:"), line
        yield proc, int(line.strip().rsplit(":", 1)[1])
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for f in (proc.stdout, proc.stderr):
            if f is not None:
                f.close()


def stop(proc: subprocess.Popen[str]) -> str:
    """SIGTERM, expect exit 0; returns stderr."""
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err
    return err


class FakeAutopilot:
    def __init__(self, port: int) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=10)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.mav = new_mav(1, 1)
        self.pending: list[Any] = []

    def _fill(self, timeout: float) -> bool:
        self.sock.settimeout(timeout)
        try:
            data = self.sock.recv(65536)
        except TimeoutError:
            return False
        assert data, "tri-sim closed the connection"
        self.pending.extend(self.mav.parse_buffer(data) or [])
        return True

    def next_message(self, timeout: float = 10.0) -> Any | None:
        deadline = time.monotonic() + timeout
        while not self.pending:
            left = deadline - time.monotonic()
            if left <= 0 or not self._fill(left):
                return None
        return self.pending.pop(0)

    def read_batch(self, timeout: float = 10.0) -> list[Any]:
        """Messages up to and including the next HIL_SENSOR."""
        batch = []
        while True:
            m = self.next_message(timeout)
            assert m is not None, f"no HIL_SENSOR within {timeout} s (got {[x.get_type() for x in batch]})"
            batch.append(m)
            if m.get_type() == "HIL_SENSOR":
                return batch

    def answer(self, stamp: int, controls: list[float] | None = None, armed: bool = True) -> None:
        c = controls if controls is not None else [0.0] * 16
        msg = mavlink.MAVLink_hil_actuator_controls_message(stamp, c, 128 if armed else 0, 1)
        self.sock.sendall(msg.pack(self.mav))

    def send_raw(self, data: bytes) -> None:
        self.sock.sendall(data)

    def close(self) -> None:
        self.sock.close()


def test_lockstep_timestamps_order_and_contents() -> None:
    with tri_sim() as (proc, port):
        ap = FakeAutopilot(port)
        stamps = []
        for k in range(500):  # 2 s of sim time
            batch = ap.read_batch()
            names = [m.get_type() for m in batch]
            expected = EVERY_PERIOD + (SLOW if k % 25 == 0 else []) + ["HIL_SENSOR"]
            assert names == expected, (k, names)
            t = batch[0].time_usec
            assert all(m.time_usec == t for m in batch)
            assert all(m.get_srcSystem() == 1 and m.get_srcComponent() == 25 for m in batch)
            stamps.append(t)
            by = {m.get_type(): m for m in batch}
            assert by["TRI_LOCAL_TRUTH"].on_ground == 1
            assert by["HIL_SENSOR"].fields_updated == 0x1FFF
            assert by["HIL_SENSOR"].zacc == pytest.approx(-9.81, abs=0.2)
            assert list(by["TRI_LOCAL_TRUTH"].q) == [1.0, 0.0, 0.0, 0.0] and by["TRI_LOCAL_TRUTH"].yawspeed == 0.0
            if k % 25 == 0:
                assert by["HIL_STATE_QUATERNION"].zacc == pytest.approx(-1000, abs=2)
                assert by["HIL_GPS"].fix_type == 3
                # the airframe's u-blox model: 0.5 m (1 sigma) of noise, 1e-7 deg of latitude is 1.1 cm;
                # eph says so (cm)
                assert abs(by["HIL_GPS"].lat - 473977420) < 250 and by["HIL_GPS"].eph == 50
            ap.answer(t)  # armed, zero thrust: stays on the ground
        assert stamps == [k * PERIOD_US for k in range(500)]
        ap.close()
        err = stop(proc)
        # SIGTERM lands while the sim integrates around the 500th answer: within a period of it
        periods = int(re.search(r"(\d+) periods", err).group(1))
        assert periods in (499, 500, 501) and "stale actuator frames 0" in err


def test_stale_and_duplicate_actuator_frames_do_not_advance_time() -> None:
    with tri_sim("--resend-timeout", "0.2") as (proc, port):
        ap = FakeAutopilot(port)
        for _ in range(3):
            ap.answer(ap.read_batch()[-1].time_usec)
        t = ap.read_batch()[-1].time_usec
        assert t == 3 * PERIOD_US
        ap.answer(t - PERIOD_US)  # stale
        ap.answer(t + PERIOD_US)  # from the future
        ap.answer(123)  # nonsense
        # nothing advances: at most the same HIL_SENSOR comes again (resend after 0.2 s)
        end = time.monotonic() + 0.7
        resent = []
        while (m := ap.next_message(max(0.0, end - time.monotonic()))) is not None:
            resent.append(m)
        assert resent, "the unanswered HIL_SENSOR is sent again"
        assert all(m.get_type() == "HIL_SENSOR" and m.time_usec == t for m in resent)
        ap.answer(t)
        ap.answer(t)  # duplicate of the good answer: must not advance a second period
        nxt = ap.read_batch()
        assert nxt[0].time_usec == t + PERIOD_US
        end = time.monotonic() + 0.5
        while (m := ap.next_message(max(0.0, end - time.monotonic()))) is not None:
            assert m.get_type() == "HIL_SENSOR" and m.time_usec == t + PERIOD_US  # only resends
        ap.close()
        err = stop(proc)
        assert "stale actuator frames 4" in err, err


def test_garbage_on_the_socket_does_not_kill_the_sim() -> None:
    rng = random.Random(5)
    with tri_sim("--resend-timeout", "0.1") as (proc, port):
        ap = FakeAutopilot(port)
        t = -1
        for k in range(200):
            batch = ap.read_batch()
            stamp = batch[-1].time_usec
            if stamp == t:  # a resend after garbage swallowed our answer
                ap.answer(stamp)
                continue
            t = stamp
            if k % 10 == 0:
                junk = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 400)))
                ap.send_raw(junk + b"\xfd\x09\x00")  # and a dangling start of frame
            ap.answer(t)
        assert t > 100 * PERIOD_US
        assert proc.poll() is None
        ap.close()
        err = stop(proc)
        bad = int(err.split("bad frames ")[1].split(",")[0])
        assert bad > 0


def _scripted_controls(k: int) -> list[float]:
    c = [0.0] * 16
    for i in range(3):
        c[i] = 0.62 + 0.05 * ((k // 50 + i) % 3)  # above hover: lifts off
        c[3 + i] = 0.2 * ((k // 30 + i) % 3 - 1)
        c[6 + i] = -0.15 * ((k // 40 + i) % 3 - 1)
    if k == 137:
        c[4] = float("nan")  # non-finite input is handled, deterministically
    return c


def _record_run(seed: int, periods: int) -> tuple[list[bytes], list[bytes]]:
    truth: list[bytes] = []
    sensors: list[bytes] = []
    with tri_sim("--seed", str(seed)) as (proc, port):
        ap = FakeAutopilot(port)
        for k in range(periods):
            batch = ap.read_batch()
            for m in batch:
                if m.get_type() == "TRI_LOCAL_TRUTH":
                    truth.append(bytes(m.get_msgbuf()))
                elif m.get_type() == "HIL_SENSOR":
                    sensors.append(bytes(m.get_msgbuf()))
            ap.answer(batch[-1].time_usec, _scripted_controls(k))
        ap.close()
        stop(proc)
    return truth, sensors


def test_same_seed_same_inputs_give_identical_bytes() -> None:
    a = _record_run(11, 400)
    b = _record_run(11, 400)
    assert a == b
    # and the run did something: it left the ground
    assert a[0][0] != a[0][-1]
    c = _record_run(12, 50)
    assert c[1] != a[1][:50]  # another seed, other sensor noise


def reconnect(port: int, attempts: int = 200) -> tuple[FakeAutopilot, list[Any]]:
    """A new connection and its first batch. Until tri-sim has seen the old peer go, it accepts
    and closes a second one at once: retry on that refusal instead of sleeping."""
    for _ in range(attempts):
        ap = FakeAutopilot(port)
        try:
            return ap, ap.read_batch()
        except (AssertionError, ConnectionResetError):
            ap.close()
    raise AssertionError(f"tri-sim refused {attempts} reconnections")


def test_disconnect_freezes_state_and_reconnect_resumes() -> None:
    with tri_sim() as (proc, port):
        ap = FakeAutopilot(port)
        for _ in range(10):
            ap.answer(ap.read_batch()[-1].time_usec)
        t = ap.read_batch()[-1].time_usec
        ap.close()  # unanswered
        ap2, batch = reconnect(port)
        assert batch[0].time_usec == t
        ap2.answer(t)
        assert ap2.read_batch()[0].time_usec == t + PERIOD_US
        ap2.close()
        err = stop(proc)
        assert "disconnected" in err and err.count("autopilot connected") == 2


def test_fault_command_switches_the_disturbance_on_at_the_next_period() -> None:
    with tri_sim() as (proc, port):
        ap = FakeAutopilot(port)
        batch = ap.read_batch()
        status = next(m for m in batch if m.get_type() == "TRI_SIM_STATUS")
        assert status.disturbance_active == 0 and status.faults_active == 0
        fault = mavlink.MAVLink_tri_sim_fault_message(1, 25, mavlink.TRI_FAULT_DISTURBANCE_PROFILE, 0, 0.0, 1)
        ap.send_raw(fault.pack(ap.mav))
        ap.answer(batch[-1].time_usec)
        for _ in range(24):
            ap.answer(ap.read_batch()[-1].time_usec)
        batch = ap.read_batch()
        status = next(m for m in batch if m.get_type() == "TRI_SIM_STATUS")
        assert status.disturbance_active == 1
        assert status.faults_active == 1 << mavlink.TRI_FAULT_DISTURBANCE_PROFILE
        assert status.disturbance[3] == pytest.approx(1.7)
        clear = mavlink.MAVLink_tri_sim_fault_message(1, 25, mavlink.TRI_FAULT_CLEAR_ALL, 0, 0.0, 0)
        ap.send_raw(clear.pack(ap.mav))
        ap.answer(batch[-1].time_usec)
        for _ in range(24):
            ap.answer(ap.read_batch()[-1].time_usec)
        batch = ap.read_batch()
        status = next(m for m in batch if m.get_type() == "TRI_SIM_STATUS")
        assert status.disturbance_active == 0 and status.faults_active == 0
        ap.close()
        stop(proc)


def test_duration_ends_the_run_and_port_file(tmp_path: Path) -> None:
    port_file = tmp_path / "port"
    with tri_sim("--duration", "0.2", "--port-file", str(port_file)) as (proc, port):
        assert int(port_file.read_text()) == port
        ap = FakeAutopilot(port)
        for _ in range(50):
            ap.answer(ap.read_batch()[-1].time_usec)
        _, err = proc.communicate(timeout=10)
        assert proc.returncode == 0
        assert "sim time 0.200 s, 50 periods" in err
        ap.close()


def test_sigint_while_waiting_for_an_autopilot_exits_cleanly() -> None:
    with tri_sim() as (proc, _port):
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=10)
        assert proc.returncode == 0
        assert "sim time 0.000 s, 0 periods" in err


def test_realtime_mode_runs_on_the_wall_clock() -> None:
    with tri_sim("--realtime") as (proc, port):
        ap = FakeAutopilot(port)
        start = time.monotonic()
        stamps = []
        while time.monotonic() - start < 0.5:
            batch = ap.read_batch()
            stamps.append(batch[-1].time_usec)
            if len(stamps) % 2:  # answer only every other period: the sim does not wait
                ap.answer(batch[-1].time_usec)
        # unanswered periods did not stall it, and time only moves forward
        assert len(stamps) > 2
        assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
        ap.close()
        err = stop(proc)
        assert "deadline misses" in err and "periods on held controls" in err


def test_listen_fd_serves_an_inherited_socket_and_refuses_anything_else() -> None:
    """tri-sil binds the sim link's socket and hands it down (--listen-fd) so both processes start at once:
    tri-sim serves the inherited listening socket; a descriptor that is not one is refused, code 2."""
    for fd_kind in ("closed", "not a socket"):
        with open(os.devnull) as f:
            fd = f.fileno() if fd_kind == "not a socket" else 1000
            proc = subprocess.run([sys.executable, "-m", "simulator.main", "--listen-fd", str(fd), "--speed", "max"],
                                  capture_output=True, text=True, timeout=30, pass_fds=(f.fileno(),))
        assert proc.returncode == 2 and "not a listening TCP socket" in proc.stderr, (fd_kind, proc.stderr)
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen(1)
        port = listener.getsockname()[1]
        proc = subprocess.Popen([sys.executable, "-m", "simulator.main", "--listen-fd", str(listener.fileno()),
                                 "--speed", "max"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                pass_fds=(listener.fileno(),))
    try:  # our copy is closed: the connection is the child's to accept
        ap = FakeAutopilot(port)
        names = [m.get_type() for m in ap.read_batch()]
        assert names[-1] == "HIL_SENSOR" and proc.stdout is not None
        assert proc.stdout.readline().strip() == f"tri-sim: listening on tcp:127.0.0.1:{port}"
        ap.close()
    finally:
        stop(proc)
