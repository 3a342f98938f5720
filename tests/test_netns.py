"""Three hosts: the simulator, the autopilot and a ground station each in its own network namespace,
with a zenoh router in a fourth between them, and a flight across them: take-off, offboard, land.

Topology (made and removed here; private addresses of its own, nothing else touched):

    [sim ns] 10.77.1.2 ---veth--- 10.77.1.1 \\
    [ap ns]  10.77.2.2 ---veth--- 10.77.2.1 -[router ns: tri-gcs router]
    [gcs ns] 10.77.3.2 ---veth--- 10.77.3.1 /

No IP forwarding: the three "hosts" cannot reach one another, only the router, so the sim link
(tri-sim --link zenoh, tri-autopilot --sim zenoh) and the ground-station link (tri-autopilot --zenoh,
tri-gcs bridge in the gcs namespace, a pymavlink client on that namespace's loopback) both cross the
router. Needs root (CAP_SYS_ADMIN, CAP_NET_ADMIN) and iproute2; otherwise the test says why and skips.
The namespaces (and their veths) go even when the flight fails.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import shutil
import subprocess
import sys
import threading
from collections.abc import Callable, Iterator
from typing import TypeVar

import pytest

pytest.importorskip("zenoh")

from gcs_tools.bus_session import BridgeProcess, RouterProcess, finish, spawn  # noqa: E402
from gcs_tools.client import PX4_HOLD, GroundStation  # noqa: E402
from gcs_tools.flight import ensure_airborne, goto, land  # noqa: E402
from mavlink_dialect import mavlink as ml  # noqa: E402

PY = sys.executable
CLONE_NEWNET = 0x40000000
HOSTS = {"sim": 1, "ap": 2, "gcs": 3}  # namespace -> the third octet of its link to the router
T = TypeVar("T")


def ip(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=10)


def why_no_namespaces() -> str | None:
    if sys.platform != "linux":
        return "network namespaces are Linux only"
    if os.geteuid() != 0:
        return "network namespaces need root (CAP_SYS_ADMIN and CAP_NET_ADMIN); run as root to fly across hosts"
    if shutil.which("ip") is None:
        return "iproute2's ip is not installed"
    return None


@contextlib.contextmanager
def namespaces() -> Iterator[dict[str, str]]:
    """{"router": ns, "sim": ns, "ap": ns, "gcs": ns}; everything made here is removed after."""
    tag = f"tri{os.getpid() % 100000}"
    names = {role: f"{tag}{role}" for role in ("router", *HOSTS)}
    made: list[str] = []
    try:
        for ns in names.values():
            r = ip("netns", "add", ns)
            if r.returncode != 0:
                pytest.skip(f"cannot make a network namespace here: {r.stderr.strip()}")
            made.append(ns)
            ip("-n", ns, "link", "set", "lo", "up")
        for host, octet in HOSTS.items():
            near, far = f"{tag}{host[0]}r", f"{tag}{host[0]}h"  # veth names: at most 15 characters
            steps = [("link", "add", near, "netns", names["router"], "type", "veth", "peer", "name", far,
                      "netns", names[host]),
                     ("-n", names["router"], "addr", "add", f"10.77.{octet}.1/24", "dev", near),
                     ("-n", names[host], "addr", "add", f"10.77.{octet}.2/24", "dev", far),
                     ("-n", names["router"], "link", "set", near, "up"),
                     ("-n", names[host], "link", "set", far, "up")]
            for step in steps:
                r = ip(*step)
                assert r.returncode == 0, f"ip {' '.join(step)}: {r.stderr}"
        yield names
    finally:
        for ns in made:
            ip("netns", "del", ns)  # takes its veths with it


def in_netns(ns: str, make: Callable[[], T]) -> T:
    """make() run in a thread that joined namespace ns: the sockets it opens live there."""
    libc = ctypes.CDLL(None, use_errno=True)
    out: list[T] = []
    errors: list[BaseException] = []

    def run() -> None:
        try:
            with open(f"/var/run/netns/{ns}") as f:
                if libc.setns(f.fileno(), CLONE_NEWNET) != 0:
                    raise OSError(ctypes.get_errno(), f"setns {ns}")
            out.append(make())
        except BaseException as e:  # handed to the caller's thread
            errors.append(e)

    t = threading.Thread(target=run)
    t.start()
    t.join()
    if errors:
        raise errors[0]
    return out[0]


def test_without_root_the_reason_is_given(monkeypatch) -> None:
    monkeypatch.setattr(os, "geteuid", lambda: 1000)
    assert "root" in (why_no_namespaces() or "")


def test_take_off_offboard_land_across_three_namespaces() -> None:
    reason = why_no_namespaces()
    if reason is not None:
        pytest.skip(reason)
    with namespaces() as ns:
        # the hosts see the router's address on their link, and nothing of one another
        assert "10.77.2." not in ip("-n", ns["sim"], "route").stdout
        assert "10.77.1." not in ip("-n", ns["ap"], "route").stdout
        router = RouterProcess("tcp/10.77.1.1:0", prefix=["ip", "netns", "exec", ns["router"]],
                               extra_listen=["tcp/10.77.2.1:0", "tcp/10.77.3.1:0"])
        procs: list[subprocess.Popen[str]] = []
        gs: GroundStation | None = None
        try:
            router.start()
            at = {loc.split("/")[1].split(":")[0]: loc for loc in router.locators}  # address -> locator
            sim_bus, ap_bus, gcs_bus = at["10.77.1.1"], at["10.77.2.1"], at["10.77.3.1"]
            sim, _ = spawn([PY, "-m", "simulator.main", "--link", f"zenoh:{sim_bus}", "--sysid", "1",
                               "--speed", "4", "--seed", "5", "--quiet"], "listening on zenoh:",
                              prefix=["ip", "netns", "exec", ns["sim"]])
            procs.append(sim)
            procs.append(subprocess.Popen(
                ["ip", "netns", "exec", ns["ap"], PY, "-m", "autopilot.main", "--sim", f"zenoh:{ap_bus}",
                 "--zenoh", ap_bus, "--sysid", "1", "--mavlink", "none", "--seed", "5", "--quiet"], text=True))
            gs = in_netns(ns["gcs"], lambda: GroundStation("udpin:127.0.0.1:0"))  # on the gcs host's loopback
            gcs_port = gs.conn.port.getsockname()[1]
            bridge = BridgeProcess(gcs_bus, [f"udpout:127.0.0.1:{gcs_port}"], prefix=["ip", "netns", "exec", ns["gcs"]])
            bridge.start()
            procs.append(bridge.proc)  # type: ignore[arg-type]
            assert gs.wait_heartbeat().get_srcSystem() == 1
            ensure_airborne(gs, 2.0)
            assert gs.px4_mode == PX4_HOLD
            e_pos, _ = goto(gs, (1.0, -0.5, -2.5), timeout_s=40)
            assert e_pos < 0.05
            land(gs)
            assert not gs.armed and gs.landed_state == ml.MAV_LANDED_STATE_ON_GROUND
            assert all(p.poll() is None for p in procs)
        finally:
            if gs is not None:
                gs.close()
            for p in reversed(procs):
                finish(p)
            router.stop()
    for name in ns.values():  # gone, even had the flight failed
        assert name not in ip("netns", "list").stdout
