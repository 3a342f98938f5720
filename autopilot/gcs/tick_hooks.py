"""Work a ground-station service does once per tick, after telemetry (e.g. pacing a parameter
download, announcing a mode change). A service registers a function here; the loop calls each."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from autopilot.app import Autopilot

TickHook = Callable[["Autopilot"], None]
TICK_HOOKS: list[TickHook] = []


def tick_hook(fn: TickHook) -> TickHook:
    TICK_HOOKS.append(fn)
    return fn
