"""Controllers (setpoint + state -> body wrench) and disturbance observers."""
