"""Local planning: the CMU-style trajectory library, collision checking and path following."""

from groupnav.planning.local.library import LibraryConfig, PathLibrary, build_library
from groupnav.planning.local.planner import TIME_AWARE, LocalPlan, LocalPlanner, LocalPlannerConfig, TimeAwareConfig

__all__ = [
    "TIME_AWARE",
    "TimeAwareConfig",
    "LibraryConfig",
    "PathLibrary",
    "build_library",
    "LocalPlan",
    "LocalPlanner",
    "LocalPlannerConfig",
]
