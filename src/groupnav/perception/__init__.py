"""perception subsystem: laser scans to pedestrian tracks (prior-map subtraction, clustering, KF tracking).

Inputs and outputs are the small dataclasses of :mod:`groupnav.perception.types`,
which a real robot can fill; nothing here reads simulator ground truth.
"""

from groupnav.perception.detector import DetectorConfig, detect
from groupnav.perception.pipeline import Perception
from groupnav.perception.tracker import Tracker, TrackerConfig
from groupnav.perception.types import Detection, PriorMap, Scan, Track

__all__ = [
    "Detection",
    "DetectorConfig",
    "Perception",
    "PriorMap",
    "Scan",
    "Track",
    "Tracker",
    "TrackerConfig",
    "detect",
]
