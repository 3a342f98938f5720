"""Actuator health: estimated from the simulator's actuator feedback, used by the allocators.

* ``types``       ActuatorHealth (per rotor efficiency, per joint stuck angle) and the allocator's
                  Assessment of it (can it still balance the vehicle, what it gives up)
* ``estimators``  one estimator per motor (speed-governed or torque-driven) and per tilt servo
* ``monitor``     HealthMonitor: feeds the estimators, publishes the health, hands it to the
                  allocator once per tick and exposes ``uncontrollable`` / ``reason``
"""

from autopilot.health.monitor import HealthMonitor
from autopilot.health.types import ActuatorHealth, Assessment, nominal_health

__all__ = ["ActuatorHealth", "Assessment", "HealthMonitor", "nominal_health"]
