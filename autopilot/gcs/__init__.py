"""Ground-station side: transports, message handlers, telemetry streams."""
