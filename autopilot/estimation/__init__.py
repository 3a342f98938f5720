"""State estimators: simulator messages -> VehicleState."""
