"""The pytest plugin users write their SIL tests with (gcs_tools/testing/plugin.py), run as a user
runs it: an inner pytest in a subprocess, which loads the plugin through its pytest11 entry point.

Covered: the every_airframe marker (all airframes, filtered by capability, narrowed by
--tri-airframe); a failing SIL test leaves no process and no port behind and keeps its tlog and a
figure, with their paths printed; JUnit XML carries the per-test metrics, also written as JSON;
the tri_sil marker's params overlay reaches the autopilot.
"""

from __future__ import annotations

import json
import os
import socket
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from airframes import available_airframes, load_airframe

pytest_plugins = ["pytester"]

COLLECT = """
import pytest

@pytest.mark.every_airframe()
def test_all(tri_airframe):
    pass

@pytest.mark.every_airframe(hover=True)
def test_hovering(tri_airframe):
    pass

@pytest.mark.every_airframe(hover=False)
def test_not_hovering(tri_airframe):
    pass
"""


def _collected(result: pytest.RunResult) -> set[str]:
    return {line.strip().split("::")[-1] for line in result.outlines if "::test_" in line}


def test_every_airframe_marker_runs_each_airframe_with_the_capabilities_asked(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(test_inner=COLLECT)
    names = available_airframes()
    hover = [n for n in names if load_airframe(n).capabilities.hover]
    assert len(names) >= 3 and 0 < len(hover) < len(names)

    got = _collected(pytester.runpytest_subprocess("--collect-only", "-q"))
    want = ({f"test_all[{n}]" for n in names} | {f"test_hovering[{n}]" for n in hover}
            | {f"test_not_hovering[{n}]" for n in names if n not in hover})
    assert got == want

    one = hover[0]
    narrowed = pytester.runpytest_subprocess("--collect-only", "-q", "--tri-airframe", one)
    assert _collected(narrowed) == {f"test_all[{one}]", f"test_hovering[{one}]"}
    narrowed.stdout.fnmatch_lines(["*2/3 tests collected (1 deselected)*"])  # not run, and not a skip either


FAILING = """
import json, os, pytest

@pytest.mark.tri_sil(airframe="tilt_tri_2dof", params={"MPC_LAND_SPEED": 0.4})
def test_fails_in_flight(sil, ground_station):
    children = open(f"/proc/{sil.proc.pid}/task/{sil.proc.pid}/children").read().split()
    with open(os.environ["TRI_PLUGIN_PROBE"], "w") as f:
        json.dump({"pid": sil.proc.pid, "children": [int(c) for c in children], "port": sil.gcs_port,
                   "land_speed": ground_station.param_get("MPC_LAND_SPEED")}, f)
    ground_station.takeoff(1.5)
    ground_station.wait(1.0)
    assert ground_station.position()[2] > 0, "deliberately failing: the vehicle is airborne"
"""


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"  # a zombie has exited


def _cmdlines_naming(port: int) -> list[str]:
    found = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit() and d.name != str(os.getpid()):
            try:
                cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            except OSError:
                continue
            if f":{port} " in cmd + " " and "autopilot" in cmd:
                found.append(cmd)
    return found


def test_failing_sil_test_stops_everything_keeps_its_tlog_and_writes_metrics(pytester: pytest.Pytester,
                                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    pytester.makepyfile(test_inner=FAILING)
    probe = pytester.path / "probe.json"
    monkeypatch.setenv("TRI_PLUGIN_PROBE", str(probe))
    artifacts = pytester.path / "kept"
    result = pytester.runpytest_subprocess("-q", "-p", "no:cacheprovider", "--junitxml=report.xml",
                                           f"--tri-artifacts={artifacts}", timeout=300)
    result.assert_outcomes(failed=1)
    seen = json.loads(probe.read_text())
    assert seen["land_speed"] == pytest.approx(0.4)  # the marker's params overlay reached the autopilot

    # nothing left: tri-sil, its simulator and autopilot have exited, the ground-station port is free
    assert seen["children"], "tri-sil had started its simulator and autopilot"
    for pid in [seen["pid"], *seen["children"]]:
        assert not _alive(pid), f"process {pid} outlived its failing test"
    assert _cmdlines_naming(seen["port"]) == []
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", seen["port"]))

    # the failing test's tlog and figures kept, their paths printed
    out = result.stdout.str()
    kept = [line.split("tlog kept: ", 1)[1].strip() for line in out.splitlines() if "tlog kept: " in line]
    assert kept, out
    tlog = Path(kept[0])
    assert tlog.is_relative_to(artifacts) and tlog.stat().st_size > 10_000
    figures = [Path(line.split("figure: ", 1)[1].strip()) for line in out.splitlines() if "figure: " in line]
    assert figures and all(f.exists() and f.suffix == ".png" for f in figures)

    # metrics: JUnit properties and JSON beside the report
    metrics = json.loads((pytester.path / "report.xml.metrics.json").read_text())
    (entry,) = metrics.values()
    assert entry["outcome"] == "failed" and entry["airframe"] == "tilt_tri_2dof"
    assert 0.0 <= entry["max_pos_err_m"] < 1.0 and entry["sim_seconds"] > 1.0
    props = {p.get("name"): p.get("value") for p in ET.parse(pytester.path / "report.xml").iter("property")}
    assert float(props["max_pos_err_m"]) == pytest.approx(entry["max_pos_err_m"])
    assert "saturated_fraction" in props and "max_att_err_rad" in props


PASSING = """
def test_passes(ground_station):
    ground_station.wait(0.5)
"""


def test_passing_sil_test_keeps_nothing(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(test_inner=PASSING)
    artifacts = pytester.path / "kept"
    result = pytester.runpytest_subprocess("-q", f"--tri-artifacts={artifacts}", "--tri-metrics=m.json", timeout=120)
    result.assert_outcomes(passed=1)
    assert not artifacts.exists() and "tlog kept" not in result.stdout.str()
    (entry,) = json.loads((pytester.path / "m.json").read_text()).values()
    assert entry["outcome"] == "passed" and entry["sim_seconds"] >= 0.5
