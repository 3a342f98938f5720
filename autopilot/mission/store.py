"""The mission held by the vehicle: the items as uploaded, their validated steps, and progress.

`current` is the item MISSION_CURRENT reports. `version` changes whenever the list or the
current item does, so whoever streams MISSION_CURRENT can send it at once on a change.
"""

from __future__ import annotations

from autopilot.mission.items import WireItem
from autopilot.mission.plan import Step

MAX_ITEMS = 1000


class MissionStore:
    def __init__(self) -> None:
        self.items: list[WireItem] = []
        self.steps: list[Step] = []
        self.current = 0
        self.started = False  # an item of this mission has been flown
        self.complete = False
        self.version = 0  # bumped on any change MISSION_CURRENT shows
        self.mission_version = 0  # bumped when the list itself changes

    def __len__(self) -> int:
        return len(self.items)

    def _changed(self, list_changed: bool = False) -> None:
        self.version += 1
        if list_changed:
            self.mission_version += 1

    def replace(self, items: list[WireItem], steps: list[Step]) -> None:
        if len(items) != len(steps):
            raise ValueError("every item needs its step")
        self.items = list(items)
        self.steps = list(steps)
        self.current = 0
        self.started = False
        self.complete = False
        self._changed(list_changed=True)

    def clear(self) -> None:
        self.replace([], [])

    def set_current(self, seq: int) -> bool:
        if not 0 <= seq < len(self.items):
            return False
        if seq != self.current or self.complete:
            self.current = seq
            self.complete = False
            self._changed()
        return True

    def advance(self) -> None:
        """The current item is done: go to the next, or mark the mission complete after the last."""
        self.started = True
        if self.current + 1 < len(self.items):
            self.current += 1
        else:
            self.complete = True
        self._changed()

    def restart(self) -> None:
        self.current = 0
        self.started = False
        self.complete = False
        self._changed()
