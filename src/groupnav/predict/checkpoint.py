"""Checkpoints: plain dicts of tensors, numbers, strings and lists.

They load with ``torch.load(weights_only=True)`` (no code runs on load) and are
written atomically (temporary file, then rename), so an interrupted write never
leaves a half checkpoint behind.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import torch

from groupnav.errors import GroupnavError

FORMAT = "groupnav-checkpoint"
VERSION = 1


def save_checkpoint(state: dict, path: str | os.PathLike) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        torch.save({"format": FORMAT, "version": VERSION, **state}, tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes it private; a checkpoint is meant to be shared
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def load_checkpoint(path: str | os.PathLike, model_type: str | None = None, protocol: dict | None = None) -> dict:
    """Load and check a checkpoint: its model type and data protocol must match."""
    path = Path(path)
    if not path.is_file():
        raise GroupnavError(f"checkpoint {path} does not exist")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # a truncated or foreign file: say which, not a pickle traceback
        # torch's text goes on to suggest weights_only=False, which a checkpoint of ours never needs
        text = str(exc).partition("WeightsUnpickler error:")[2].strip() or str(exc).strip()
        reason = text.splitlines()[0] if text else type(exc).__name__
        raise GroupnavError(
            f"checkpoint {path} cannot be read as a groupnav checkpoint ({reason}); "
            "`groupnav predict train` writes them"
        ) from None
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise GroupnavError(f"{path} is not a groupnav checkpoint (no '{FORMAT}' format field)")
    if model_type is not None and state.get("model_type") != model_type:
        raise GroupnavError(f"checkpoint {path} holds a {state.get('model_type')!r} model, not {model_type!r}")
    if protocol is not None:
        theirs = state.get("data_protocol", {})
        wrong = {k: (theirs.get(k), v) for k, v in protocol.items() if theirs.get(k) != v}
        if wrong:
            detail = ", ".join(f"{k}={a!r} (expected {b!r})" for k, (a, b) in wrong.items())
            raise GroupnavError(f"checkpoint {path} was trained with another data protocol: {detail}")
    return state
