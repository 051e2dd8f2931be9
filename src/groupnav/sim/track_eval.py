"""Tracking evaluation against simulator ground truth: CLEAR MOT (MOTA, MOTP), ID switches, recall.

Protocol (per scan, pedestrians within ``radius`` of the robot's true position):

* a track matches a pedestrian if their centres are at most ``threshold``
  (0.5 m) apart; a pair matched in the previous frame stays matched while it is
  within the threshold, the rest are paired by the Hungarian method on distance;
* every pedestrian in range counts once per frame (occluded ones included): a
  miss if unmatched; an ID switch if matched to a different track than the one
  it last had; a track is a false positive if unmatched and itself within range;
  matches of pedestrians just outside the range are neither credited nor blamed;
* MOTA = 1 − (misses + false positives + switches) / pedestrian-frames, MOTP =
  mean centre distance of the matches (m), recall = matches / pedestrian-frames;
  track-seconds = pedestrian-frames × dt (time that pedestrians spend in range).

A respawned walker is a new pedestrian (new ground-truth id), so respawns do not
count as switches.

Detections are scored too: each one's distance to the nearest true centre (any
range), over all detections and over those flagged ``occluded`` (partly hidden).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from groupnav.perception.pipeline import Perception
from groupnav.perception.types import Track
from groupnav.sim.robot import drive_to_goal
from groupnav.sim.world import GroundTruth, World


@dataclass
class MotAccumulator:
    """Running CLEAR-MOT counts over the frames of one episode."""

    radius: float = 10.0
    threshold: float = 0.5
    gt_frames: int = 0
    matches: int = 0
    misses: int = 0
    false_positives: int = 0
    id_switches: int = 0
    dist_sum: float = 0.0
    track_seconds: float = 0.0

    def __post_init__(self) -> None:
        self._current: dict[int, int] = {}
        self._last: dict[int, int] = {}

    def add(self, gt: GroundTruth, tracks: list[Track], dt: float) -> None:
        robot = gt.robot_pose[:2]
        in_range = np.linalg.norm(gt.positions - robot, axis=1) <= self.radius
        hyp_ids = np.array([t.id for t in tracks], int)
        hyp_pos = np.array([t.position for t in tracks], float).reshape(-1, 2)
        hyp_in = np.linalg.norm(hyp_pos - robot, axis=1) <= self.radius
        d = np.linalg.norm(gt.positions[:, None] - hyp_pos[None], axis=-1)
        col_of = {int(h): k for k, h in enumerate(hyp_ids)}
        gt_ids = [int(g) for g in gt.ids]
        pairs: dict[int, int] = {}
        for i, g in enumerate(gt_ids):
            h = self._current.get(g)
            if h is not None and h in col_of and d[i, col_of[h]] <= self.threshold:
                pairs[i] = col_of[h]
        free_r = [i for i in range(len(gt_ids)) if i not in pairs]
        taken = set(pairs.values())
        free_c = [k for k in range(len(hyp_ids)) if k not in taken]
        if free_r and free_c:
            sub = d[np.ix_(free_r, free_c)]
            rows, cols = linear_sum_assignment(np.where(sub <= self.threshold, sub, 1e6))
            for r, c in zip(rows, cols):
                if sub[r, c] <= self.threshold:
                    pairs[free_r[r]] = free_c[c]
        self._current = {}
        matched_cols = set()
        for i, k in pairs.items():
            g, h = gt_ids[i], int(hyp_ids[k])
            self._current[g] = h
            matched_cols.add(k)
            if in_range[i]:
                self.matches += 1
                self.dist_sum += float(d[i, k])
                if g in self._last and self._last[g] != h:
                    self.id_switches += 1
            self._last[g] = h
        n_in = int(in_range.sum())
        self.gt_frames += n_in
        self.misses += n_in - sum(1 for i in pairs if in_range[i])
        self.false_positives += sum(1 for k in range(len(hyp_ids)) if hyp_in[k] and k not in matched_cols)
        self.track_seconds += n_in * dt

    def summary(self) -> dict:
        n = max(self.gt_frames, 1)
        return {
            "mota": 1.0 - (self.misses + self.false_positives + self.id_switches) / n,
            "motp": self.dist_sum / self.matches if self.matches else float("nan"),
            "id_switches": self.id_switches,
            "id_switches_per_100_track_s": 100.0 * self.id_switches / self.track_seconds
            if self.track_seconds
            else float("nan"),
            "recall": self.matches / n,
            "precision": self.matches / max(self.matches + self.false_positives, 1),
            "misses": self.misses,
            "false_positives": self.false_positives,
            "gt_frames": self.gt_frames,
            "track_seconds": self.track_seconds,
        }


def run_tracking_episode(
    world: World, perception: Perception, radius: float = 10.0, threshold: float = 0.5, stop_at_goal: bool = True
) -> dict:
    """Drives the robot straight to its goal, tracking from scans; scores the tracks each scan.

    Runs until the scenario's duration, or until the robot reaches its goal when
    ``stop_at_goal``. Perception is fed only the scans; ground truth goes only
    to the accumulator.
    """
    acc = MotAccumulator(radius=radius, threshold=threshold)
    steps = 0
    errors, occluded = [], []
    while not world.done and not (stop_at_goal and world.robot_at_goal()):
        world.step(drive_to_goal(world.robot.pose, world.robot_goal, world.robot.limits))
        tracks = perception.step(world.scan())
        truth = world.ground_truth()
        acc.add(truth, tracks, world.dt)
        if perception.last_detections and len(truth.positions):
            z = np.array([d.position for d in perception.last_detections])
            errors.append(np.linalg.norm(z[:, None] - truth.positions[None], axis=-1).min(axis=1))
            occluded.append([d.occluded for d in perception.last_detections])
        steps += 1
    out = acc.summary()
    error = np.concatenate(errors) if errors else np.zeros(0)
    hidden = np.concatenate(occluded).astype(bool) if occluded else np.zeros(0, bool)
    for name, rows in (("detection", error), ("occluded_detection", error[hidden])):
        out[f"{name}s"] = len(rows)
        for q in (50, 90):
            out[f"{name}_error_p{q}"] = float(np.percentile(rows, q)) if len(rows) else float("nan")
    out["steps"] = steps
    out["duration_s"] = world.t
    out["robot_reached_goal"] = world.robot_at_goal()
    return out
