"""``--set KEY=VALUE`` overrides of dataclass config fields, shared by the CLIs."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import fields

from groupnav.errors import GroupnavError

SETTABLE = (bool, int, float, str, tuple)  # the kinds coerce_value reads


def settable_fields(config_class: type, prefix: str = "") -> dict[str, type]:
    """``{prefix + name: type}`` for the fields of a dataclass that ``--set`` can take: those
    with a default of a kind in ``SETTABLE`` (not nested configs or default factories)."""
    return {prefix + f.name: type(f.default) for f in fields(config_class) if type(f.default) in SETTABLE}


def coerce_value(name: str, raw: str, kind: type):
    """``raw`` (a ``--set name=raw`` value) as ``kind``, or a clear error naming the override."""
    try:
        if kind is bool:
            if raw.lower() not in ("true", "false", "1", "0"):
                raise ValueError
            return raw.lower() in ("true", "1")
        numbers: tuple[float, ...]
        if kind is tuple:
            value = numbers = tuple(float(x) for x in raw.split(","))
        else:
            value = kind(raw)
            numbers = (value,) if kind is float else ()
        if not all(math.isfinite(v) for v in numbers):
            raise ValueError  # float() reads nan and inf
        return value
    except ValueError:
        article = "an" if kind.__name__[0] in "aeiou" else "a"
        expected = "comma-separated numbers" if kind is tuple else f"{article} {kind.__name__}"
        expected += " (not nan or inf)" if kind in (float, tuple) else ""
        raise GroupnavError(f"--set {name}={raw}: expected {expected}") from None


def parse_overrides(items: Iterable[str], known: Mapping[str, type], form: str, owner: str = "") -> dict:
    """``{key: value}`` from ``KEY=VALUE`` items whose keys must be in ``known`` (key → type);
    ``form`` (e.g. ``"KEY=VALUE"``) and ``owner`` (the config class) word the error."""
    values = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or key not in known:
            suffix = f" ({owner})" if owner else ""
            raise GroupnavError(f"--set {item}: expected {form} with KEY one of {', '.join(known)}{suffix}")
        values[key] = coerce_value(key, raw, known[key])
    return values
