import pytest

from groupnav.errors import GroupnavError
from groupnav.overrides import coerce_value, parse_overrides


def test_overrides_take_the_field_types():
    known = {"a": int, "b": bool, "c": tuple, "d": float}
    assert parse_overrides(["a=3", "b=false", "c=1,2.5", "d=0.5"], known, "KEY=VALUE") == {
        "a": 3, "b": False, "c": (1.0, 2.5), "d": 0.5}


def test_bad_overrides_name_the_item_and_what_was_expected():
    with pytest.raises(GroupnavError, match=r"--set e=1: expected KEY=VALUE with KEY one of a \(Cfg\)"):
        parse_overrides(["e=1"], {"a": int}, "KEY=VALUE", "Cfg")
    with pytest.raises(GroupnavError, match="--set a: expected"):
        parse_overrides(["a"], {"a": int}, "KEY=VALUE")
    with pytest.raises(GroupnavError, match="--set a=x: expected an int"):
        coerce_value("a", "x", int)
    with pytest.raises(GroupnavError, match="--set b=maybe: expected a bool"):
        coerce_value("b", "maybe", bool)
