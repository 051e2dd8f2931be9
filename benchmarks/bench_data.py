"""Data loading/windowing and CV evaluation speed (same as `groupnav bench --only data`)."""

from groupnav.bench.data import run
from groupnav.report import print_json

if __name__ == "__main__":
    print_json(run())
