"""Argument types shared by the subcommands."""

from __future__ import annotations

import argparse
from typing import Callable, TypeVar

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
