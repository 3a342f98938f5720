"""A fleet on the bus: ``tri-sil --fleet 3`` (sysids 1..3), a router, a bridge, and one pymavlink
connection that sees the three vehicles and flies each to its own point; ``tri-gcs fleet watch``
shows all three in one table; Ctrl-C stops the whole fleet promptly."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip("zenoh")

from gcs_tools import cli  # noqa: E402
from gcs_tools.bus_session import BridgeProcess, RouterProcess  # noqa: E402
from gcs_tools.fleet import FleetStation, fly_to_points  # noqa: E402
from gcs_tools.sil_session import free_udp_port  # noqa: E402

PY = sys.executable
POINTS = {1: (1.0, 0.0, -1.5), 2: (0.0, 1.0, -2.0), 3: (-1.0, -0.5, -1.5)}


def test_fleet_of_three_flown_by_one_client(tmp_path, capsys) -> None:
    log = open(tmp_path / "fleet.log", "w")  # noqa: SIM115 (closed below)
    with RouterProcess() as router:
        fleet_proc = subprocess.Popen([PY, "-m", "autopilot.sil", "--fleet", "3", "--zenoh", router.endpoint,
                                       "--mavlink", "none", "--speed", "max", "--quiet"],
                                      stdout=log, stderr=subprocess.STDOUT, text=True)
        port = free_udp_port()
        try:
            with BridgeProcess(router.endpoint, [f"udpout:127.0.0.1:{port}"]):
                fleet = FleetStation(f"udpin:127.0.0.1:{port}")
                try:
                    views = fleet.wait_vehicles(3, timeout_s=60)
                    assert [v.target_system for v in views] == [1, 2, 3]
                    final = fly_to_points(fleet, POINTS, tol_m=0.1, timeout_s=60)
                    assert all(d < 0.1 for d in final.values()), final
                    for v in views:  # each is where it was sent, not where another was
                        assert min(POINTS, key=lambda k, v=v: sum((a - b) ** 2 for a, b in
                                                                 zip(v.position(), POINTS[k], strict=True))) \
                            == v.target_system
                    capsys.readouterr()
                    assert cli.main(["fleet", "watch", "--zenoh", router.endpoint, "--seconds", "1.2",
                                     "--interval", "0.4"]) == 0
                    last = capsys.readouterr().out.strip().split("\n\n")[-1].splitlines()
                    assert last[0].split()[:3] == ["sysid", "t", "s"]
                    rows = {int(line.split()[0]): line for line in last[1:]}
                    assert sorted(rows) == [1, 2, 3]
                    assert all("AUTO.LOITER" in r and " yes " in r and "in_air" in r for r in rows.values()), rows
                finally:
                    fleet.close()
            assert fleet_proc.poll() is None  # nothing died on the way
        finally:
            fleet_proc.send_signal(signal.SIGINT)
            start = time.monotonic()
            code = fleet_proc.wait(timeout=30)
            stopped_in = time.monotonic() - start
            log.close()
    assert code == 0, (tmp_path / "fleet.log").read_text()[-2000:]
    assert stopped_in < 10.0
