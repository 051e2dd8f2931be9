"""Planning-stack and episode speed (same as `groupnav bench --only nav`)."""

from groupnav.bench.nav import run
from groupnav.report import print_json

if __name__ == "__main__":
    print_json(run())
