import os
import sys
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


import pytest  # noqa: E402


@pytest.fixture(autouse=True)
def _isolated_param_overlay(tmp_path, monkeypatch):
    """Every tri-autopilot a test starts reads and writes its parameter overlay in the test's
    tmp dir, never <airframe>.params.yaml in the repo (a developer's `param set` must not leak
    into the suite, nor one test's into the next)."""
    monkeypatch.setenv("TRI_PARAMS_FILE", str(tmp_path / "params.yaml"))
