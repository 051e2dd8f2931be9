"""Simulator, lidar and perception speed (one thread): medians in milliseconds.

Figures: a crowd step with 18 pedestrians (paper-6groups) and with 100 (25
random groups of 4 in 40 m x 20 m); one 1440-beam scan with 18 people and the
walls; perception (detection + tracking) per scan; and one full step — world
step, scan, perception — for 18 people, against the 3 ms target (30x real
time at 10 Hz).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from threadpoolctl import threadpool_limits

from groupnav.core.motion import Command
from groupnav.perception import Perception
from groupnav.sim.robot import drive_to_goal
from groupnav.sim.scenario import load_scenario, random_scenario
from groupnav.sim.world import World

FULL_STEP_TARGET_MS = 3.0


def _median_ms(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def _warm(world: World, perception: Perception | None, steps: int = 30) -> None:
    for _ in range(steps):
        world.step(drive_to_goal(world.robot.pose, world.robot_goal, world.robot.limits))
        if perception is not None:
            perception.step(world.scan())


def run(repeats: int = 200) -> dict:
    with threadpool_limits(1):
        w18 = World(load_scenario("paper-6groups"))
        _warm(w18, None)
        step18 = _median_ms(lambda: w18.step(Command(0.5, 0.0)), repeats)

        w100 = World(random_scenario(25, 4, seed=0, area=(40.0, 20.0)))
        _warm(w100, None, 10)
        step100 = _median_ms(lambda: w100.step(Command(0.5, 0.0)), repeats // 2)

        world = World(load_scenario("paper-6groups"))
        perception = Perception(world.prior_map())
        _warm(world, perception)
        scan_ms = _median_ms(world.scan, repeats)
        scans = []
        for _ in range(repeats):
            world.step(drive_to_goal(world.robot.pose, world.robot_goal, world.robot.limits))
            scans.append(world.scan())
        it = iter(scans)
        perception_ms = _median_ms(lambda: perception.step(next(it)), repeats)

        world = World(load_scenario("paper-6groups"))
        perception = Perception(world.prior_map())
        _warm(world, perception)

        def full_step() -> None:
            world.step(drive_to_goal(world.robot.pose, world.robot_goal, world.robot.limits))
            perception.step(world.scan())

        full = _median_ms(full_step, min(repeats, 150))
    return {
        "sim_step_18_ped_ms": step18,
        "sim_step_100_ped_ms": step100,
        "scan_1440_beams_18_ped_ms": scan_ms,
        "perception_per_scan_ms": perception_ms,
        "full_step_18_ped_ms": full,
        "full_step_target_ms": FULL_STEP_TARGET_MS,
        "full_step_real_time_factor_10hz": 100.0 / full,
    }
