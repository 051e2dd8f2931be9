"""perception subsystem."""
