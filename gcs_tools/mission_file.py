"""Mission files for `tri-gcs mission upload`: a small YAML of local-NED items, or a QGC .plan.

YAML (positions in metres north, east, down from home; angles in degrees)::

    items:
      - takeoff: 3                      # altitude above home
      - speed: 1.0                      # path speed from here on (m/s)
      - waypoint: [4, 0, -3]            # north, east, down
        hold: 1                         # s to wait there (default 0)
        radius: 0.2                     # acceptance radius (default: the vehicle's, 0.2 m)
        yaw: 90                         # heading (default: keep)
      - attitude: [10, 0]               # roll, pitch[, yaw]: held on the following legs
      - loiter: 5                       # s here; or {time: 5, at: [n, e, d]}
      - orbit: {centre: [0, 0], down: -3, radius: 2, speed: 1, turns: 1, yaw: centre}  # yaw: centre/tangent/keep
      - land: [0, 0]                    # north, east; or `- land` for here
      - rtl                             # return to launch (and land)

QGroundControl's .plan (JSON) is read as QGC writes it: SimpleItems with command, frame and
params (null for NaN). Complex items (survey, corridor scan) and fence/rally are refused.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, NamedTuple

import yaml

from mavlink_dialect import mavlink as ml

NAN = math.nan
ORBIT_YAW = {"centre": ml.ORBIT_YAW_BEHAVIOUR_HOLD_FRONT_TO_CIRCLE_CENTER,
             "center": ml.ORBIT_YAW_BEHAVIOUR_HOLD_FRONT_TO_CIRCLE_CENTER,
             "tangent": ml.ORBIT_YAW_BEHAVIOUR_HOLD_FRONT_TANGENT_TO_CIRCLE,
             "keep": ml.ORBIT_YAW_BEHAVIOUR_HOLD_INITIAL_HEADING}


class MissionFileError(ValueError):
    """A mission file that cannot be read: the message names the item."""


class PlanItem(NamedTuple):
    """One item as it goes on the wire; x, y in degrees (global frames) or metres (local)."""

    frame: int
    command: int
    params: tuple[float, float, float, float]
    x: float
    y: float
    z: float
    autocontinue: int = 1


def load_mission(path: str | Path) -> list[PlanItem]:
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise MissionFileError(f"{p}: {e.strerror}") from e
    if p.suffix == ".plan":
        try:
            return parse_plan(json.loads(text))
        except json.JSONDecodeError as e:
            raise MissionFileError(f"{p}: not valid JSON: {e}") from e
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise MissionFileError(f"{p}: not valid YAML: {e}") from e
    return parse_yaml(doc)


# --- YAML ---------------------------------------------------------------------------------

def _nums(value: Any, n: tuple[int, ...], where: str) -> list[float]:
    if isinstance(value, int | float) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, list) or len(value) not in n or not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        raise MissionFileError(f"{where}: expected {' or '.join(map(str, n))} numbers, got {value!r}")
    return [float(v) for v in value]


def _opt(spec: dict[str, Any], key: str, where: str, default: float = NAN) -> float:
    if key not in spec:
        return default
    return _nums(spec[key], (1,), f"{where}.{key}")[0]


def _local(cmd: int, params: tuple[float, float, float, float], xyz: tuple[float, float, float]) -> PlanItem:
    return PlanItem(ml.MAV_FRAME_LOCAL_NED, cmd, params, *xyz)


def _here(cmd: int, params: tuple[float, float, float, float], down: float = NAN) -> PlanItem:
    """An item at the vehicle's position: lat/lon 0/0 in a global frame says so on the wire
    (MISSION_ITEM_INT cannot carry NaN), and a NaN altitude keeps the current one."""
    return PlanItem(ml.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, params, 0.0, 0.0, -down)


def _do(cmd: int, params: tuple[float, float, float, float]) -> PlanItem:
    return PlanItem(ml.MAV_FRAME_MISSION, cmd, params, 0.0, 0.0, 0.0)


def _yaml_item(raw: Any, where: str) -> PlanItem:
    if isinstance(raw, str):
        raw = {raw: None}
    if not isinstance(raw, dict) or not raw:
        raise MissionFileError(f"{where}: expected a mapping like `waypoint: [n, e, d]`, got {raw!r}")
    kinds = [k for k in raw if k in YAML_KINDS]
    if len(kinds) != 1:
        raise MissionFileError(f"{where}: name exactly one of {', '.join(YAML_KINDS)} (got {', '.join(map(str, raw))})")
    kind = kinds[0]
    extra = set(raw) - {kind} - YAML_OPTIONS[kind]
    if extra:
        raise MissionFileError(f"{where}: unknown key(s) {', '.join(sorted(map(str, extra)))} for {kind}")
    return YAML_KINDS[kind](raw, raw[kind], f"{where}.{kind}")


def _waypoint(spec: dict[str, Any], v: Any, where: str) -> PlanItem:
    n, e, d = _nums(v, (3,), where)
    params = (_opt(spec, "hold", where, 0.0), _opt(spec, "radius", where, 0.0), 0.0, _opt(spec, "yaw", where))
    return _local(ml.MAV_CMD_NAV_WAYPOINT, params, (n, e, d))


def _takeoff(spec: dict[str, Any], v: Any, where: str) -> PlanItem:
    alt = _nums(v, (1,), where)[0]
    return _here(ml.MAV_CMD_NAV_TAKEOFF, (0.0, 0.0, 0.0, _opt(spec, "yaw", where)), -alt)


def _land(spec: dict[str, Any], v: Any, where: str) -> PlanItem:
    params = (0.0, 0.0, 0.0, _opt(spec, "yaw", where))
    if v is None or v == "here":
        return _here(ml.MAV_CMD_NAV_LAND, params)
    n, e = _nums(v, (2,), where)
    return _local(ml.MAV_CMD_NAV_LAND, params, (n, e, 0.0))


def _loiter(spec: dict[str, Any], v: Any, where: str) -> PlanItem:
    if isinstance(v, dict):
        seconds = _opt(v, "time", where, NAN)
        at = _nums(v["at"], (3,), f"{where}.at") if "at" in v else None
    else:
        seconds, at = _nums(v, (1,), where)[0], None
    if math.isnan(seconds):
        raise MissionFileError(f"{where}: needs a time (s)")
    params = (seconds, 0.0, 0.0, NAN)
    if at is None:
        return _here(ml.MAV_CMD_NAV_LOITER_TIME, params)
    return _local(ml.MAV_CMD_NAV_LOITER_TIME, params, (at[0], at[1], at[2]))


def _speed(spec: dict[str, Any], v: Any, where: str) -> PlanItem:
    return _do(ml.MAV_CMD_DO_CHANGE_SPEED, (1.0, _nums(v, (1,), where)[0], -1.0, 0.0))


def _attitude(spec: dict[str, Any], v: Any, where: str) -> PlanItem:
    a = _nums(v, (2, 3), where)
    return _do(ml.MAV_CMD_TRI_DO_SET_ATTITUDE, (a[0], a[1], a[2] if len(a) == 3 else NAN, 0.0))


def _orbit(spec: dict[str, Any], v: Any, where: str) -> PlanItem:
    if not isinstance(v, dict):
        raise MissionFileError(f"{where}: expected {{centre: [n, e], radius: R, ...}}")
    unknown = set(v) - {"centre", "center", "radius", "speed", "turns", "yaw", "down"}
    if unknown:
        raise MissionFileError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}")
    c = v.get("centre", v.get("center"))
    turns = _opt(v, "turns", where, 1.0)
    yaw = v.get("yaw", "centre")
    if yaw not in ORBIT_YAW:
        raise MissionFileError(f"{where}.yaw: one of {', '.join(ORBIT_YAW)}")
    params = (_opt(v, "radius", where), _opt(v, "speed", where), float(ORBIT_YAW[yaw]), turns * 2 * math.pi)
    down = _opt(v, "down", where)
    if c is None:
        return _here(ml.MAV_CMD_DO_ORBIT, params, down)
    n, e = _nums(c, (2,), f"{where}.centre")
    if math.isnan(down):
        raise MissionFileError(f"{where}: a centre needs `down` (m) too")
    return _local(ml.MAV_CMD_DO_ORBIT, params, (n, e, down))


def _rtl(spec: dict[str, Any], v: Any, where: str) -> PlanItem:
    return _do(ml.MAV_CMD_NAV_RETURN_TO_LAUNCH, (0.0, 0.0, 0.0, 0.0))


YAML_KINDS = {"takeoff": _takeoff, "waypoint": _waypoint, "land": _land, "loiter": _loiter, "speed": _speed,
              "attitude": _attitude, "orbit": _orbit, "rtl": _rtl}
YAML_OPTIONS: dict[str, set[str]] = {k: set() for k in YAML_KINDS}
YAML_OPTIONS.update(waypoint={"hold", "radius", "yaw"}, takeoff={"yaw"}, land={"yaw"})


def parse_yaml(doc: Any) -> list[PlanItem]:
    if isinstance(doc, dict) and set(doc) == {"items"}:
        doc = doc["items"]
    if not isinstance(doc, list) or not doc:
        raise MissionFileError("a mission file holds `items:`, a non-empty list")
    return [_yaml_item(raw, f"items[{i}]") for i, raw in enumerate(doc)]


# --- QGroundControl .plan -------------------------------------------------------------------

def _param(v: Any, where: str) -> float:
    if v is None:
        return NAN
    if isinstance(v, int | float) and not isinstance(v, bool):
        return float(v)
    raise MissionFileError(f"{where}: not a number: {v!r}")


def parse_plan(doc: Any) -> list[PlanItem]:
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise MissionFileError("not a QGroundControl plan (fileType is not \"Plan\")")
    mission = doc.get("mission")
    if not isinstance(mission, dict) or not isinstance(mission.get("items"), list):
        raise MissionFileError("the plan has no mission.items list")
    out = []
    for i, it in enumerate(mission["items"]):
        where = f"mission.items[{i}]"
        if not isinstance(it, dict):
            raise MissionFileError(f"{where}: not an object")
        if it.get("type") != "SimpleItem":
            raise MissionFileError(f"{where}: {it.get('complexItemType', it.get('type'))} items are not supported "
                                   "(only simple items)")
        params = it.get("params")
        if not isinstance(params, list) or len(params) != 7:
            raise MissionFileError(f"{where}: params must be a list of 7")
        p = [_param(v, f"{where}.params[{k}]") for k, v in enumerate(params)]
        try:
            frame, command = int(it["frame"]), int(it["command"])
        except (KeyError, TypeError, ValueError) as e:
            raise MissionFileError(f"{where}: needs integer frame and command") from e
        out.append(PlanItem(frame, command, (p[0], p[1], p[2], p[3]), p[4], p[5], p[6],
                            int(bool(it.get("autoContinue", True)))))
    if not out:
        raise MissionFileError("the plan's mission has no items")
    return out
