"""The parameter table: ordered specs, current values, validation, persistence.

A set is all-or-nothing: the value is checked (finite, range, whole number, read-only, armed
state), pushed into the live stage through its spec's `apply`, and only then stored and
persisted. If any step refuses, the old value stays and the reason is returned.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import NamedTuple

from autopilot.params.overlay import read_overlay, write_overlay
from autopilot.params.spec import ParamSpec, real32, shortest_real32


class SetOutcome(NamedTuple):
    accepted: bool
    value: float  # the value now in force (the old one when refused)
    reason: str  # why it was refused; "" when accepted


def _warn(text: str) -> None:
    print(f"tri-autopilot: {text}", file=sys.stderr)


class ParamStore:
    def __init__(self, specs: Iterable[ParamSpec], overlay_path: Path | None = None,
                 is_armed: Callable[[], bool] = lambda: False, warn: Callable[[str], None] = _warn) -> None:
        self.specs = list(specs)
        self._index = {s.name: i for i, s in enumerate(self.specs)}
        if len(self._index) != len(self.specs):
            dupes = sorted({s.name for s in self.specs if sum(t.name == s.name for t in self.specs) > 1})
            raise ValueError(f"duplicate parameter names: {', '.join(dupes)}")
        self.values = [s.default for s in self.specs]
        self.overlay_path = overlay_path
        self.is_armed = is_armed
        self.warn = warn

    # --- lookup ------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self.specs)

    def index(self, name: str) -> int | None:
        return self._index.get(name.strip().upper())

    def value(self, name: str) -> float:
        i = self._index[name]
        return self.values[i]

    def wire_value(self, index: int) -> float:
        return real32(self.values[index])

    # --- changes -----------------------------------------------------------------------

    def set(self, name: str, value: float, persist: bool = True) -> SetOutcome:
        i = self.index(name)
        if i is None:
            return SetOutcome(False, float("nan"), f"unknown parameter {name!r}")
        spec = self.specs[i]
        reason = spec.check(value)
        if reason is None and spec.disarmed_only and self.is_armed():
            reason = f"{spec.name} can change only while disarmed"
        if reason is not None:
            return SetOutcome(False, self.values[i], reason)
        new = shortest_real32(value)
        assert spec.apply is not None  # read-only refused by check()
        try:
            spec.apply(new)
        except (ValueError, ArithmeticError) as e:
            return SetOutcome(False, self.values[i], f"{spec.name}: {e}")
        self.values[i] = new
        if persist:
            self.save()
        return SetOutcome(True, new, "")

    def reapply(self, names: Iterable[str]) -> None:
        """Push the stored values again (a stage was rebuilt and starts from its defaults)."""
        for name in names:
            i = self._index[name]
            apply = self.specs[i].apply
            if apply is not None:
                apply(self.values[i])

    # --- persistence -------------------------------------------------------------------

    def changed(self) -> dict[str, float]:
        return {s.name: v for s, v in zip(self.specs, self.values, strict=True) if real32(v) != real32(s.default)}

    def save(self) -> None:
        if self.overlay_path is None:
            return
        try:
            write_overlay(self.overlay_path, self.changed())
        except OSError as e:  # the value is in force; only its persistence failed
            self.warn(f"could not write {self.overlay_path}: {e}")

    def load_overlay(self, skip: Iterable[str] = ()) -> int:
        """Apply the overlay file's values; bad entries are warned about and ignored. Returns
        how many were applied. Names in `skip` are left alone (a command-line flag decides them)."""
        if self.overlay_path is None:
            return 0
        values, warnings = read_overlay(self.overlay_path)
        for w in warnings:
            self.warn(w)
        skipped = set(skip)
        applied = 0
        for name, value in values.items():
            if name in skipped:
                self.warn(f"{self.overlay_path}: {name} ignored, the command line sets it")
                continue
            outcome = self.set(name, value, persist=False)
            if outcome.accepted:
                applied += 1
            else:
                self.warn(f"{self.overlay_path}: {outcome.reason}, ignored")
        return applied
