"""`tri-gcs param ...`: read and change the vehicle's parameters.

    tri-gcs param list [PATTERN]     # every parameter (PATTERN: shell-style, e.g. 'FL_*')
    tri-gcs param get NAME
    tri-gcs param set NAME VALUE     # prints the value in force; a refusal says why, exit code 1
"""

from __future__ import annotations

import argparse
import fnmatch
import sys
from typing import Any

from gcs_tools.client import GcsError, GroundStation
from gcs_tools.params_client import param_get, param_list, param_set


def add_parsers(sub: Any) -> None:
    p = sub.add_parser("param", help="list, get or set parameters")
    psub = p.add_subparsers(dest="param_cmd", required=True)
    ls = psub.add_parser("list", help="print every parameter")
    ls.add_argument("pattern", nargs="?", default="*", help="shell-style name filter, e.g. 'FL_*'")
    g = psub.add_parser("get", help="print one parameter")
    g.add_argument("name")
    s = psub.add_parser("set", help="set one parameter (persisted by the vehicle)")
    s.add_argument("name")
    s.add_argument("value", type=float)


def run(gs: GroundStation, args: argparse.Namespace) -> None:
    gs.wait_heartbeat()
    if args.param_cmd == "list":
        values = param_list(gs)
        shown = {k: v for k, v in values.items() if fnmatch.fnmatchcase(k, args.pattern.upper())}
        for name, value in shown.items():
            print(f"{name:16s} {value:g}")
        print(f"{len(shown)} of {len(values)} parameters")
    elif args.param_cmd == "get":
        print(f"{args.name.upper()} = {param_get(gs, args.name):g}")
    elif args.param_cmd == "set":
        print(f"{args.name.upper()} = {param_set(gs, args.name, args.value):g}")


def main(args: argparse.Namespace, signing_key: bytes | None = None) -> int:
    gs = GroundStation(args.connect, signing_key=signing_key)
    try:
        run(gs, args)
    except GcsError as e:
        print(f"tri-gcs param {args.param_cmd}: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        gs.close()
    return 0
