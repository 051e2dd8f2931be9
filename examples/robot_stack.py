"""The navigation stack on its own, as on a robot: your scans and odometry in, commands out.

    python examples/robot_stack.py [--planner group-navigan] [--scans 60]

A real robot fills each `Scan` from its laser driver and localisation and sends each
`Command` to its base; here a simulator stands in for both, and nothing but the scan,
the odometry and the goal reaches the stack.
"""

import argparse

import numpy as np

from groupnav.nav.planners import StackConfig
from groupnav.nav.stack import NavigationStack
from groupnav.perception.types import Scan
from groupnav.sim.scenario import load_scenario
from groupnav.sim.world import World

parser = argparse.ArgumentParser()
parser.add_argument("--planner", default="group-navigan")
parser.add_argument("--scans", type=int, default=60, help="scans to drive for (10 per second)")
args = parser.parse_args()

world = World(load_scenario("paper-2groups"), seed=0)  # stands in for the robot and its sensors
prior_map = world.prior_map()  # on a robot: the static map as (S, 2, 2) line segments, metres
goal = world.robot_goal  # map frame
start = float(np.linalg.norm(world.robot.position - goal))
stack = NavigationStack(prior_map, world.robot.limits, dt=0.1, config=StackConfig(planner=args.planner))

for _ in range(args.scans):
    sim_scan = world.scan()  # on a robot: the laser driver's ranges and the localisation pose
    scan = Scan(sim_scan.stamp, sim_scan.angles, sim_scan.ranges, sim_scan.pose, sim_scan.range_max)
    odometry = (world.robot.v, world.robot.omega)  # measured forward speed and yaw rate
    out = stack.step(scan, odometry, goal)
    world.step(out.command)  # on a robot: publish out.command as cmd_vel

x, y = world.robot.position
left = float(np.linalg.norm(world.robot.position - goal))
print(f"goal {start:.2f} m away at the start, {left:.2f} m after {args.scans / 10:.1f} s")
print(
    f"robot at ({x:.2f}, {y:.2f}), {len(out.tracks)} people tracked, "
    f"{len(set(out.groups.values()))} groups, heading for waypoint {np.round(out.waypoint, 2).tolist()}, "
    f"command v = {out.command.v:.2f} m/s, omega = {out.command.omega:.2f} rad/s"
)
