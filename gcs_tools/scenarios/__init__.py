"""Paper 000's three experiments, flown through the SIL stack by an external ground station."""
