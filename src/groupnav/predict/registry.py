"""Predictor names on the command line and how to build each one.

Neural models register here too, with a factory that loads a checkpoint (the
shipped one when ``checkpoint`` is None).
"""

from __future__ import annotations

from typing import Callable

from groupnav.errors import GroupnavError
from groupnav.predict.base import Predictor
from groupnav.predict.baselines import ConstantVelocityPredictor, LinearPredictor, NoisyHeadingCVPredictor

# factory(split, checkpoint) -> Predictor; baselines ignore both.
Factory = Callable[[str | None, str | None], Predictor]

MODELS: dict[str, Factory] = {
    "linear": lambda split, checkpoint: LinearPredictor(),
    "cv": lambda split, checkpoint: ConstantVelocityPredictor(),
    "cv-s": lambda split, checkpoint: NoisyHeadingCVPredictor(),
}


def build_predictor(name: str, split: str | None = None, checkpoint: str | None = None) -> Predictor:
    if name not in MODELS:
        raise GroupnavError(f"unknown model {name!r}; valid: {', '.join(MODELS)}")
    return MODELS[name](split, checkpoint)
