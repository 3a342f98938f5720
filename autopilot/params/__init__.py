"""Parameters: every gain, limit, rate and failsafe setting as a named REAL32 parameter.

* `spec.py`     one parameter: range, description, how a value reaches the live stage
* `stages.py`   the parameters of each pluggable stage, by stage name (controllers, NDOB, allocator, ...)
* `vehicle.py`  guidance, failsafe and loop parameters
* `catalog.py`  assembles the table for one autopilot
* `store.py`    values, validation, all-or-nothing sets, the overlay
* `overlay.py`  the YAML overlay beside the airframe file (`<airframe>.params.yaml`)
* `protocol.py` the MAVLink parameter protocol (PARAM_REQUEST_LIST / _READ / PARAM_SET -> PARAM_VALUE)
"""

from autopilot.params.catalog import build_param_store
from autopilot.params.overlay import default_overlay_path
from autopilot.params.spec import ParamSpec
from autopilot.params.store import ParamStore, SetOutcome

__all__ = ["ParamSpec", "ParamStore", "SetOutcome", "build_param_store", "default_overlay_path"]
