"""planning subsystem."""
