"""pytest plugin for SIL tests of your own: installed with the package (entry point ``pytest11``).

Fixtures
    ``sil``             a running tri-sim + tri-autopilot pair on free ports (``SilSession``), stopped
                        and its ports freed after the test, whatever happens.
    ``ground_station``  a connected ``gcs_tools.testing.Vehicle`` for that pair (see its docstring).

Options, per test with ``@pytest.mark.tri_sil(...)`` (keywords below) or for the run on the command line:
    airframe  ``--tri-airframe NAME``      (default tilt_tri_2dof)
    speed     ``--tri-speed 1|N|max``      (default max: the client follows vehicle time)
    seed      ``--tri-seed N``             (default 0)
    params    {"NAME": value}              a parameter overlay the autopilot starts with
    faults    [("motor_efficiency", index, value), ...]   injected once the vehicle is up
    args      [...]                        extra tri-sil arguments (e.g. ["--ndob", "off"])

``@pytest.mark.every_airframe`` (optionally ``every_airframe(hover=True)``) runs the test once per
airframe of the package, filtered by its capabilities; ``--tri-airframe`` narrows it to one.

Artefacts: every session writes a tlog. For a failed test it is kept under ``--tri-artifacts DIR``
(default ``tri-sil-artifacts``) with the figures ``tri-gcs plot`` draws, and its path is printed in the
test report. ``--tri-metrics PATH`` writes, per test, its metrics (max position and attitude error
against the autopilot's reference, saturated fraction, sim seconds) as JSON; with pytest's own
``--junitxml`` they also go into the report as properties (and beside it as ``<report>.metrics.json``
unless ``--tri-metrics`` says otherwise).
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

from airframes import available_airframes, load_airframe

if TYPE_CHECKING:  # imported by the fixtures: pytest loads this plugin before a conftest can put the compiled
    # modules' loader ahead of its assertion rewriting, and the session reaches the compiled frame codec
    from gcs_tools.sil_session import SilSession
    from gcs_tools.testing.vehicle import Vehicle

DEFAULT_AIRFRAME = "tilt_tri_2dof"
NO_AIRFRAME = "no-airframe-with-these-capabilities"
_METRICS: dict[str, dict[str, Any]] = {}


def pytest_addoption(parser: pytest.Parser) -> None:
    g = parser.getgroup("trirotor-sil", "trirotor-sil SIL tests")
    g.addoption("--tri-airframe", default=None, help="airframe of the sil fixture (and the only one "
                "every_airframe tests run on)")
    g.addoption("--tri-speed", default="max", help="lockstep speed: 1, N or max (default max)")
    g.addoption("--tri-seed", type=int, default=0, help="simulator seed (default 0)")
    g.addoption("--tri-artifacts", default="tri-sil-artifacts", help="where the tlog and figures of a failed "
                "test are kept")
    g.addoption("--tri-metrics", default=None, help="write each test's flight metrics to this JSON file")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "tri_sil(airframe=, speed=, seed=, params=, faults=, args=): options of "
                            "the sil fixture for this test")
    config.addinivalue_line("markers", "every_airframe(**capabilities): run the test once per airframe (with "
                            "those capabilities, e.g. hover=True)")


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    marker = metafunc.definition.get_closest_marker("every_airframe")
    if marker is None:
        return
    wanted = metafunc.config.getoption("--tri-airframe")
    names = [wanted] if wanted else available_airframes()
    chosen = [n for n in names if all(getattr(load_airframe(n).capabilities, k) == v for k, v in marker.kwargs.items())]
    if "tri_airframe" not in metafunc.fixturenames:
        metafunc.fixturenames.append("tri_airframe")
    # none left (e.g. --tri-airframe names one without the capability): one placeholder, deselected below
    metafunc.parametrize("tri_airframe", chosen or [NO_AIRFRAME], ids=chosen or [NO_AIRFRAME])


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """An every_airframe test with no airframe to run on is deselected, as `-k` would, not skipped."""
    unwanted = [i for i in items if getattr(getattr(i, "callspec", None), "params", {}).get("tri_airframe")
                == NO_AIRFRAME]
    if unwanted:
        config.hook.pytest_deselected(items=unwanted)
        items[:] = [i for i in items if i not in unwanted]


@pytest.fixture
def tri_airframe(request: pytest.FixtureRequest) -> str:
    """The airframe of this test: its every_airframe parameter, the tri_sil marker, or --tri-airframe."""
    marker = request.node.get_closest_marker("tri_sil")
    if marker is not None and "airframe" in marker.kwargs:
        return str(marker.kwargs["airframe"])
    return str(request.config.getoption("--tri-airframe") or DEFAULT_AIRFRAME)


@pytest.fixture
def sil(request: pytest.FixtureRequest, tmp_path: Path, tri_airframe: str) -> Iterator[SilSession]:
    """A running simulator + autopilot pair; everything stopped after the test."""
    opts = dict(request.node.get_closest_marker("tri_sil").kwargs) if request.node.get_closest_marker("tri_sil") \
        else {}
    args = list(opts.get("args", []))
    params = opts.get("params")
    if params:
        overlay = tmp_path / "params.yaml"
        overlay.write_text("".join(f"{k}: {float(v)!r}\n" for k, v in dict(params).items()))
        args += ["--params-file", str(overlay)]
    else:
        args += ["--params-file", str(tmp_path / "params.yaml")]  # never the user's own overlay
    from gcs_tools.sil_session import SilSession

    tlog = tmp_path / "flight.tlog"
    session = SilSession(speed=str(opts.get("speed", request.config.getoption("--tri-speed"))),
                         seed=int(opts.get("seed", request.config.getoption("--tri-seed"))), airframe=tri_airframe,
                         tlog=tlog, extra_args=args, log=(tmp_path / "sil.log").open("w"))
    session.__enter__()
    request.node.tri_tlog = tlog
    try:
        yield session
    finally:
        session.__exit__(None, None, None)
        if session.log is not None:
            session.log.close()


@pytest.fixture
def ground_station(request: pytest.FixtureRequest, sil: SilSession, tri_airframe: str) -> Vehicle:
    """The connected vehicle (gcs_tools.testing.Vehicle); faults of the tri_sil marker injected."""
    from gcs_tools.testing.vehicle import Vehicle

    assert sil.gs is not None
    vehicle = Vehicle(sil.gs, tri_airframe, getattr(request.node, "tri_tlog", None))
    vehicle.gs.wait_heartbeat()
    vehicle.gs.wait_until(lambda: "LOCAL_POSITION_NED" in vehicle.gs.latest, 10.0, "telemetry")
    marker = request.node.get_closest_marker("tri_sil")
    for fault in (marker.kwargs.get("faults", []) if marker else []):
        vehicle.inject_fault(*fault)
    request.node.tri_vehicle = vehicle
    return vehicle


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Iterator[None]:
    outcome: Any = yield
    report = outcome.get_result()
    if report.when != "call":
        return
    vehicle = getattr(item, "tri_vehicle", None)
    if vehicle is not None:
        m = vehicle.metrics()
        _METRICS[item.nodeid] = {"outcome": report.outcome, "airframe": vehicle.airframe, **m}
        for k, v in m.items():
            item.user_properties.append((k, v))
    tlog = getattr(item, "tri_tlog", None)
    if report.failed and tlog is not None:
        item.tri_keep = True  # type: ignore[attr-defined]  # copied once the session has stopped (the tlog is complete then)


@pytest.hookimpl(trylast=True)
def pytest_runtest_teardown(item: pytest.Item) -> None:
    if not getattr(item, "tri_keep", False):
        return
    tlog: Path = item.tri_tlog  # type: ignore[attr-defined]
    safe = item.nodeid.replace("/", "_").replace("::", "__").replace("[", "_").replace("]", "")
    out = Path(item.config.getoption("--tri-artifacts")) / safe
    out.mkdir(parents=True, exist_ok=True)
    kept = out / tlog.name
    shutil.copy2(tlog, kept)
    figures: list[Path] = []
    try:
        from gcs_tools.scenarios import figures as fig
        from gcs_tools.tlog import read_tlog

        figures = fig.draw_all(read_tlog(kept), out, item.nodeid, 0.0, None, None)
    except Exception as e:  # a figure must not hide the test's own failure
        figures = []
        item.add_report_section("teardown", "tri-sil", f"figures not drawn: {e}")
    text = f"tlog kept: {kept.resolve()}" + "".join(f"\nfigure: {p.resolve()}" for p in figures)
    item.add_report_section("teardown", "tri-sil", text)
    print(f"\n[tri-sil] {text}")


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    if not _METRICS:
        return
    path = session.config.getoption("--tri-metrics")
    junit = session.config.getoption("--junitxml", default=None)
    if path is None and junit:
        path = f"{junit}.metrics.json"
    if path:
        Path(path).write_text(json.dumps(_METRICS, indent=2, default=float) + "\n")
