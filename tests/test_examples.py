"""The examples run as a user would run them, and say what they promise."""

import re
import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_robot_stack_example_drives_the_robot_toward_its_goal():
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / "robot_stack.py"), "--scans", "40"],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    ).stdout
    found = re.search(r"robot at \(([-\d.]+), ([-\d.]+)\), (\d+) people tracked, (\d+) groups.*v = ([-\d.]+) m/s", out)
    assert found, out
    x, y, people, groups, v = (float(g) for g in found.groups())
    start, left = (float(g) for g in re.search(r"goal ([\d.]+) m away at the start, ([\d.]+) m", out).groups())
    assert start - left > 2.0  # 4 s at up to 1 m/s, accelerating from rest
    assert people >= 2 and groups >= 1  # paper-2groups: two groups of walkers in view
    assert v > 0.3  # driving, not stopped
