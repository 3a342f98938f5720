import os
import sys
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def _compiled_modules_first() -> None:
    """The in-process tests run what users run: the compiled hot loop where it is built (native/). pytest's
    assertion rewriting claims every module of this distribution (its pytest11 plugin marks them) and
    would import them from their sources; the loader goes ahead of it, so only the tests' own modules
    are rewritten. The pure-Python program is tested by `make test`'s second pass (TRI_NATIVE=0) and
    tests/test_native.py. Nothing the loader serves may be imported yet: a module of the compiled set
    imported as source beside the compiled rest would be two copies of its classes."""
    from native.loader import installed_finder

    finder = installed_finder()
    if finder is None:
        return
    early = sorted(set(finder.active()) & set(sys.modules))
    assert not early, f"imported from source before the compiled modules could be loaded: {early}"
    sys.meta_path.remove(finder)
    sys.meta_path.insert(0, finder)


_compiled_modules_first()


import pytest  # noqa: E402


@pytest.fixture(autouse=True)
def _isolated_param_overlay(tmp_path, monkeypatch):
    """Every tri-autopilot a test starts reads and writes its parameter overlay in the test's
    tmp dir, never <airframe>.params.yaml in the repo (a developer's `param set` must not leak
    into the suite, nor one test's into the next)."""
    monkeypatch.setenv("TRI_PARAMS_FILE", str(tmp_path / "params.yaml"))
