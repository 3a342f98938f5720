"""Imports every ground-station service module so its handlers, commands, streams and tick hooks
are registered (as autopilot/stages.py does for the stage registries). A new service is a new
module plus a line here; the loop never changes."""

from autopilot import reboot  # noqa: F401
from autopilot.gcs import (  # noqa: F401
    estimator_telemetry,
    ftp,
    gps_telemetry,
    guided,
    hud_telemetry,
    identity,
    logs,
    manual_control,
    rc_telemetry,
    standard_modes,
)
from autopilot.params import protocol  # noqa: F401
