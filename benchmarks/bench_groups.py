"""Group-classifier speed benchmark; same figures as `groupnav bench --only groups`."""

from groupnav.bench.groups import run
from groupnav.report import print_json

if __name__ == "__main__":
    print_json(run())
