"""Imports every stage module so its registry entries exist; the airframe picks by name."""

from autopilot.allocation import reversible_mapping, rotor_torque, tilt_inverse_map  # noqa: F401
from autopilot.control import feedback_linearization, fl_hinf, ndob, output_zeroing, pid  # noqa: F401
from autopilot.estimation import ekf, ground_truth  # noqa: F401
