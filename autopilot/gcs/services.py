"""Imports every ground-station service module so its handlers, commands, streams and tick hooks
are registered (as autopilot/stages.py does for the stage registries). A new service is a new
module plus a line here; the loop never changes."""

from autopilot.gcs import estimator_telemetry, ftp, guided, identity, manual_control, standard_modes  # noqa: F401
from autopilot.params import protocol  # noqa: F401
