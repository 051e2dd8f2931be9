"""Small synthetic group-labelled sequences in the obsmat/groups.txt layout."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from groupnav.groups.data import SEQUENCES


def write_sequence(folder: Path, seed: int, n_frames: int = 40) -> None:
    """Three pairs walking side by side, two loners crossing them, one standing person."""
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    t = np.arange(n_frames) * 0.4
    walkers = []
    for k in range(3):
        start, heading, speed = rng.uniform(-3, 3, 2) + [0, 4 * k], rng.uniform(-0.3, 0.3), rng.uniform(1.0, 1.4)
        v = speed * np.array([np.cos(heading), np.sin(heading)])
        side = np.array([-v[1], v[0]]) / speed * 0.7
        walkers += [(start, v), (start + side, v)]
    walkers += [(np.array([8.0, -6.0]), np.array([-0.2, 1.2])), (np.array([-8.0, 12.0]), np.array([0.3, -1.1]))]
    walkers += [(np.array([0.0, 20.0]), np.array([0.0, 0.0]))]
    for pid, (start, v) in enumerate(walkers, start=1):
        pos = start + t[:, None] * v + rng.normal(0, 0.02, (n_frames, 2))
        vel = np.gradient(pos, 0.4, axis=0)
        for f in range(n_frames):
            rows.append(f"{1 + 10 * f} {pid} {pos[f, 0]:.4f} 0 {pos[f, 1]:.4f} {vel[f, 0]:.4f} 0 {vel[f, 1]:.4f}")
    (folder / "obsmat.txt").write_text("\n".join(rows) + "\n")
    (folder / "groups.txt").write_text("1 2\n\n3 4\n5 6\n")


@pytest.fixture
def synthetic_groups_dir(tmp_path: Path) -> Path:
    root = tmp_path / "groups"
    for k, name in enumerate(SEQUENCES):
        write_sequence(root / name, seed=k)
    return root
