"""Argument types shared by the subcommands."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import TypeVar

from groupnav.errors import range_problem

T = TypeVar("T")


def checked_type(parse: Callable[[str], T], valid: Callable[[T], bool], expected: str) -> Callable[[str], T]:
    """An argparse ``type``: ``parse`` the text and keep it only if ``valid``, else a usage error
    "expected <expected>, got '<text>'"."""

    def convert(text: str) -> T:
        try:
            value = parse(text)
        except ValueError:
            value = None
        if value is None or not valid(value):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        return value

    return convert


# The type of every --seed: numpy's generators take integers >= 0 only.
seed_arg = checked_type(int, lambda v: v >= 0, "an integer >= 0")


def number_arg(low: float | None = None, high: float | None = None, low_open: bool = False) -> Callable[[str], float]:
    """An argparse ``type`` for a float flag: a finite number in [low, high] (``low_open``:
    (low, high]), by the test configs use (``errors.range_problem``); NaN and infinities never pass."""
    bounds = ([] if low is None else [f"{'>' if low_open else '>='} {low:g}"]) + (
        [] if high is None else [f"<= {high:g}"]
    )
    return checked_type(
        float,
        lambda v: not range_problem(v, low, high, low_open),
        " ".join(["a finite number", " and ".join(bounds)]).strip(),
    )
