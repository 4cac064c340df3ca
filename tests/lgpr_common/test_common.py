"""The shared config base: checks, the from-dict mixin, the registry, the error types."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from lgpr_common import (
    ConfigError,
    ConfigTypeError,
    FromDictMixin,
    LGPRError,
    Registry,
    UnknownNameError,
    check_choice,
    check_finite,
    check_int,
    check_positive,
    check_range,
    config_from_dict,
)


@pytest.mark.parametrize("bad", [True, 2.0, 2.5, "2", None])
def test_check_int_rejects_non_ints(bad: object) -> None:
    with pytest.raises(ConfigTypeError, match="count must be an int"):
        check_int("count", bad)


def test_check_int_accepts_numpy_ints_and_checks_bounds() -> None:
    check_int("count", np.int64(3), lo=0, hi=3)
    with pytest.raises(ConfigError, match=r"count \[scans\] must be an int >= 1, got 0"):
        check_int("count", 0, lo=1, unit="scans")
    with pytest.raises(ConfigError, match="<= 3"):
        check_int("count", 4, hi=3)


def test_number_checks_name_field_and_unit() -> None:
    with pytest.raises(ConfigError, match=r"speed \[m/s\] must be finite and > 0"):
        check_positive("speed", float("nan"), unit="m/s")
    check_positive("gap", 0.0, allow_zero=True)
    with pytest.raises(ConfigError, match=r"offset \[m\] must lie in \[-1, 1\], got 2"):
        check_range("offset", 2, -1, 1, unit="m")
    with pytest.raises(ConfigError, match="finite"):
        check_finite("x", float("inf"))
    with pytest.raises(ConfigTypeError, match="must be a number"):
        check_positive("speed", True)


def test_check_choice_suggests() -> None:
    check_choice("weather", "sunny", ("sunny", "rainy"))
    with pytest.raises(UnknownNameError, match="did you mean 'rainy'"):
        check_choice("weather", "rainyy", ("sunny", "rainy"))


def test_error_hierarchy_keeps_builtin_catches() -> None:
    assert issubclass(ConfigError, LGPRError) and issubclass(ConfigError, ValueError)
    assert issubclass(ConfigTypeError, TypeError)
    assert issubclass(UnknownNameError, KeyError) and issubclass(UnknownNameError, ValueError)
    assert str(UnknownNameError("plain text")) == "plain text"


def test_registry_one_error_type() -> None:
    reg: Registry[int] = Registry("thing")
    reg.add("alpha", 1)
    assert reg.get("alpha") == 1 and "alpha" in reg and reg.names() == ["alpha"]
    with pytest.raises(UnknownNameError, match="did you mean 'alpha'"):
        reg.get("alpah")
    with pytest.raises(ConfigError, match="already registered"):
        reg.add("alpha", 2)


@dataclass(frozen=True)
class _Inner(FromDictMixin):
    a: int = 1


@dataclass(frozen=True)
class _Outer(FromDictMixin):
    inner: _Inner = _Inner()
    values: tuple[float, ...] = (1.0,)
    limit: float = 1.0


def test_from_dict_recurses_and_round_trips() -> None:
    cfg = _Outer.from_dict({"inner": {"a": 3}, "values": [1.0, 2.0], "limit": "inf"})
    assert cfg == _Outer(_Inner(3), (1.0, 2.0), float("inf"))
    assert _Outer.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ConfigError, match="unknown key 'b' for _Inner"):
        _Outer.from_dict({"inner": {"b": 1}})
    with pytest.raises(ConfigTypeError, match="needs a mapping"):
        _Outer.from_dict([1])  # type: ignore[arg-type]


@dataclass(frozen=True)
class _Pair(FromDictMixin):
    a: int = 1
    b: int = 2


@dataclass(frozen=True)
class _Parent(FromDictMixin):
    """A parent whose sub-configs have their own defaults, unlike their classes'."""

    pair: _Pair = field(default_factory=lambda: _Pair(a=10, b=20))
    outer: _Outer = _Outer(inner=_Inner(5), limit=2.0)


def test_a_partial_nested_dict_updates_the_parents_default_not_the_class_default() -> None:
    cfg = _Parent.from_dict({"pair": {"b": 3}, "outer": {"inner": {}, "limit": 4.0}})
    assert cfg.pair == _Pair(a=10, b=3)  # a from the parent's default, not _Pair's 1
    assert cfg.outer == _Outer(inner=_Inner(5), limit=4.0)  # two levels down, too
    assert _Parent.from_dict({}) == _Parent()
    assert _Parent.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ConfigError, match="unknown key 'c' for _Pair"):
        _Parent.from_dict({"pair": {"c": 1}})
    with pytest.raises(ConfigError, match="unknown key 'x' for _Inner"):
        _Parent.from_dict({"outer": {"inner": {"x": 1}}})


def test_from_dict_onto_a_base_keeps_what_the_dict_leaves_out() -> None:
    base = _Parent(pair=_Pair(a=1, b=99))
    cfg = config_from_dict(_Parent, {"pair": {"a": 7}}, base=base)
    assert cfg == _Parent(pair=_Pair(a=7, b=99), outer=base.outer)
    assert config_from_dict(_Parent, {}, base=base) == base
