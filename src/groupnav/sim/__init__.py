"""sim subsystem: social-force crowd with groups, unicycle robot, walls, 2D lidar, scenarios.

The navigation loop uses :class:`World` (``step(Command)``, ``scan()``,
``prior_map()``); ground truth (``World.ground_truth()``) is for metrics only.
"""

from groupnav.core.forces import SocialForceParams
from groupnav.core.motion import Command, RobotLimits
from groupnav.sim.crowd import Crowd
from groupnav.sim.lidar import Lidar, LidarConfig
from groupnav.sim.robot import Robot, drive_to_goal
from groupnav.sim.scenario import (
    GroupSpec,
    RobotSpec,
    Scenario,
    ScenarioWarning,
    SpeedDist,
    builtin_names,
    load_scenario,
    parse_scenario,
    place,
    random_scenario,
)
from groupnav.sim.world import GroundTruth, PoseNoise, World

__all__ = [
    "Command",
    "Crowd",
    "GroundTruth",
    "GroupSpec",
    "Lidar",
    "LidarConfig",
    "PoseNoise",
    "Robot",
    "RobotLimits",
    "RobotSpec",
    "Scenario",
    "ScenarioWarning",
    "SocialForceParams",
    "SpeedDist",
    "World",
    "builtin_names",
    "drive_to_goal",
    "load_scenario",
    "parse_scenario",
    "place",
    "random_scenario",
]
