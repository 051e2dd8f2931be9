"""Local planning: the CMU-style trajectory library, collision checking and path following."""

from groupnav.planning.local.library import LibraryConfig, PathLibrary, build_library
from groupnav.planning.local.planner import LocalPlan, LocalPlanner, LocalPlannerConfig

__all__ = ["LibraryConfig", "PathLibrary", "build_library", "LocalPlan", "LocalPlanner", "LocalPlannerConfig"]
