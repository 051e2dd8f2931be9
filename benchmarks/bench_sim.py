"""Simulator, lidar and perception speed; same figures as ``groupnav bench --only sim``."""

from groupnav.bench.sim import run
from groupnav.report import print_json

if __name__ == "__main__":
    print_json(run())
