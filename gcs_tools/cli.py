"""tri-gcs: a command-line ground station for tri-sil (pymavlink).

    tri-gcs arm
    tri-gcs takeoff 3
    tri-gcs goto 1 1 -3 --attitude 0.2 0.1 0.3     # NED metres; roll pitch yaw in rad
    tri-gcs attitude 0.2 0 0                        # hold position, change attitude
    tri-gcs land
    tri-gcs watch                                   # live telemetry
    tri-gcs mission fly mission.yaml                # upload, arm, fly it (also: upload, download, clear)
    tri-gcs param set FL_SIG2_X 10                  # also: param get NAME, param list [PATTERN]
    tri-gcs --signing-key-file key.hex arm          # sign, for a vehicle started with that key
    tri-gcs router                                  # a zenoh router (zenohd works in its place)
    tri-gcs bridge --zenoh tcp/ROUTER:7447          # UDP ground stations <-> every vehicle on the bus
    tri-gcs fleet watch --zenoh tcp/ROUTER:7447     # every vehicle's state in one live table
    tri-gcs fleet fly --vehicles 3 --land           # through a bridge: each vehicle to its own point

Connects with --connect (default udpin:0.0.0.0:14550, where tri-autopilot sends, as PX4 SITL); router,
bridge and fleet watch use the zenoh bus instead (--zenoh).
"""

from __future__ import annotations

import argparse
import math
import sys

from gcs_tools import bridge, fleet, mission_cli, param_cli, router
from gcs_tools.analysis import cli as analysis_cli
from gcs_tools.client import GcsError, GroundStation
from gcs_tools.flight import ensure_airborne, goto, land
from gcs_tools.scenarios import cli as scenario_cli
from mavlink_dialect.signing_key import SigningKeyError, load_key


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tri-gcs", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--connect", default="udpin:0.0.0.0:14550", help="pymavlink device string")
    p.add_argument("--timeout", type=float, default=60.0, help="vehicle-time limit of each step (s)")
    p.add_argument("--signing-key-file", default=None, metavar="PATH",
                   help="MAVLink 2 signing key (32 bytes raw or 64 hex digits), as given to tri-autopilot")
    sub = p.add_subparsers(dest="cmd", required=True)
    sub.add_parser("arm", help="arm the motors")
    sub.add_parser("disarm", help="disarm (on the ground)")
    t = sub.add_parser("takeoff", help="arm if needed and take off")
    t.add_argument("altitude", type=float, nargs="?", default=2.5, help="metres above home")
    g = sub.add_parser("goto", help="fly offboard to a NED position, optionally holding an attitude")
    g.add_argument("north", type=float)
    g.add_argument("east", type=float)
    g.add_argument("down", type=float)
    g.add_argument("--attitude", type=float, nargs=3, metavar=("ROLL", "PITCH", "YAW"), default=None)
    g.add_argument("--hold", type=float, default=3.0, help="keep streaming this long once there (s)")
    a = sub.add_parser("attitude", help="hold the current position at this attitude")
    a.add_argument("roll", type=float)
    a.add_argument("pitch", type=float)
    a.add_argument("yaw", type=float)
    sub.add_parser("land", help="land and disarm")
    w = sub.add_parser("watch", help="print live telemetry")
    w.add_argument("--seconds", type=float, default=math.inf)
    scenario_cli.add_parsers(sub)
    analysis_cli.add_parsers(sub)
    mission_cli.add_parsers(sub)
    param_cli.add_parsers(sub)
    router.add_parser(sub)
    bridge.add_parser(sub)
    fleet.add_parsers(sub)
    return p


def watch(gs: GroundStation, seconds: float) -> None:
    gs.wait_heartbeat()
    end = gs.t + seconds
    next_print = 0.0
    while gs.t < end:
        gs.pump(0.1)
        if gs.t >= next_print:
            next_print = gs.t + 0.5
            p, a = gs.position(), gs.attitude()
            cs = gs.latest.get("TRI_CONTROLLER_STATUS")
            err = "" if cs is None else f" err {math.sqrt(sum(e * e for e in cs.pos_err)):.3f} m"
            print(f"t {gs.t:7.2f}  mode {gs.px4_mode}  armed {int(gs.armed)}  "
                  f"NED {p[0]:6.2f} {p[1]:6.2f} {p[2]:6.2f}  RPY {a[0]:5.2f} {a[1]:5.2f} {a[2]:5.2f}{err}",
                  flush=True)
            for s in gs.statustexts:
                print(f"  STATUSTEXT {s}")
            gs.statustexts.clear()


def run(args: argparse.Namespace, signing_key: bytes | None = None) -> None:
    gs = GroundStation(args.connect, signing_key=signing_key)
    try:
        gs.wait_heartbeat()
        if args.cmd == "arm":
            gs.arm()
        elif args.cmd == "disarm":
            gs.disarm()
        elif args.cmd == "takeoff":
            ensure_airborne(gs, args.altitude)
        elif args.cmd in ("goto", "attitude"):
            ensure_airborne(gs)
            if args.cmd == "goto":
                pos = (args.north, args.east, args.down)
                euler = None if args.attitude is None else tuple(args.attitude)
            else:
                gs.pump(0.2)
                pos = gs.position()
                euler = (args.roll, args.pitch, args.yaw)
            e_pos, e_att = goto(gs, pos, euler, timeout_s=args.timeout)  # type: ignore[arg-type]
            stream = gs.offboard_stream(lambda t: (pos, euler))
            gs.wait_sim_time(args.hold, stream)
            print(f"reached {pos} attitude {euler}: position error {e_pos:.3f} m, attitude error {e_att:.4f} rad")
        elif args.cmd == "land":
            land(gs, args.timeout)
        elif args.cmd == "watch":
            watch(gs, args.seconds)
        print(f"{args.cmd}: done")
    finally:
        for s in gs.statustexts:
            print(f"STATUSTEXT {s}")
        gs.close()


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.cmd == "scenario":  # these start their own tri-sil: no --connect
        return scenario_cli.run_cmd(args)
    if args.cmd == "plot":
        return scenario_cli.plot_cmd(args)
    if args.cmd == "analyze":
        return analysis_cli.run_cmd(args)
    if args.cmd == "router":  # the bus, not a MAVLink connection
        return router.run(args)
    if args.cmd == "bridge":
        return bridge.run(args)
    if args.cmd == "fleet" and args.fleet_cmd == "watch":
        return fleet.watch(args)
    try:
        key = load_key(args.signing_key_file) if args.signing_key_file else None
    except SigningKeyError as e:
        print(f"tri-gcs: {e}", file=sys.stderr)
        return 2
    if args.cmd == "mission":
        return mission_cli.main(args, signing_key=key)
    if args.cmd == "param":
        return param_cli.main(args, signing_key=key)
    if args.cmd == "fleet":
        return fleet.fly(args)
    try:
        run(args, key)
    except GcsError as e:
        print(f"tri-gcs {args.cmd}: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
