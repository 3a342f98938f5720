"""Compile the hot loop's modules to C extensions with mypyc, into the virtual environment.

    python -m native.build          (make native; make demo, test, bench and soak run it when a source changed)

mypyc (PyPI, part of mypy) compiles the type-annotated sources as they are: floats unboxed, native
classes, direct calls between compiled modules. Only the modules a profile of a flight puts in the
lockstep period are compiled (vehicles, physics, sensors, estimator, controllers, observer, allocators, health
estimators, guidance); the rest stays interpreted and calls into them as into any module.

The extensions go to ``<venv>/native/``, never next to the sources, and ``trirotor_native`` (a copy
of native/loader.py, started by a .pth line) loads them while the sources are the ones they were
built from. The pure-Python program is unchanged and stays tested (TRI_NATIVE=0). A machine without a
C compiler or Python's headers gets a warning and runs pure Python.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import shutil
import sys
import sysconfig
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

MODULES = (
    # the sim link's glue: the lean frame codec, the period accounting and both ends' transports (the pytest
    # plugin imports none of them at start-up, before tests/conftest.py can put the loader ahead of pytest's
    # assertion rewriting)
    "mavlink_dialect/fast_parser.py",
    "mavlink_dialect/fast_packer.py",
    "mavlink_dialect/period_costs.py",
    "simulator/sim_link.py",
    "autopilot/sim_client.py",
    "autopilot/transports/tcp.py",
    "autopilot/transports/udp.py",
    "autopilot/app.py",
    "autopilot/commander.py",
    "autopilot/failsafes.py",
    "autopilot/estimator_failsafe.py",
    "autopilot/output_map.py",
    "autopilot/timing.py",
    "autopilot/gcs/link.py",
    "autopilot/gcs/telemetry.py",
    "autopilot/gcs/estimator_telemetry.py",
    "autopilot/mission/service.py",
    "simulator/rigid_body.py",
    "simulator/rotor_body.py",
    "simulator/actuators.py",
    "simulator/environment.py",
    "simulator/rotor_kinematics.py",
    "simulator/gaussian.py",
    "simulator/sensors.py",
    "simulator/vehicle.py",
    "simulator/torque_vehicle.py",
    "autopilot/mathutil.py",
    "autopilot/estimation/ekf.py",
    "autopilot/estimation/ekf_core.py",
    "autopilot/estimation/ekf_fusion.py",
    "autopilot/estimation/ekf_records.py",
    "autopilot/health/monitor.py",
    "autopilot/health/estimators.py",
    "autopilot/control/base.py",
    "autopilot/control/feedback_linearization.py",
    "autopilot/control/fl_hinf.py",
    "autopilot/control/lti_runtime.py",
    "autopilot/control/ndob.py",
    "autopilot/control/output_zeroing.py",
    "autopilot/control/skew_model.py",
    "autopilot/guidance/navigator.py",
    "autopilot/guidance/reference_model.py",
    "autopilot/guidance/circle_motion.py",
    "autopilot/allocation/common.py",
    "autopilot/allocation/arm_sets.py",
    "autopilot/allocation/small_solve.py",
    "autopilot/allocation/interior_point.py",
    "autopilot/allocation/prioritized.py",
    "autopilot/allocation/decoupled_prioritized.py",
    "autopilot/allocation/health_report.py",
    "autopilot/allocation/reversible_mapping.py",
    "autopilot/allocation/tilt_inverse_map.py",
    "autopilot/allocation/rotor_torque.py",
)

# mypyc's optimisation level: 1 builds in two thirds of level 3's time, and the physics step and the
# control step run within 10 % of level 3 (measured on this project's modules)
OPT_LEVEL = "1"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _module_name(rel: Path) -> str:
    return ".".join(rel.with_suffix("").with_suffix("").parts)  # a/b.cpython-311-x86_64-linux-gnu.so -> a.b


def build(out: Path) -> dict[str, object]:
    from mypyc.build import mypycify
    from setuptools import setup

    work = out / "work"
    lib = out / "lib"
    shutil.rmtree(out, ignore_errors=True)
    sources = [ROOT / m for m in MODULES]
    cwd = os.getcwd()
    os.chdir(ROOT)  # mypyc names the modules by their paths from here
    try:
        extensions = mypycify([str(m) for m in MODULES], opt_level=OPT_LEVEL, separate=True,
                              target_dir=str(work / "c"))
        setup(name="trirotor-native", ext_modules=extensions,
              script_args=["--quiet", "build_ext", "--build-lib", str(lib), "--build-temp", str(work / "o"),
                           "--parallel", str(os.cpu_count() or 1)])
    finally:
        os.chdir(cwd)
    built = {_module_name(p.relative_to(lib)): str(p.relative_to(out)) for p in sorted(lib.rglob("*.so"))}
    missing = [m for m in MODULES if _module_name(Path(m)) not in built]
    if missing:
        raise RuntimeError(f"no extension built for {', '.join(missing)}")
    shutil.rmtree(work, ignore_errors=True)
    return {"sources": {str(s): _sha256(s) for s in sources}, "extensions": built}


def install_loader(site_packages: Path) -> None:
    shutil.copyfile(Path(__file__).with_name("loader.py"), site_packages / "trirotor_native.py")
    (site_packages / "trirotor_native.pth").write_text("import trirotor_native; trirotor_native.install()\n")


def main() -> int:
    out = Path(sys.prefix) / "native"
    site_packages = Path(sysconfig.get_paths()["purelib"])
    if sys.prefix == sys.base_prefix:
        print("native.build: run it with the virtual environment's python (make native)", file=sys.stderr)
        return 2
    manifest = out / "manifest.json"
    manifest.unlink(missing_ok=True)  # a failed build leaves pure Python, never an older build
    t0 = time.monotonic()
    said = io.StringIO()  # mypyc's notes on every generator it turns into a list: shown only with a failure
    try:
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
            content = build(out)
    except (Exception, SystemExit) as e:  # setuptools reports a compiler failure as SystemExit
        sys.stderr.write(said.getvalue())
        print(f"native.build: WARNING: could not compile the hot loop ({e}); running pure Python", file=sys.stderr)
        return 0
    manifest.write_text(json.dumps(content, indent=1) + "\n")
    install_loader(site_packages)
    print(f"native.build: {len(MODULES)} modules compiled in {time.monotonic() - t0:.0f} s -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
