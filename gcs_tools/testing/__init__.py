"""Write your own SIL tests: the pytest plugin (gcs_tools/testing/plugin.py, installed as the entry
point ``pytest11``) and the ground-station API it hands a test (``Vehicle``, ``Samples``,
``VehicleError``). See the README's "Write your own SIL test" and examples/."""

from gcs_tools.testing.vehicle import Samples, Vehicle, VehicleError

__all__ = ["Samples", "Vehicle", "VehicleError"]
