"""Write your own SIL tests: the pytest plugin (gcs_tools/testing/plugin.py, installed as the entry
point ``pytest11``) and the ground-station API it hands a test (``Vehicle``, ``Samples``,
``VehicleError``). See the README's "Write your own SIL test" and examples/."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from gcs_tools.testing.vehicle import Samples, Vehicle, VehicleError

__all__ = ["Samples", "Vehicle", "VehicleError"]


def __getattr__(name: str) -> Any:
    """The API on first use: pytest imports this package for its plugin at start-up, before a conftest can
    put the compiled modules' loader ahead of its assertion rewriting, so nothing of the frame codec here."""
    if name in __all__:
        from gcs_tools.testing import vehicle

        return getattr(vehicle, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
