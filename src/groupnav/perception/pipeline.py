"""Scan → tracks, the whole perception chain at the scan rate."""

from __future__ import annotations

from groupnav.perception.detector import DetectorConfig, detect
from groupnav.perception.tracker import Tracker, TrackerConfig
from groupnav.perception.types import Detection, PriorMap, Scan, Track


class Perception:
    """Prior-map subtraction, clustering and tracking; it sees only scans and the prior map."""

    def __init__(
        self, prior_map: PriorMap, detector: DetectorConfig | None = None, tracker: TrackerConfig | None = None
    ) -> None:
        self.prior_map = prior_map
        self.detector = detector or DetectorConfig()
        self.tracker = Tracker(tracker)
        self.last_detections: list[Detection] = []

    def step(self, scan: Scan) -> list[Track]:
        """Detections of ``scan`` (kept in ``last_detections``) fed to the tracker; the confirmed tracks."""
        self.last_detections = detect(scan, self.prior_map, self.detector)
        return self.tracker.update(self.last_detections, scan.stamp, scan)
