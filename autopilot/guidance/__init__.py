"""Guidance: turns offboard setpoints and mode goals into smooth trajectories for the controller."""
