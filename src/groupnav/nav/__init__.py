"""The navigation system: the loop that wires sensing, tracking, groups and planning."""
