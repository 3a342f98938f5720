"""What a scenario run returns: its name, its output folder and its metrics (also in metrics.json)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

# The papers' experiments are claims about their controllers with full-state feedback: the
# scenarios fly on the simulator's truth unless told otherwise (tri-gcs scenario run --estimator ekf
# reruns them on the simulated sensors).
PAPER_ESTIMATOR = "ground_truth"


@dataclass
class RunResult:
    scenario: str
    out_dir: Path
    metrics: dict[str, Any]
