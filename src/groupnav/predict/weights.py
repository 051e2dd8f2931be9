"""Where the shipped checkpoints lie: ``weights/MODEL_SPLIT_OBS_PRED.pt`` in the package."""

from __future__ import annotations

from pathlib import Path

WEIGHTS_DIR = Path(__file__).parent / "weights"


def shipped_weights(model: str, split: str, obs_len: int = 8, pred_len: int = 8) -> Path:
    """Where the shipped checkpoint of ``model`` for ``split`` lies (it may not exist: the
    baselines have none)."""
    return WEIGHTS_DIR / f"{model}_{split}_{obs_len}_{pred_len}.pt"
