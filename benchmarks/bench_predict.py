"""Predictor training and inference speed (same as `groupnav bench --only predict`)."""

from groupnav.bench.predict import run
from groupnav.report import print_json

if __name__ == "__main__":
    print_json(run())
