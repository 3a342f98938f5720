"""MISSION_CURRENT at 1 Hz (and on every change, see MissionService.tick)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from autopilot.gcs.telemetry import stream

if TYPE_CHECKING:
    from autopilot.app import Autopilot


@stream("MISSION_CURRENT", 1.0)
def mission_current(ap: Autopilot) -> Any:
    return ap.mission.mission_current_message()
