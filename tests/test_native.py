"""The compiled hot loop (native/build.py, mypyc) against the pure-Python program it is built from.

The whole suite runs on whatever this environment loads (the compiled modules after `make native`);
here the same flights run both ways in fresh interpreters and must agree bit for bit, the pure-Python
fallback (TRI_NATIVE=0) is exercised on every airframe, and the loader's rules are checked: an edited
source turns every compiled module off, never a part of them.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from native import loader
from native.build import MODULES, ROOT
from tests.airframe_sets import ALL_AIRFRAMES

BUILT = os.path.exists(loader.manifest_path())

# A take-off and 4 s of flight in one process (the simulator's vehicle and sensors, the autopilot's
# estimator, controllers, observer, allocator and health estimators: every compiled module), then
# every number the flight ends with, printed exactly.
FLIGHT = """
import sys
from benchmarks.inprocess_flight import InProcessFlight
f = InProcessFlight(sys.argv[1], seed=3)
f.airborne(altitude_m=2.0, settle_s=4.0)
print(repr((f.vehicle.snapshot(), f.ap.state, f.ap.controls, f.ap.observer.estimate)))
print(sys.modules["simulator.rigid_body"].__file__)
"""


def _fly(airframe: str, native: bool) -> tuple[str, str]:
    env = dict(os.environ, TRI_NATIVE="1" if native else "0")
    out = subprocess.run([sys.executable, "-c", FLIGHT, airframe], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    numbers, where = out.stdout.strip().splitlines()[-2:]
    return numbers, where


@pytest.mark.parametrize("airframe", ALL_AIRFRAMES)
def test_pure_python_and_compiled_fly_the_same(airframe):
    pure, pure_file = _fly(airframe, native=False)
    assert pure_file.endswith("simulator/rigid_body.py")  # TRI_NATIVE=0: the sources, whatever is built
    if not BUILT:
        return  # nothing compiled in this environment (test_build_state says why): the fallback flew
    compiled, compiled_file = _fly(airframe, native=True)
    assert compiled_file.endswith(".so"), compiled_file
    assert compiled == pure  # every float of the state, the outputs, the estimate: the same bits


def test_build_state_is_what_this_environment_loads():
    """Built: every listed module comes from its extension in the environment's native directory (in a
    fresh interpreter: in this one pytest's assertion rewriting imports this distribution's modules from
    their sources, so the in-process tests run the pure-Python program). Not built (no compiler, or not
    yet): the sources, and the status line says so."""
    names = [".".join(Path(m).with_suffix("").parts) for m in MODULES]
    script = ("import importlib, sys, trirotor_native as t; print(t.status())\n"
              "for n in sys.argv[1:]: print(importlib.import_module(n).__file__)")
    out = subprocess.run([sys.executable, "-c", script, *names], cwd=ROOT, capture_output=True, text=True,
                         timeout=120)
    if not BUILT or os.environ.get(loader.ENV) == "0":
        assert loader.status().startswith("pure Python")
        return
    assert out.returncode == 0, out.stderr
    status, *files = out.stdout.strip().splitlines()
    native_dir = os.path.dirname(loader.manifest_path())
    assert status == f"compiled ({len(MODULES)} modules)"
    assert len(files) == len(MODULES)
    assert all(f.startswith(native_dir) and f.endswith(".so") for f in files), files
    with open(loader.manifest_path()) as f:
        manifest = json.load(f)
    assert sorted(manifest["sources"]) == sorted(str(ROOT / m) for m in MODULES)


def _manifest(tmp_path: Path, source_text: str, recorded: str) -> tuple[Path, Path]:
    src = tmp_path / "hot.py"
    src.write_text(source_text)
    ext = tmp_path / "lib" / "hot.so"
    ext.parent.mkdir()
    ext.write_bytes(b"")
    manifest = tmp_path / "manifest.json"
    manifest.write_text(json.dumps({"sources": {str(src): recorded, str(tmp_path / "other.py"): recorded},
                                    "extensions": {"hot": "lib/hot.so", "hot__mypyc": "lib/hot.so"}}))
    return src, manifest


def test_loader_uses_an_extension_only_while_every_source_is_unchanged(tmp_path, capsys):
    import hashlib

    text = "x = 1\n"
    sha = hashlib.sha256(text.encode()).hexdigest()
    src, manifest = _manifest(tmp_path, text, sha)
    (tmp_path / "other.py").write_text(text)
    fresh = loader.NativeFinder(str(manifest))
    spec = fresh.find_spec("hot")
    assert spec is not None and spec.origin == str(tmp_path / "lib" / "hot.so")
    assert fresh.find_spec("numpy") is None and fresh.stale == []
    assert capsys.readouterr().err == ""

    (tmp_path / "other.py").write_text("x = 2\n")  # one source of the set edited
    edited = loader.NativeFinder(str(manifest))
    assert edited.find_spec("hot") is None and edited.find_spec("hot__mypyc") is None  # all of them off
    assert edited.stale == [str(tmp_path / "other.py")] and edited.active() == {}
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "other.py changed since the compiled modules were built" in err


def test_loader_without_a_readable_manifest_is_pure_python(tmp_path):
    missing = loader.NativeFinder(str(tmp_path / "none.json"))
    assert missing.find_spec("hot") is None and missing.active() == {} and missing.reason == "not built"
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    assert loader.NativeFinder(str(broken)).find_spec("hot") is None


def test_tri_native_0_installs_nothing(monkeypatch):
    monkeypatch.setenv(loader.ENV, "0")
    before = list(sys.meta_path)
    assert loader.install() is None and sys.meta_path == before
    assert loader.status() == "pure Python (TRI_NATIVE=0)"
