"""Imports every stage module so its registry entries exist; the airframe picks by name."""

from autopilot.allocation import reversible_mapping  # noqa: F401
from autopilot.control import feedback_linearization, ndob, pid  # noqa: F401
from autopilot.estimation import ground_truth  # noqa: F401
