"""Control allocation: body wrench U -> actuator setpoints."""
