"""viz subsystem."""
