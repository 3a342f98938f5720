"""Pairs of stages that cannot fly together, refused with the reason (at start-up, on a CTRL_TYPE or
EST_TYPE change: nothing changes)."""

from __future__ import annotations

from typing import Any

GROUND_TRUTH_TYPE = 0  # EST_TYPE of the ground-truth estimator


def check_stages(controller: Any, estimator: Any) -> None:
    """ValueError with the controller's reason for a controller that asks for the truth
    (``truth_only``) on any other estimator."""
    why = getattr(controller, "truth_only", "")
    if why and getattr(estimator, "type_id", None) != GROUND_TRUTH_TYPE:
        raise ValueError(why)
