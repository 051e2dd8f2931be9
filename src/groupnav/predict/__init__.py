"""predict subsystem."""
