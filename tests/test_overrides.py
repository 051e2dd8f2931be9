from dataclasses import dataclass, field

import pytest

from groupnav.errors import GroupnavError
from groupnav.overrides import coerce_value, parse_overrides, settable_fields


@dataclass(frozen=True)
class _Inner:
    x: float = 1.0


@dataclass
class _Config:
    rate: float = 2.5
    count: int = 3
    on: bool = True
    name: str = "a"
    scales: tuple = (1.0, 0.5)
    inner: _Inner = field(default_factory=_Inner)
    nested: _Inner = _Inner()


def test_overrides_take_the_field_types():
    known = {"a": int, "b": bool, "c": tuple, "d": float}
    assert parse_overrides(["a=3", "b=false", "c=1,2.5", "d=0.5"], known, "KEY=VALUE") == {
        "a": 3,
        "b": False,
        "c": (1.0, 2.5),
        "d": 0.5,
    }


def test_bad_overrides_name_the_item_and_what_was_expected():
    with pytest.raises(GroupnavError, match=r"--set e=1: expected KEY=VALUE with KEY one of a \(Cfg\)"):
        parse_overrides(["e=1"], {"a": int}, "KEY=VALUE", "Cfg")
    with pytest.raises(GroupnavError, match="--set a: expected"):
        parse_overrides(["a"], {"a": int}, "KEY=VALUE")
    with pytest.raises(GroupnavError, match="--set a=x: expected an int"):
        coerce_value("a", "x", int)
    with pytest.raises(GroupnavError, match="--set b=maybe: expected a bool"):
        coerce_value("b", "maybe", bool)


def test_settable_fields_are_the_scalar_and_tuple_ones_with_their_types():
    assert settable_fields(_Config, "cfg.") == {
        "cfg.rate": float,
        "cfg.count": int,
        "cfg.on": bool,
        "cfg.name": str,
        "cfg.scales": tuple,
    }


@pytest.mark.parametrize(
    "raw, kind", [("nan", float), ("inf", float), ("-inf", float), ("1,nan", tuple), ("inf,1", tuple)]
)
def test_non_finite_numbers_are_refused(raw, kind):
    with pytest.raises(GroupnavError, match=rf"--set k={raw}: expected .* \(not nan or inf\)"):
        coerce_value("k", raw, kind)
    assert coerce_value("k", "1e300", float) == 1e300
