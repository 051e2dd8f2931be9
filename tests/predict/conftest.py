"""Fixtures of the predictor tests: a tiny synthetic ETH/UCY-layout data root."""

import numpy as np
import pytest


def scene_rows(rng, frames=120, peds=40, life=20, scale=1.0):
    """Straight walkers, each alive for ``life`` frames from a random start: many
    distinct headings and speeds, so a model has to learn the rule, not the lines."""
    rows = []
    for p in range(peds):
        first = rng.integers(0, frames - life)
        start = rng.uniform(-5, 5, 2)
        heading = rng.uniform(0, 2 * np.pi)
        speed = rng.uniform(0.2, 0.6)
        for f in range(life):
            x, y = scale * (start + f * speed * np.array([np.cos(heading), np.sin(heading)]))
            rows.append(f"{(first + f) * 10}\t{p}\t{x:.4f}\t{y:.4f}\n")
    return "".join(rows)


@pytest.fixture
def tiny_root(tmp_path):
    rng = np.random.default_rng(0)
    root = tmp_path / "data"
    for folder, name in (
        ("all_data", "biwi_eth.txt"),
        ("all_data", "other.txt"),
        ("train", "other_train.txt"),
        ("val", "other_val.txt"),
        ("train", "biwi_eth_train.txt"),
        ("val", "biwi_eth_val.txt"),
    ):
        (root / "eth_ucy" / folder).mkdir(parents=True, exist_ok=True)
        (root / "eth_ucy" / folder / name).write_text(scene_rows(rng))
    return root


@pytest.fixture(name="scene_rows")
def scene_rows_fixture():
    return scene_rows
