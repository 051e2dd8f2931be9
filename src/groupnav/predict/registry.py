"""Predictor names on the command line and how to build each one.

Neural models register here too, with a factory that loads a checkpoint (the
shipped one for the split when ``checkpoint`` is None).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from groupnav.errors import GroupnavError
from groupnav.predict.base import Predictor
from groupnav.predict.baselines import ConstantVelocityPredictor, LinearPredictor, NoisyHeadingCVPredictor
from groupnav.predict.weights import checkpoint_or_shipped


@dataclass(frozen=True)
class ModelSpec:
    factory: Callable[[str | None, str | None], Predictor]  # (split, checkpoint) -> Predictor
    uses_goals: bool = False
    description: str = ""
    neural: bool = False  # loads weights trained for one split and one obs → pred protocol


def _neural(model: str) -> Callable[[str | None, str | None], Predictor]:
    def factory(split: str | None, checkpoint: str | None) -> Predictor:
        from groupnav.predict.neural import load_predictor  # torch only when a neural model is used

        return load_predictor(model, split, checkpoint)

    return factory


def _intent(model: str, train: str = "group-intent") -> Callable[[str | None, str | None], Predictor]:
    """The factory of a group-intent model: its shipped weights for the split, or a checkpoint."""

    def factory(split: str | None, checkpoint: str | None) -> Predictor:
        from groupnav.predict.intent_training import load_intent  # torch only when a neural model is used

        return load_intent(checkpoint_or_shipped(model, split, checkpoint, train), split, model)

    return factory


MODELS: dict[str, ModelSpec] = {
    "linear": ModelSpec(
        lambda split, ckpt: LinearPredictor(), description="least-squares line through the observation"
    ),
    "cv": ModelSpec(lambda split, ckpt: ConstantVelocityPredictor(), description="constant velocity, deterministic"),
    "cv-s": ModelSpec(
        lambda split, ckpt: NoisyHeadingCVPredictor(), description="constant velocity, heading noise 25°"
    ),
    "sgan": ModelSpec(_neural("sgan"), neural=True, description="Social GAN 20V (no pooling)"),
    "sgan-p": ModelSpec(
        _neural("sgan-p"), neural=True, description="Social GAN 20VP (pool_net at the end of observation)"
    ),
    "navigan": ModelSpec(
        _neural("navigan"), uses_goals=True, neural=True, description="Navi-GAN: intention + social force"
    ),
    "group-navigan": ModelSpec(
        _neural("group-navigan"), uses_goals=True, neural=True, description="Group-Navi GAN: group pooling"
    ),
    "group-intent": ModelSpec(
        _intent("group-intent"),
        neural=True,
        description="ours: a mixture of intentions from the observed scene, group attention",
    ),
    "group-intent-goal": ModelSpec(
        _intent("group-intent-goal", "group-intent --set model.goal_input=true"),
        uses_goals=True,
        neural=True,
        description="ours: group-intent that also takes the goals it is given (the robot's), NaN elsewhere",
    ),
}


def model_spec(name: str) -> ModelSpec:
    if name not in MODELS:
        raise GroupnavError(f"unknown model {name!r}; valid: {', '.join(MODELS)}")
    return MODELS[name]


def build_predictor(name: str, split: str | None = None, checkpoint: str | None = None) -> Predictor:
    return model_spec(name).factory(split, checkpoint)
