"""Start a tri-sil pair on free ports with a connected GroundStation; stop everything after.

Used by the demo, the scenario tools and the SIL tests:

    with SilSession(speed="4", seed=1, tlog=path) as (sil, gs):
        ensure_airborne(gs) ...
"""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
from pathlib import Path
from types import TracebackType
from typing import IO

from gcs_tools.client import GroundStation
from mavlink_dialect.signing_key import load_key


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class SilSession:
    def __init__(self, speed: str = "1", seed: int = 0, airframe: str = "tilt_tri_2dof",
                 tlog: str | Path | None = None, extra_args: list[str] | None = None,
                 log: IO[str] | None = None, signing_key_file: str | Path | None = None, sysid: int = 1,
                 estimator: str | None = None) -> None:
        """estimator: the autopilot's by name (tri-sil --estimator), None: the airframe's."""
        self.gcs_port = free_udp_port()
        self.sysid = sysid
        self.cmd = [sys.executable, "-m", "autopilot.sil", "--airframe", airframe, "--speed", speed,
                    "--seed", str(seed), "--mavlink", f"udpout:127.0.0.1:{self.gcs_port}", "--mavlink-port", "0",
                    "--sysid", str(sysid), "--quiet"]
        if tlog is not None:
            self.cmd += ["--tlog", str(tlog)]
        self.signing_key = None if signing_key_file is None else load_key(signing_key_file)
        if signing_key_file is not None:
            self.cmd += ["--signing-key-file", str(signing_key_file)]
        if estimator is not None:
            self.cmd += ["--estimator", estimator]
        self.cmd += extra_args or []
        self.log = log
        self.proc: subprocess.Popen[str] | None = None
        self.gs: GroundStation | None = None

    def __enter__(self) -> tuple[SilSession, GroundStation]:
        out = self.log if self.log is not None else subprocess.DEVNULL
        self.gs = GroundStation(f"udpin:127.0.0.1:{self.gcs_port}", signing_key=self.signing_key)
        self.gs.target_system = self.sysid
        self.proc = subprocess.Popen(self.cmd, stdout=out, stderr=out, text=True)
        return self, self.gs

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self) -> int:
        if self.proc is None:
            return 0
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return int(self.proc.returncode or 0)

    def __exit__(self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        try:
            self.stop()
        finally:
            if self.gs is not None:
                self.gs.close()
