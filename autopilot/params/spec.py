"""One parameter: name, range, description, and how a new value reaches the live stage.

Every value travels as MAV_PARAM_TYPE_REAL32 (QGC and MAVProxy decode the integer types
differently), so a value is checked and stored as the float32 the wire can carry.
"""

from __future__ import annotations

import math
import re
import struct
from collections.abc import Callable
from dataclasses import dataclass

MAX_NAME_LEN = 16  # PARAM_VALUE.param_id is char[16]
NAME_RE = re.compile(r"^[A-Z][A-Z0-9_]*$")

Apply = Callable[[float], None]


def real32(value: float) -> float:
    """value as a float32 carries it (OverflowError beyond the float32 range)."""
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


def shortest_real32(value: float) -> float:
    """The shortest decimal that is the same float32 as value: 0.1, not 0.10000000149011612."""
    target = real32(value)
    for digits in range(6, 10):
        candidate = float(f"{target:.{digits}g}")
        if real32(candidate) == target:
            return candidate
    return target


@dataclass(frozen=True)
class ParamSpec:
    """A REAL32 parameter. `apply` pushes a validated value into the running autopilot; None
    means read-only. `integer` values must be whole numbers; `disarmed_only` ones may change
    only while the vehicle is disarmed (they rebuild a stage)."""

    name: str
    default: float
    minimum: float
    maximum: float
    description: str
    apply: Apply | None
    unit: str = ""
    integer: bool = False
    disarmed_only: bool = False
    source: str = ""  # where the default comes from in the airframe's autopilot section, e.g. "controller.sigma1[0]"

    def __post_init__(self) -> None:
        if len(self.name) > MAX_NAME_LEN or not NAME_RE.match(self.name):
            raise ValueError(f"parameter name {self.name!r}: at most {MAX_NAME_LEN} of A-Z, 0-9, _")
        if not (math.isfinite(self.minimum) and math.isfinite(self.maximum) and self.minimum <= self.maximum):
            raise ValueError(f"{self.name}: bad range [{self.minimum}, {self.maximum}]")
        if not self.minimum <= self.default <= self.maximum:
            raise ValueError(f"{self.name}: default {self.default} outside [{self.minimum}, {self.maximum}]")

    @property
    def read_only(self) -> bool:
        return self.apply is None

    def check(self, value: float) -> str | None:
        """None if value is acceptable, else the reason (for the STATUSTEXT)."""
        if self.read_only:
            return f"{self.name} is read-only"
        if not math.isfinite(value):
            return f"{self.name}: value must be finite"
        if self.integer and value != math.floor(value):
            return f"{self.name}: must be a whole number"
        try:
            v32 = real32(value)
        except OverflowError:
            return f"{self.name}: {value:g} outside [{self.minimum:g}, {self.maximum:g}]"
        # compare as float32: 0.6 arrives as 0.6000000238 and must still pass a maximum of 0.6
        if not real32(self.minimum) <= v32 <= real32(self.maximum):
            return f"{self.name}: {value:g} outside [{self.minimum:g}, {self.maximum:g}]"
        return None
