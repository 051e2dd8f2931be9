"""groups subsystem."""
