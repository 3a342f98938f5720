"""The parameter overlay: values set over MAVLink, persisted as YAML beside the airframe file.

    airframes/tilt_tri_2dof.yaml          the airframe (defaults)
    airframes/tilt_tri_2dof.params.yaml   the overlay: {PARAM_NAME: value}, only what differs

Reading never raises: a broken file or entry is reported as a warning and skipped, so a bad
overlay can never keep the autopilot from starting. Writing is atomic (temp file + rename).
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import yaml

HEADER = ("# Parameters set over MAVLink (PARAM_SET), loaded at start by tri-autopilot.\n"
          "# Only values that differ from the airframe file are kept; delete a line to restore its default.\n")


def default_overlay_path(airframe_source: Path) -> Path:
    return airframe_source.with_name(f"{airframe_source.stem}.params.yaml")


def read_overlay(path: Path) -> tuple[dict[str, float], list[str]]:
    """(values, warnings). A missing file is an empty overlay."""
    if not path.exists():
        return {}, []
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
        return {}, [f"{path}: unreadable, ignored ({type(e).__name__}: {e})"]
    if raw is None:
        return {}, []
    if not isinstance(raw, dict):
        return {}, [f"{path}: expected a mapping of NAME: value, ignored"]
    values: dict[str, float] = {}
    warnings: list[str] = []
    for name, value in raw.items():
        if not isinstance(name, str):
            warnings.append(f"{path}: key {name!r} is not a parameter name, ignored")
        elif isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            warnings.append(f"{path}: {name}: {value!r} is not a finite number, ignored")
        else:
            values[name] = float(value)
    return values, warnings


def write_overlay(path: Path, values: dict[str, float]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    body = yaml.safe_dump({k: values[k] for k in sorted(values)}, default_flow_style=False) if values else ""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(HEADER + body)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
