"""Sensor faults injected into the simulated robot's scans, to test how the stack copes.

``lidar-dropout``: every beam reads NaN (a driver that lost its laser); ``lidar-zero``:
every beam reads 0 (a driver's error value); ``pose-nan``: the localisation gives NaN. A
fault holds over ``[start, end)`` seconds of simulated time; the scan is made as usual
first, so the simulator's random draws, and with them the crowd, stay those of the
fault-free episode.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from groupnav.errors import GroupnavError, check_ranges
from groupnav.perception.types import Scan

FAULT_KINDS = ("lidar-dropout", "lidar-zero", "pose-nan")


@dataclass(frozen=True)
class SensorFault:
    kind: str
    start: float  # s
    end: float  # s

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise GroupnavError(f"fault {self.kind!r}: expected one of {', '.join(FAULT_KINDS)}")
        check_ranges(self, "fault", non_negative=("start", "end"), finite=("start", "end"))
        if self.end <= self.start:
            raise GroupnavError(
                f"fault {self.kind}: its end ({self.end:g} s) must come after its start ({self.start:g} s)"
            )

    @classmethod
    def parse(cls, text: str) -> SensorFault:
        """``KIND:START:END`` (seconds), as ``--fault`` takes it."""
        kind, *times = text.split(":")
        try:
            start, end = (float(t) for t in times)
        except ValueError:
            raise GroupnavError(
                f"--fault {text}: expected KIND:START:END with START and END in seconds, "
                f"KIND one of {', '.join(FAULT_KINDS)}"
            ) from None
        return cls(kind, start, end)


def apply_faults(scan: Scan, faults: tuple[SensorFault, ...]) -> Scan:
    """``scan`` as the faults active at its stamp leave it."""
    for fault in faults:
        if fault.start <= scan.stamp < fault.end:
            if fault.kind == "lidar-dropout":
                scan = replace(scan, ranges=np.full_like(scan.ranges, np.nan))
            elif fault.kind == "lidar-zero":
                scan = replace(scan, ranges=np.zeros_like(scan.ranges))
            else:
                scan = replace(scan, pose=np.full(3, np.nan))
    return scan
