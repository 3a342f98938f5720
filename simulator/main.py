"""``tri-sim``: the physics process. Listens for one autopilot (TCP, or the zenoh bus) and runs the sim loop.

    tri-sim [--airframe NAME_OR_PATH] [--host 127.0.0.1] [--port 4560] [--port-file PATH]
            [--link tcp:HOST:PORT | --link zenoh:SPEC --sysid N]
            [--speed 1|N|max] [--realtime] [--seed INT] [--initial-position N E D]
            [--initial-attitude ROLL PITCH YAW] [--initial-velocity VN VE VD] [--initial-rates P Q R]
            [--air-start] [--disturbance-window START END]... [--duration SECONDS] [--quiet]

--air-start starts the rotors at the speeds that carry the weight in the initial attitude (a vehicle
placed in the air without it falls until the autopilot spins its rotors up); the paper-002 airframe,
which has no hover equilibrium, is started this way by its scenario, as the paper does.

--link zenoh:SPEC serves the sim link on the bus (simulator/zenoh_link.py; SPEC as in
mavlink_dialect/zenoh_bus.py: ``tcp/ROUTER:7447`` through a router, ``listen:tcp/HOST:PORT`` for an
autopilot that connects straight to this process), under ``tri/<--sysid>/sim``; the autopilot is
started with ``--sim zenoh:SPEC --sysid N``.

stdout carries exactly one line, ``tri-sim: listening on ENDPOINT`` (``tcp:HOST:PORT``, or
``zenoh:SPEC`` with a listening port 0 resolved); everything else
(connections, faults, the exit summary) goes to stderr. SIGINT / SIGTERM stop the loop,
close the sockets, print the summary and exit 0.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
from collections.abc import Sequence
from types import FrameType

from airframes import AirframeError, available_airframes, load_airframe, with_loop_rate
from mavlink_dialect.realtime import request_realtime_priority
from simulator.lockstep import SimLoop, timing_from_airframe
from simulator.rigid_body import quat_from_euler
from simulator.sim_link import Log, SimLink, SimTransport, TcpServerTransport, write_port_file
from simulator.torque_vehicle import build_vehicle


def _speed(text: str) -> float | None:
    if text.strip().lower() == "max":
        return None
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0 or 'max', got {text!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise argparse.ArgumentTypeError(f"expected a number > 0 or 'max', got {text!r}")
    return v


def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def _vec3(values: Sequence[float] | None) -> tuple[float, float, float]:
    x, y, z = values if values else (0.0, 0.0, 0.0)
    return (float(x), float(y), float(z))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tri-sim", description="Physics simulator for tilting tri-rotors (SIL).")
    p.add_argument("--airframe", default="tilt_tri_2dof",
                   help=f"airframe: {', '.join(available_airframes())}, or the path of an airframe YAML")
    p.add_argument("--loop-rate", type=float, default=None, help="override the airframe's control / lockstep rate (Hz)")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=4560, help="TCP port; 0 = ephemeral")
    p.add_argument("--port-file", help="write the listening port number to this file (TCP)")
    p.add_argument("--listen-fd", type=int, default=None, metavar="FD",
                   help="serve the TCP socket already listening on this inherited descriptor (tri-sil binds "
                        "it, so the autopilot can start and connect while we start)")
    p.add_argument("--link", default=None, metavar="ENDPOINT",
                   help="tcp:HOST:PORT (as --host/--port) or zenoh:SPEC (the sim link on the zenoh bus)")
    p.add_argument("--sysid", type=int, default=1,
                   help="the vehicle's system id: the sim link's keys on the bus, tri/<sysid>/sim (default 1)")
    p.add_argument("--speed", type=_speed, default=1.0, help="lockstep pacing: 1 (real time), N, or max")
    p.add_argument("--realtime", action="store_true", help="free-running on the wall clock, no lockstep")
    p.add_argument("--rt-priority", type=int, default=None, metavar="N",
                   help="with --realtime: SCHED_FIFO priority N (1-99) and locked memory, where permitted")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--initial-position",
        nargs=3,
        type=_finite,
        metavar=("N", "E", "D"),
        help="initial CG position NED in m (default: resting on the ground at the origin)",
    )
    p.add_argument("--initial-attitude", nargs=3, type=_finite, metavar=("ROLL", "PITCH", "YAW"),
                   help="initial ZYX Euler angles, rad (default level, heading north)")
    p.add_argument("--initial-velocity", nargs=3, type=_finite, metavar=("VN", "VE", "VD"),
                   help="initial NED velocity, m/s (default 0)")
    p.add_argument("--initial-rates", nargs=3, type=_finite, metavar=("P", "Q", "R"),
                   help="initial body rates, rad/s (default 0)")
    p.add_argument("--air-start", action="store_true",
                   help="rotors start at the speeds that carry the weight in the initial attitude")
    p.add_argument(
        "--disturbance-window",
        nargs=2,
        type=_finite,
        action="append",
        default=[],
        metavar=("START", "END"),
        help="sim seconds during which the airframe's disturbance profile acts (repeatable)",
    )
    p.add_argument("--duration", type=_finite, help="stop after this much sim time, s")
    p.add_argument("--linear-drag", type=_finite, default=0.0, help="wind drag coefficient, N per m/s")
    p.add_argument(
        "--resend-timeout",
        type=_finite,
        default=1.0,
        help="lockstep: wall seconds without an answer before HIL_SENSOR is sent again",
    )
    p.add_argument("--quiet", action="store_true", help="log only errors and the exit summary")
    return p


def open_transport(args: argparse.Namespace, log: Log) -> SimTransport:
    """The sim link's transport from --link (or --host / --port); ValueError / OSError say why not."""
    if args.listen_fd is not None:
        try:
            return TcpServerTransport.from_listening_fd(args.listen_fd, log)
        except OSError as e:
            raise OSError(f"--listen-fd {args.listen_fd}: not a listening TCP socket ({e})") from e
    spec = args.link or f"tcp:{args.host}:{args.port}"
    kind, _, rest = spec.partition(":")
    if kind == "zenoh":
        from mavlink_dialect.zenoh_bus import BusError
        from simulator.zenoh_link import ZenohServerTransport

        if not 1 <= args.sysid <= 255:
            raise ValueError(f"--sysid {args.sysid}: expected 1..255")
        try:
            return ZenohServerTransport(rest, args.sysid, log)
        except BusError as e:
            raise ValueError(str(e)) from None
    host, _, port = rest.rpartition(":")
    if kind != "tcp" or not host or not port.isdigit():
        raise ValueError(f"bad --link {spec!r}: expected tcp:HOST:PORT or zenoh:SPEC")
    try:
        return TcpServerTransport(host, int(port), log)
    except OSError as e:
        raise OSError(f"cannot listen on {host}:{port}: {e}") from e


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)

    def log(msg: str) -> None:
        if not args.quiet:
            print(f"tri-sim: {msg}", file=sys.stderr, flush=True)

    def fail(msg: str) -> int:
        print(f"tri-sim: error: {msg}", file=sys.stderr, flush=True)
        return 2

    try:
        airframe = with_loop_rate(load_airframe(args.airframe), args.loop_rate)
        timing_from_airframe(airframe.autopilot.loop_rate_hz, airframe.simulation.physics_rate_hz)
        windows = [(a, b) for a, b in args.disturbance_window]
        vehicle = build_vehicle(
            airframe,
            seed=args.seed,
            extra_disturbance_windows_s=windows,
            linear_drag_n_per_m_s=args.linear_drag,
        )
        if args.initial_position or args.initial_attitude or args.initial_velocity or args.initial_rates:
            vehicle.reset(tuple(args.initial_position) if args.initial_position else None,
                          quat_from_euler(*args.initial_attitude) if args.initial_attitude else (1.0, 0.0, 0.0, 0.0),
                          _vec3(args.initial_velocity), _vec3(args.initial_rates))
        if args.air_start:
            vehicle.set_rotor_speeds(vehicle.weight_carrying_speeds())
    except (AirframeError, ValueError) as e:
        return fail(str(e))
    if args.resend_timeout <= 0.0:
        return fail("--resend-timeout must be > 0")

    loops: list[SimLoop] = []
    stop_early: list[bool] = []

    def request_stop(signum: int, _frame: FrameType | None) -> None:
        stop_early.append(True)
        for lp in loops:
            lp.stop_requested = True

    # before the transport opens: a zenoh session left open on an early signal would keep us alive
    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)
    try:
        transport = open_transport(args, log)
    except (OSError, ValueError) as e:
        return fail(str(e))
    link = SimLink(transport)
    try:
        loop = SimLoop(
            vehicle,
            link,
            speed=args.speed,
            realtime=args.realtime,
            duration_s=args.duration,
            resend_timeout_s=args.resend_timeout,
            log=log,
        )
    except ValueError as e:
        link.close()
        return fail(str(e))
    loops.append(loop)
    loop.stop_requested = bool(stop_early)

    try:
        if args.port_file and isinstance(transport, TcpServerTransport):
            write_port_file(args.port_file, transport.port)
        print(f"tri-sim: listening on {transport.description}", flush=True)
        log(
            f"airframe {airframe.name}, control period {loop.period_us} us, {loop.substeps} physics substeps, "
            f"{'real time' if args.realtime else 'lockstep'}"
            + ("" if args.realtime else f", speed {'max' if args.speed is None else args.speed}")
        )
        if args.realtime:
            priority = request_realtime_priority(args.rt_priority)
            if args.rt_priority is not None:
                print(f"tri-sim: real-time loop at {priority}", file=sys.stderr, flush=True)
        loop.run()
    finally:
        link.close()
        # one write per line: under PYTHONUNBUFFERED print() writes the text and its newline apart, and the
        # autopilot's lines, written to the same log at the same moment, landed in between
        sys.stderr.write(loop.summary() + "\n")
        sys.stderr.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
