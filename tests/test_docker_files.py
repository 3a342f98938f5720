"""docker/Dockerfile and docker/compose.yaml, checked statically: no container engine runs on these
machines, so nothing is built or started. The compose YAML parses; every service's command is a
real entry point of the package (or MAVProxy's) and is parsed by that command's own argparse, with
its endpoints checked as the command checks them; the ports agree (router, sim links, bridge,
published ports); the Dockerfile copies every package, installs it and runs each entry point."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import Any

import pytest
import yaml

from autopilot import main as autopilot_main
from autopilot import sil
from gcs_tools import cli
from mavlink_dialect import zenoh_bus as zb
from simulator import main as sim_main

ROOT = Path(__file__).resolve().parents[1]
DOCKER = ROOT / "docker"
PARSERS = {"tri-sil": sil.build_parser, "tri-sim": sim_main.build_parser,
           "tri-autopilot": autopilot_main.build_parser, "tri-gcs": cli.build_parser}


@pytest.fixture(scope="module")
def compose() -> dict[str, Any]:
    return yaml.safe_load((DOCKER / "compose.yaml").read_text())


@pytest.fixture(scope="module")
def services(compose: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return compose["services"]


def scripts() -> dict[str, str]:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]


def parse(argv: list[str]) -> Any:
    """argv as its command parses it; a bad flag fails the test with argparse's message."""
    try:
        return PARSERS[argv[0]]().parse_args(argv[1:])
    except SystemExit as e:
        pytest.fail(f"{' '.join(argv)}: argparse refused it (exit {e.code})")


def published(service: dict[str, Any]) -> set[tuple[int, int, str]]:
    out = set()
    for spec in service.get("ports", []):
        m = re.fullmatch(r"(?:[\d.]+:)?(\d+):(\d+)(?:/(tcp|udp))?", str(spec))
        assert m, f"port mapping {spec!r}"
        out.add((int(m[1]), int(m[2]), m[3] or "tcp"))
    return out


def zenoh_port(spec: str) -> tuple[str, int]:
    mode, settings = zb.parse_spec(spec)
    loc = (settings.get("connect/endpoints") or settings.get("listen/endpoints"))[0]
    host, port = loc.split("/", 1)[1].rsplit(":", 1)
    return host, int(port)


def test_compose_parses_and_every_command_is_a_real_entry_point(services: dict[str, dict[str, Any]]) -> None:
    entry_points = set(scripts())
    assert entry_points == set(PARSERS)  # the image's four commands
    assert {"router", "bridge", "mavproxy"} <= set(services)
    vehicles = [n for n, s in services.items() if s["command"][0] == "tri-autopilot"]
    assert len(vehicles) >= 2
    for name, service in services.items():
        cmd = service["command"]
        assert isinstance(cmd, list) and all(isinstance(a, str) for a in cmd), name
        assert service["image"] == "trirotor-sil:latest" and service["build"]["dockerfile"] == "docker/Dockerfile"
        for dep in service.get("depends_on", []):
            assert dep in services, f"{name} depends on {dep}, which is not a service"
        if cmd[0] == "mavproxy.py":
            continue
        assert cmd[0] in entry_points, f"{name}: {cmd[0]} is not an entry point of pyproject.toml"
        args = parse(cmd)
        if cmd[0] == "tri-autopilot":
            autopilot_main.check_args(args)  # every endpoint as tri-autopilot checks it before opening
        elif cmd[0] == "tri-sim" and args.link:
            zb.parse_spec(args.link.partition(":")[2])


def test_mavproxy_flags_are_mavproxys(services: dict[str, dict[str, Any]]) -> None:
    mavproxy = Path(sys.executable).with_name("mavproxy.py")
    if not mavproxy.exists():
        pytest.skip("MAVProxy is not installed (pip install -e '.[dev]')")
    helptext = subprocess.run([sys.executable, str(mavproxy), "--help"], capture_output=True, text=True,
                              timeout=60).stdout
    cmd = services["mavproxy"]["command"]
    for flag in (a.split("=")[0] for a in cmd[1:] if a.startswith("--")):
        assert re.search(rf"\s{re.escape(flag)}[\s=]", helptext), f"mavproxy.py has no {flag}"
    assert "mavproxy" in services["mavproxy"].get("profiles", [])  # optional: only with --profile mavproxy


def test_ports_agree(services: dict[str, dict[str, Any]]) -> None:
    router = parse(services["router"]["command"])
    router_ports = {zenoh_port(loc)[1] for loc in router.listen}
    assert (7447, 7447, "tcp") in published(services["router"]) and router_ports == {7447}
    sims: dict[str, Any] = {n: parse(s["command"]) for n, s in services.items() if s["command"][0] == "tri-sim"}
    sysids = []
    for name, service in services.items():
        cmd = service["command"]
        if cmd[0] == "tri-autopilot":
            ap = parse(cmd)
            sysids.append(ap.sysid)
            host, port = zenoh_port(ap.zenoh)
            assert (host, port) == ("router", 7447), name
            kind, _, rest = ap.sim.partition(":")
            if kind == "tcp":  # the simulator's container listens there
                sim_host, sim_port = rest.rsplit(":", 1)
                sim = sims[sim_host]
                assert sim.link is None and sim.host == "0.0.0.0" and sim.port == int(sim_port), name
                assert sim_host in service.get("depends_on", [])
            else:  # the sim link on the bus: the simulator is on the same router, under the same sysid
                assert zenoh_port(rest) == ("router", 7447)
                mates = [s for s in sims.values() if s.link and s.sysid == ap.sysid]
                assert len(mates) == 1 and zenoh_port(mates[0].link.partition(":")[2]) == ("router", 7447)
        elif cmd[0] == "tri-gcs" and cmd[1] == "bridge":
            bridge = parse(cmd)
            assert zenoh_port(bridge.zenoh) == ("router", 7447)
            (udp,) = bridge.udp
            kind, _, rest = udp.partition(":")
            assert kind == "udpin" and rest.rsplit(":", 1)[0] == "0.0.0.0"
            bridge_port = int(rest.rsplit(":", 1)[1])
            assert (bridge_port, bridge_port, "udp") in published(service)
    assert len(sysids) == len(set(sysids)), f"two vehicles share a sysid: {sysids}"
    master = services["mavproxy"]["command"][services["mavproxy"]["command"].index("--master") + 1]
    assert master == f"udpout:bridge:{bridge_port}"


def test_dockerfile_installs_the_package_and_its_commands(compose: dict[str, Any]) -> None:
    text = (DOCKER / "Dockerfile").read_text()
    lines = [ln.strip() for ln in re.sub(r"\\\n", " ", text).splitlines() if ln.strip() and not ln.startswith("#")]
    first = lines[0].split()
    assert first[0] == "FROM" and re.fullmatch(r"python:3\.(1[1-9])(-slim)?", first[1])  # requires-python >= 3.11
    copied = {c.rstrip("/") for ln in lines if ln.startswith("COPY") for c in ln.split()[1:-1]}
    for src in copied:
        assert (ROOT / src).exists(), f"COPY {src}: no such file in the build context"
    assert "pyproject.toml" in copied
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    for pattern in pyproject["tool"]["setuptools"]["packages"]["find"]["include"]:
        assert pattern.rstrip("*") in copied, f"package {pattern} is not copied into the image"
    run = " ".join(ln for ln in lines if ln.startswith("RUN"))
    assert "pip install --no-cache-dir ." in run
    for command in scripts():
        assert f"{command} --help" in run, f"the image build does not check {command}"
    cmd = next(ln for ln in lines if ln.startswith("CMD"))
    assert cmd.split('"')[1] in scripts()
    exposed = {tuple(p.split("/")) for ln in lines if ln.startswith("EXPOSE") for p in ln.split()[1:]}
    assert {("4560", "tcp"), ("7447", "tcp"), ("14550", "udp")} <= exposed
    build = compose["x-tri"]["build"]
    assert (DOCKER / build["context"]).resolve() == ROOT and (ROOT / build["dockerfile"]).exists()
    assert (DOCKER / "Dockerfile.dockerignore").exists()  # .venv and friends stay out of the context
