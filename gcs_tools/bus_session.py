"""The zenoh side of a session, for tests, benchmarks and demos: a router and a bridge as real
processes (``tri-gcs router``, ``tri-gcs bridge``) on free ports, stopped (and waited for) after.

    with RouterProcess() as router, BridgeProcess(router.endpoint, udp_port) as bridge:
        ...                       # router.stop(); router.start(): the same port, for a router that comes back

Also ``stop_on_signals``, which every command holding a zenoh session (router, bridge, fleet watch)
runs its loop in.
"""

from __future__ import annotations

import contextlib
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from types import TracebackType
from typing import IO, Any

START_S = 30.0
STOP_S = 10.0


@contextlib.contextmanager
def stop_on_signals() -> Iterator[threading.Event]:
    """An event set by SIGINT / SIGTERM while inside (the previous handlers come back after), so a command
    that holds a zenoh session can leave its loop and close the session instead of dying in it."""
    stop = threading.Event()

    def on_signal(signum: int, frame: Any) -> None:
        stop.set()

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def spawn(cmd: Sequence[str], ready: str, timeout_s: float = START_S, prefix: Sequence[str] = (),
          stderr: IO[str] | int | None = None) -> tuple[subprocess.Popen[str], str]:
    """Start cmd (behind prefix, e.g. ``ip netns exec NS``) and wait for the stdout line containing ready."""
    proc = subprocess.Popen([*prefix, *cmd], stdout=subprocess.PIPE, stderr=stderr, text=True, bufsize=1)
    return proc, wait_ready(proc, cmd, ready, timeout_s)


def wait_ready(proc: subprocess.Popen[str], cmd: Sequence[str], ready: str, timeout_s: float = START_S) -> str:
    """The first stdout line of proc containing ready (the process is finished if it never comes)."""
    deadline = time.monotonic() + timeout_s
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            if proc.poll() is not None:
                raise RuntimeError(f"{' '.join(cmd[:4])} exited with code {proc.returncode} before {ready!r}")
            continue
        if ready in line:
            return line.strip()
    finish(proc)
    raise RuntimeError(f"{' '.join(cmd[:4])} did not print {ready!r} within {timeout_s:g} s")


def finish(proc: subprocess.Popen[Any] | None, sig: int = signal.SIGINT, timeout_s: float = STOP_S) -> int | None:
    """Signal, wait, kill if it will not go; the exit code (None if it had to be killed)."""
    if proc is None:
        return None
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            return None
    if proc.stdout is not None:
        proc.stdout.close()
    return proc.returncode


class RouterProcess:
    def __init__(self, listen: str = "tcp/127.0.0.1:0", prefix: Sequence[str] = (),
                 extra_listen: Sequence[str] = (), stderr: IO[str] | int | None = None) -> None:
        self.listen = [listen, *extra_listen]
        self.prefix = list(prefix)
        self.stderr = stderr
        self.proc: subprocess.Popen[str] | None = None
        self.locators: list[str] = []

    @property
    def endpoint(self) -> str:
        return self.locators[0]

    def start(self) -> str:
        """Start (again: on the ports it had, so its clients find it where it was)."""
        listen = self.locators or self.listen
        cmd = [sys.executable, "-m", "gcs_tools.cli", "router"]
        for loc in listen:
            cmd += ["--listen", loc]
        self.proc, line = spawn(cmd, " listening on ", prefix=self.prefix, stderr=self.stderr)
        self.locators = line.rsplit(" listening on ", 1)[1].split(",")
        return self.endpoint

    def stop(self, sig: int = signal.SIGINT) -> int | None:
        code = finish(self.proc, sig)
        self.proc = None
        return code

    def __enter__(self) -> RouterProcess:
        self.start()
        return self

    def __exit__(self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        self.stop()


class BridgeProcess:
    def __init__(self, zenoh: str, udp: Sequence[str], sysids: Sequence[int] = (), prefix: Sequence[str] = (),
                 stderr: IO[str] | int | None = None) -> None:
        self.cmd = [sys.executable, "-m", "gcs_tools.cli", "bridge", "--zenoh", zenoh]
        for u in udp:
            self.cmd += ["--udp", u]
        for n in sysids:
            self.cmd += ["--sysid", str(n)]
        self.prefix = list(prefix)
        self.stderr = stderr
        self.proc: subprocess.Popen[str] | None = None

    def start(self) -> None:
        self.proc, _ = spawn(self.cmd, "tri-gcs bridge: ", prefix=self.prefix, stderr=self.stderr)

    def stop(self) -> int | None:
        code = finish(self.proc)
        self.proc = None
        return code

    def __enter__(self) -> BridgeProcess:
        self.start()
        return self

    def __exit__(self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        self.stop()
