"""Every command that opens a zenoh session exits promptly when asked (an open session keeps the
interpreter alive: each must close it), and those given a duration end by themselves. Started side
by side, each asked to stop once it is up, in the state where a forgotten session would hang it:
a bridge, a simulator waiting for its autopilot, an autopilot waiting for its simulator, an autopilot
whose router is not there (retrying), the router; fleet watch ends at its --seconds. (tri-sil with a
zenoh sim link: tests/test_zenoh_sil.py; tri-sil --fleet: tests/test_zenoh_fleet.py.)"""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time

import pytest

pytest.importorskip("zenoh")

from gcs_tools.bus_session import RouterProcess, finish, wait_ready  # noqa: E402

PY = sys.executable
PROMPT_S = 5.0  # from the signal to the exit, on a loaded 2-core machine


def handles_sigterm(pid: int) -> bool:
    """The process has installed its own SIGTERM handler (/proc: SigCgt), i.e. it is past its imports."""
    with open(f"/proc/{pid}/status") as f:
        caught = next(line for line in f if line.startswith("SigCgt:")).split()[1]
    return bool(int(caught, 16) & (1 << (signal.SIGTERM - 1)))


def dead_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_every_zenoh_command_exits_promptly() -> None:
    with RouterProcess() as router:
        r = router.endpoint
        started: list[tuple[str, subprocess.Popen[str], int]] = []
        try:
            cases = [
                ("bridge", [PY, "-m", "gcs_tools.cli", "bridge", "--zenoh", r, "--udp", "udpin:127.0.0.1:0"],
                 "tri-gcs bridge: ", signal.SIGINT),
                ("tri-sim waiting", [PY, "-m", "simulator.main", "--link", f"zenoh:{r}", "--sysid", "9"],
                 "listening on zenoh:", signal.SIGTERM),
            ]
            for name, cmd, _, sig in cases:  # side by side: their start-ups overlap
                started.append((name, subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                                       text=True, bufsize=1), sig))
            for (_, cmd, ready, _), (_, proc, _) in zip(cases, started, strict=True):
                wait_ready(proc, cmd, ready)
            # no simulator on the bus: it waits for one (up to 20 s); a router that is not there: it retries
            for name, cmd in [("tri-autopilot waiting", [PY, "-m", "autopilot.main", "--sim", f"zenoh:{r}",
                                                         "--sysid", "7", "--mavlink", "none"]),
                              ("tri-autopilot retrying", [PY, "-m", "autopilot.main", "--sim", f"zenoh:{r}",
                                                          "--sysid", "7", "--zenoh", f"tcp/127.0.0.1:{dead_port()}",
                                                          "--mavlink", "none"])]:
                started.append((name, subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                                       text=True), signal.SIGTERM))
            deadline = time.monotonic() + 30.0
            while not all(handles_sigterm(p.pid) for _, p, _ in started):  # past their imports
                assert time.monotonic() < deadline, "a command never installed its signal handlers"
                time.sleep(0.1)
            time.sleep(0.5)  # into the waits
            asked = time.monotonic()
            for _, proc, sig in started:
                assert proc.poll() is None
                proc.send_signal(sig)
            slow = []
            for name, proc, _ in started:
                try:
                    code = proc.wait(timeout=max(0.1, asked + PROMPT_S - time.monotonic()))
                except subprocess.TimeoutExpired:
                    slow.append(name)
                    continue
                assert code == 0, (name, code)
            assert not slow, f"still running {PROMPT_S:g} s after the signal: {slow}"
            start = time.monotonic()
            watch = subprocess.run([PY, "-m", "gcs_tools.cli", "fleet", "watch", "--zenoh", r, "--seconds", "0.5"],
                                   capture_output=True, text=True, timeout=30)
            assert watch.returncode == 0 and time.monotonic() - start < 10.0
        finally:
            for _, proc, _ in started:
                finish(proc)
        start = time.monotonic()  # the router itself, with its clients gone
        assert router.stop(signal.SIGTERM) == 0 and time.monotonic() - start < PROMPT_S
