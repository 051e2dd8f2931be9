"""The shared layer below every subsystem: the robot's command and limits, 2-D poses and
frame transforms, the crowd's force model. It imports nothing from the rest of groupnav
but ``errors``, so the simulator and the planners can both stand on it."""
