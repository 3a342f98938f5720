"""tri-autopilot: estimation -> guidance -> controller -> body wrench U -> allocator -> outputs."""
