"""Contracts of the control stages. Shapes and units are fixed here, checked at construction.

* ``Controller.update(t, state, setpoint, disturbance) -> Wrench``: body FRD force (N) and
  moment (N m). ``disturbance`` is the observer's estimate d_hat, six body accelerations
  (u, v, w in m/s^2; p, q, r in rad/s^2), zeros when no observer runs.
* ``Observer.update(t, state, applied) -> Disturbance``: ``applied`` is the wrench the
  allocator actually commanded on the previous step.
"""

from __future__ import annotations

from typing import Protocol

from autopilot.types import TrajectorySetpoint, VehicleState, Wrench

Disturbance = tuple[float, float, float, float, float, float]
NO_DISTURBANCE: Disturbance = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


class Controller(Protocol):
    type_id: int  # TRI_CONTROLLER_TYPE of the dialect

    def update(
        self, t: float, state: VehicleState, setpoint: TrajectorySetpoint, disturbance: Disturbance
    ) -> Wrench: ...

    def reset(self) -> None: ...


class Observer(Protocol):
    enabled: bool

    def update(self, t: float, state: VehicleState, applied: Wrench) -> Disturbance: ...

    def reset(self, state: VehicleState | None = None) -> None: ...


def six_floats(values: object, what: str) -> tuple[float, float, float, float, float, float]:
    """Validate a gain vector from the airframe file (six positive finite numbers)."""
    if not isinstance(values, list | tuple) or len(values) != 6:
        raise ValueError(f"{what}: expected 6 numbers, got {values!r}")
    out = tuple(float(v) for v in values)
    if not all(v > 0 and v < 1e6 for v in out):
        raise ValueError(f"{what}: every entry must be positive and finite, got {out}")
    return out  # type: ignore[return-value]
