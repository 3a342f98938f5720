"""`tri-gcs mission ...`: upload, download, fly and clear missions.

    tri-gcs mission upload FILE          # YAML of local-NED items (see gcs_tools/mission_file.py) or a QGC .plan
    tri-gcs mission download [--out F]   # prints the items; --out writes them as a QGC .plan
    tri-gcs mission fly [FILE]           # upload if given, arm, AUTO.MISSION, follow progress to the end
    tri-gcs mission clear
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from gcs_tools import mission_client
from gcs_tools.client import GcsError, GroundStation
from gcs_tools.mission_file import MissionFileError, PlanItem, load_mission
from mavlink_dialect import mavlink as ml

COMMAND_NAMES = {v: k.removeprefix("MAV_CMD_") for k, v in vars(ml).items()
                 if k.startswith("MAV_CMD_") and isinstance(v, int) and not k.endswith("ENUM_END")}


def add_parsers(sub: Any) -> None:
    m = sub.add_parser("mission", help="upload, download, fly or clear a mission")
    msub = m.add_subparsers(dest="mission_cmd", required=True)
    u = msub.add_parser("upload", help="upload a YAML (local NED) or QGroundControl .plan mission")
    u.add_argument("file")
    d = msub.add_parser("download", help="print the vehicle's mission")
    d.add_argument("--out", default=None, help="write it as a QGroundControl .plan file")
    f = msub.add_parser("fly", help="(upload,) arm, fly the mission in AUTO.MISSION and follow it to the end")
    f.add_argument("file", nargs="?", default=None)
    f.add_argument("--limit", type=float, default=900.0, help="vehicle-time limit of the whole mission (s)")
    msub.add_parser("clear", help="delete the vehicle's mission")


def describe(seq: int, item: PlanItem) -> str:
    p = ", ".join("nan" if math.isnan(v) else f"{v:g}" for v in item.params)
    return (f"{seq:3d} {COMMAND_NAMES.get(item.command, item.command):24s} frame {item.frame}  "
            f"params [{p}]  x {item.x:.7g} y {item.y:.7g} z {item.z:g}")


def to_plan(items: list[PlanItem]) -> dict[str, Any]:
    def num(v: float) -> float | None:
        return None if math.isnan(v) else v

    return {"fileType": "Plan", "version": 1, "groundStation": "tri-gcs",
            "mission": {"version": 2, "items": [
                {"type": "SimpleItem", "command": it.command, "frame": it.frame, "autoContinue": bool(it.autocontinue),
                 "doJumpId": i + 1, "params": [num(v) for v in (*it.params, it.x, it.y, it.z)]}
                for i, it in enumerate(items)]},
            "geoFence": {"version": 2, "circles": [], "polygons": []},
            "rallyPoints": {"version": 2, "points": []}}


def run(gs: GroundStation, args: argparse.Namespace, items: list[PlanItem] | None) -> None:
    gs.wait_heartbeat()
    cmd = args.mission_cmd
    if items is not None:
        mission_client.upload(gs, items)
        print(f"mission upload: {len(items)} items accepted")
    if cmd == "download":
        got = mission_client.download(gs)
        for i, it in enumerate(got):
            print(describe(i, it))
        if args.out:
            with open(args.out, "w") as fh:
                json.dump(to_plan(got), fh, indent=2)
            print(f"mission download: wrote {args.out}")
    elif cmd == "clear":
        mission_client.clear(gs)
        print("mission clear: done")
    elif cmd == "fly":
        mission_client.fly(gs, args.limit)
        print("mission fly: complete")


def main(args: argparse.Namespace, signing_key: bytes | None = None) -> int:
    try:
        items = load_mission(args.file) if getattr(args, "file", None) else None
    except MissionFileError as e:
        print(f"tri-gcs mission {args.mission_cmd}: {e}", file=sys.stderr)
        return 2
    gs = GroundStation(args.connect, signing_key=signing_key)
    try:
        run(gs, args, items)
    except GcsError as e:
        print(f"tri-gcs mission {args.mission_cmd}: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        for s in gs.statustexts:
            print(f"STATUSTEXT {s}")
        gs.close()
    return 0
