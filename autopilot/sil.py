"""tri-sil: start tri-sim and tri-autopilot, supervise them, stop both together.

    tri-sil                                  # lockstep at real time, GCS on UDP 14550 / 14540
    tri-sil --speed max --tlog flight.tlog   # as fast as the two processes can exchange
    tri-sil --mavlink udpout:127.0.0.1:15000 --mavlink-port 0   # what the tests do
    tri-sil --zenoh tcp/ROUTER:7447 --sysid 2                   # the vehicle on the bus too
    tri-sil --sim-link zenoh                                    # the sim link over zenoh (peer to peer)
    tri-sil --fleet 3                                           # three pairs, sysids 1..3, on the bus

Ctrl-C (or SIGTERM) stops both; if either process dies, the other is stopped too and
tri-sil exits with the dead one's code (128 + N when signal N killed it), having said which
process died and how. When the simulator dies, the autopilot is given the time of its own
failsafe (it announces the loss to the ground stations and exits with code 3) before it is
stopped; when the simulator ends normally (--duration: code 0) the autopilot is stopped at once.
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import time
from typing import Any

from airframes import available_airframes
from autopilot.timing import SIM_LOSS_GRACE_S

PROFILE_ENV = "TRI_PROFILE_DIR"
STOP_GRACE_S = 5.0
AUTOPILOT_FAILSAFE_WAIT_S = SIM_LOSS_GRACE_S + 3.0  # the autopilot's failsafe, then a margin to exit
AUTOPILOT_EXIT_MEANINGS = {0: "stopped", 1: "could not reach the simulator", 2: "bad arguments or configuration",
                           3: "simulator link lost"}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tri-sil", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--airframe", default="tilt_tri_2dof",
                   help=f"airframe: {', '.join(available_airframes())}, or the path of an airframe YAML")
    p.add_argument("--speed", default="1", help="lockstep speed factor: 1 (default), N, or max")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--realtime", action="store_true", help="free-running wall-clock mode instead of lockstep")
    p.add_argument("--rt-priority", type=int, default=None, metavar="N",
                   help="with --realtime: both processes at SCHED_FIFO priority N with locked memory, where "
                        "permitted (said at start-up when not)")
    p.add_argument("--sim-port", type=int, default=0, help="simulator TCP port (default: ephemeral)")
    p.add_argument("--mavlink", action="append", default=None, metavar="ENDPOINT",
                   help="extra/replacement ground-station endpoint (see tri-autopilot --help)")
    p.add_argument("--mavlink-port", type=int, default=18570)
    p.add_argument("--tlog", default=None, help="record the ground-station link to this file")
    p.add_argument("--ndob", choices=["on", "off", "airframe"], default="airframe")
    p.add_argument("--disturbance-window", type=float, nargs=2, action="append", default=None,
                   metavar=("START", "END"), help="switch the airframe's disturbance profile on in this "
                                                  "sim-time window (repeatable)")
    p.add_argument("--initial-position", type=float, nargs=3, default=None, metavar=("N", "E", "D"))
    p.add_argument("--duration", type=float, default=None, help="stop after this many sim seconds")
    p.add_argument("--loop-rate", type=float, default=None, help="control / lockstep rate for both processes (Hz)")
    p.add_argument("--controller", default=None, help="autopilot controller by name (default: the airframe's)")
    p.add_argument("--estimator", default=None, help="autopilot state estimator by name: ekf, ground_truth "
                   "(default: the airframe's)")
    p.add_argument("--params-file", default=None, metavar="PATH",
                   help="parameter overlay of the autopilot (see tri-autopilot --help)")
    p.add_argument("--signing-key-file", default=None, metavar="PATH", help="MAVLink 2 signing key of the "
                   "autopilot's ground-station link (see tri-autopilot --help)")
    p.add_argument("--sysid", type=int, default=1, help="the vehicle's MAVLink system id (a fleet's first)")
    p.add_argument("--zenoh", default=None, metavar="SPEC",
                   help="the autopilot on the zenoh bus too (see tri-autopilot --help); with --fleet, the "
                        "router to use (default: tri-sil starts one on a free port)")
    p.add_argument("--zenoh-state-rate", type=float, default=None, metavar="HZ",
                   help="decoded state on the bus per second of vehicle time (tri-autopilot's default: 10)")
    p.add_argument("--sim-link", default="tcp", metavar="tcp|zenoh|zenoh:SPEC",
                   help="the sim link: TCP (default), zenoh peer to peer, or zenoh through SPEC (a router)")
    p.add_argument("--fleet", type=int, default=None, metavar="N",
                   help="N simulator + autopilot pairs, sysids --sysid .. --sysid+N-1, all on the bus "
                        "(autopilot/fleet.py)")
    p.add_argument("--reproducible", action="store_true", help="the autopilot's --reproducible: no wall-clock "
                   "value in the outputs (with a script: ground station, the same tlog byte for byte)")
    p.add_argument("--quiet", action="store_true")
    return p


def sim_link_flags(args: argparse.Namespace, sysid: int) -> list[str]:
    """tri-sim's listening end of --sim-link."""
    if args.sim_link == "tcp":
        return ["--port", str(args.sim_port)]
    if args.sim_link == "zenoh":
        return ["--link", "zenoh:listen:tcp/127.0.0.1:0", "--sysid", str(sysid)]
    if args.sim_link.startswith("zenoh:"):
        return ["--link", args.sim_link, "--sysid", str(sysid)]
    raise ValueError(f"bad --sim-link {args.sim_link!r}: expected tcp, zenoh or zenoh:SPEC")


def autopilot_sim_endpoint(listening: str) -> str:
    """The autopilot's --sim for what tri-sim said it listens on: a peer listening is connected to."""
    kind, _, rest = listening.partition(":")
    if kind == "tcp":
        host, _, port = rest.rpartition(":")
        return f"tcp:{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{port}"
    if rest.startswith("listen:"):
        return "zenoh:peer:" + rest[len("listen:"):].replace("/0.0.0.0:", "/127.0.0.1:")
    return listening


def python_module(module: str, sysid: int) -> list[str]:
    """The command running a child module; under TRI_PROFILE_DIR, inside cProfile (one .prof per process,
    written when it exits: how `make bench`'s per-period table and a developer find where the time goes)."""
    profile_dir = os.environ.get(PROFILE_ENV)
    if not profile_dir:
        return [sys.executable, "-m", module]
    out = os.path.join(profile_dir, f"{module.split('.')[0]}-{sysid}.prof")
    return [sys.executable, "-m", "cProfile", "-o", out, "-m", module]


def sim_command(args: argparse.Namespace, sysid: int | None = None, seed: int | None = None) -> list[str]:
    sysid = args.sysid if sysid is None else sysid
    cmd = [*python_module("simulator.main", sysid), "--airframe", args.airframe, *sim_link_flags(args, sysid),
           "--seed", str(args.seed if seed is None else seed), "--speed", args.speed]
    if args.realtime:
        cmd.append("--realtime")
    if args.rt_priority is not None:
        cmd += ["--rt-priority", str(args.rt_priority)]
    for a, b in args.disturbance_window or []:
        cmd += ["--disturbance-window", str(a), str(b)]
    if args.initial_position:
        cmd += ["--initial-position", *map(str, args.initial_position)]
    if args.duration is not None:
        cmd += ["--duration", str(args.duration)]
    if args.loop_rate is not None:
        cmd += ["--loop-rate", str(args.loop_rate)]
    if args.quiet:
        cmd.append("--quiet")
    return cmd


def autopilot_command(args: argparse.Namespace, sim: str, sysid: int | None = None, seed: int | None = None,
                      mavlink_port: int | None = None, zenoh: str | None = None, tlog: str | None = None) -> list[str]:
    """sim: the autopilot's --sim (autopilot_sim_endpoint of what tri-sim printed)."""
    cmd = [*python_module("autopilot.main", args.sysid if sysid is None else sysid), "--airframe", args.airframe,
           "--sim", sim, "--seed", str(args.seed if seed is None else seed), "--ndob", args.ndob,
           "--mavlink-port", str(args.mavlink_port if mavlink_port is None else mavlink_port),
           "--sysid", str(args.sysid if sysid is None else sysid)]
    for m in args.mavlink or []:
        cmd += ["--mavlink", m]
    zenoh = zenoh or args.zenoh
    if zenoh:
        cmd += ["--zenoh", zenoh]
    if args.zenoh_state_rate is not None:
        cmd += ["--zenoh-state-rate", str(args.zenoh_state_rate)]
    tlog = tlog or args.tlog
    if tlog:
        cmd += ["--tlog", tlog]
    if args.realtime:
        cmd.append("--realtime")
    if args.rt_priority is not None:
        cmd += ["--rt-priority", str(args.rt_priority)]
    if args.loop_rate is not None:
        cmd += ["--loop-rate", str(args.loop_rate)]
    if args.controller:
        cmd += ["--controller", args.controller]
    if args.estimator:
        cmd += ["--estimator", args.estimator]
    if args.params_file:
        cmd += ["--params-file", args.params_file]
    if args.signing_key_file:
        cmd += ["--signing-key-file", args.signing_key_file]
    if args.duration is not None:  # the simulator closing the link then is the end, not a loss
        cmd += ["--sim-duration", str(args.duration)]
    if args.reproducible:
        cmd.append("--reproducible")
    if args.quiet:
        cmd.append("--quiet")
    return cmd

class StopOnSignal:
    """SIGINT/SIGTERM ask the supervising loop to stop (it then stops its children in order)
    instead of killing the supervisor with the children still running."""

    def __init__(self) -> None:
        self.requested = False
        signal.signal(signal.SIGINT, self._on_signal)
        signal.signal(signal.SIGTERM, self._on_signal)

    def _on_signal(self, signum: int, frame: Any) -> None:
        self.requested = True


LISTENING = "tri-sim: listening on "


def wait_for_line(proc: subprocess.Popen[str], marker: str, timeout_s: float, what: str,
                  echo: bool = False) -> str:
    """The first stdout line of a child holding marker (stripped); RuntimeError if the child ends or
    the time passes first. echo: relay the lines read to our stdout."""
    deadline = time.monotonic() + timeout_s
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            if proc.poll() is not None:
                raise RuntimeError(f"{what} exited with code {proc.returncode} before {marker.strip()!r}")
            continue
        if echo:
            sys.stdout.write(line)
            sys.stdout.flush()
        if marker in line:
            return line.strip()
    raise RuntimeError(f"{what} did not print {marker.strip()!r} within {timeout_s:g} s")


def read_sim_endpoint(proc: subprocess.Popen[str], timeout_s: float = 20.0, echo: bool = True) -> str:
    """What tri-sim says it listens on (its one stdout line): tcp:HOST:PORT or zenoh:SPEC."""
    return wait_for_line(proc, LISTENING, timeout_s, "tri-sim", echo).split(LISTENING.strip(), 1)[1].strip()


def start_simulator(args: argparse.Namespace) -> tuple[subprocess.Popen[str], str]:
    """tri-sim, and the autopilot's --sim to reach it.

    On TCP we bind and listen ourselves and hand the socket down (--listen-fd): the autopilot's
    connection then waits in the socket's backlog, so both processes start at once instead of one
    after the other (their imports take most of a start). Other links print where they listen."""
    if args.sim_link != "tcp":
        sim = subprocess.Popen(sim_command(args), stdout=subprocess.PIPE, text=True, bufsize=1)
        return sim, autopilot_sim_endpoint(read_sim_endpoint(sim))
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as listener:
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            listener.bind(("127.0.0.1", args.sim_port))
        except OSError as e:
            raise RuntimeError(f"cannot listen for the simulator on 127.0.0.1:{args.sim_port}: {e}") from e
        listener.listen(1)
        fd = listener.fileno()
        cmd = [*sim_command(args), "--listen-fd", str(fd)]
        # the child holds its own copy of the socket: ours closes when this block ends
        sim = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, bufsize=1, pass_fds=(fd,))
        return sim, f"tcp:127.0.0.1:{listener.getsockname()[1]}"


def pump_stdout(proc: subprocess.Popen[str]) -> None:
    """Relay a child's remaining stdout without blocking the supervisor."""
    import threading

    def pump() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            sys.stdout.write(line)
            sys.stdout.flush()

    threading.Thread(target=pump, daemon=True).start()


def stop(procs: list[subprocess.Popen[Any]]) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    deadline = time.monotonic() + STOP_GRACE_S
    for p in procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def how_it_ended(name: str, code: int) -> str:
    if code < 0:
        try:
            return f"{name} was killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"{name} was killed by signal {-code}"
    meaning = AUTOPILOT_EXIT_MEANINGS.get(code) if name.startswith("tri-autopilot") else None
    return f"{name} exited with code {code}" + (f" ({meaning})" if meaning else "")


def exit_code(code: int) -> int:
    """A child's return code as a shell reports it: 128 + N for a death by signal N."""
    return 128 - code if code < 0 else code


def hot_loop() -> str:
    """What both processes run (this interpreter, so the same): the compiled modules or pure Python."""
    native = sys.modules.get("trirotor_native")  # the loader native/build.py installs (a .pth starts it)
    return str(native.status()) if native is not None else "pure Python (compiled modules not built)"


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        sim_link_flags(args, args.sysid)
        if args.fleet is not None and not 1 <= args.fleet <= 255 - args.sysid + 1:
            raise ValueError(f"--fleet {args.fleet}: expected 1..{256 - args.sysid} (sysids up to 255)")
    except ValueError as e:
        print(f"tri-sil: {e}", file=sys.stderr)
        return 2
    if args.fleet is not None:
        from autopilot.fleet import run_fleet

        return run_fleet(args)
    signals = StopOnSignal()
    procs: list[subprocess.Popen[Any]] = []
    try:
        sim, listening = start_simulator(args)
        procs.append(sim)
        ap = subprocess.Popen(autopilot_command(args, listening))
        procs.append(ap)
        pump_stdout(sim)
        if not args.quiet:
            print(f"tri-sil: simulator pid {sim.pid} ({listening}), autopilot pid {ap.pid}; Ctrl-C stops both",
                  flush=True)
            print(f"tri-sil: hot loop {hot_loop()}", flush=True)
        while not signals.requested:
            for p, name in ((sim, "tri-sim"), (ap, "tri-autopilot")):
                if p.poll() is not None:
                    return ended(p, name, sim, ap, procs, args.quiet)
            time.sleep(0.1)
        return 0
    except RuntimeError as e:
        print(f"tri-sil: {e}", file=sys.stderr)
        return 1
    finally:
        stop(procs)


def ended(dead: subprocess.Popen[Any], name: str, sim: subprocess.Popen[Any], ap: subprocess.Popen[Any],
          procs: list[subprocess.Popen[Any]], quiet: bool) -> int:
    """One process has ended: say which and how, stop the other, return tri-sil's exit code."""
    code = int(dead.returncode)
    if code or not quiet:
        print(f"tri-sil: {how_it_ended(name, code)}; stopping", file=sys.stderr, flush=True)
    if dead is sim and code != 0 and ap.poll() is None:
        # the autopilot is in its failsafe: let it tell the ground stations and exit by itself
        try:
            ap.wait(timeout=AUTOPILOT_FAILSAFE_WAIT_S)
        except subprocess.TimeoutExpired:
            pass
        else:
            print(f"tri-sil: {how_it_ended('tri-autopilot', int(ap.returncode))}", file=sys.stderr, flush=True)
    stop(procs)
    return exit_code(code)


if __name__ == "__main__":
    sys.exit(main())
