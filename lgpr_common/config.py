"""Frozen-dataclass configs from and to plain data (JSON, CLI).

:func:`config_from_dict` builds a config from a mapping and rejects unknown keys
by name, recursing into nested config fields (lists become tuples: configs are
frozen and hashable); :func:`config_to_dict` is its inverse. Configs get both
as methods from :class:`FromDictMixin`.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

from lgpr_common.checks import suggestion
from lgpr_common.errors import ConfigError, ConfigTypeError

T = TypeVar("T")


def config_from_dict(cls: type[T], data: Mapping[str, Any], base: T | None = None) -> T:
    """Build the dataclass ``cls`` from ``data``, rejecting unknown keys.

    Keys that ``data`` leaves out keep ``base``'s values (``None``: the
    defaults). A nested mapping updates the sub-config it replaces, ``base``'s
    or the field's default, so a parent's own defaults for a sub-config (the
    hybrid's filter, an env's world) survive a partial dict.

    Raises
    ------
    ConfigTypeError
        If ``data`` is not a mapping (also a ``TypeError``).
    ConfigError
        If ``data`` has a key that ``cls`` does not define (also a ``ValueError``).

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class C:
    ...     a: int = 1
    >>> config_from_dict(C, {"a": 2})
    C(a=2)
    >>> config_from_dict(C, {"b": 2})
    Traceback (most recent call last):
    ...
    lgpr_common.errors.ConfigError: unknown key 'b' for C; allowed keys: a
    """
    kwargs = _converted(cls, data, base)
    return cls(**kwargs) if base is None else dataclasses.replace(base, **kwargs)  # type: ignore[type-var]


def _converted(cls: type, data: Mapping[str, Any], base: Any) -> dict[str, Any]:
    """Constructor arguments for ``cls`` from ``data`` (see :func:`config_from_dict`)."""
    if not isinstance(data, Mapping):
        raise ConfigTypeError(f"{cls.__name__} needs a mapping, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(
            f"unknown key {unknown[0]!r} for {cls.__name__}{suggestion(unknown[0], fields)}; "
            f"allowed keys: {', '.join(sorted(fields))}"
        )
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, value in data.items():
        current = getattr(base, name) if base is not None else _field_default(fields[name])
        if isinstance(value, Mapping) and _is_config(current):
            kwargs[name] = config_from_dict(type(current), value, base=current)
        else:
            kwargs[name] = _convert(hints.get(name), value)
    return kwargs


def _field_default(field: dataclasses.Field) -> Any:
    """The field's default value (``None`` without one)."""
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return None


def _is_config(value: Any) -> bool:
    return dataclasses.is_dataclass(value) and not isinstance(value, type)


def config_to_dict(config: Any) -> dict[str, Any]:
    """Plain JSON-ready data for a (possibly nested) config dataclass (infinity as ``"inf"``)."""

    def plain(value: Any) -> Any:
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
        if isinstance(value, Mapping):
            return {k: plain(v) for k, v in value.items()}
        if isinstance(value, tuple | list):
            return [plain(v) for v in value]
        if isinstance(value, float) and math.isinf(value):
            return "inf" if value > 0 else "-inf"  # JSON has no infinity
        return value

    return plain(config)


class FromDictMixin:
    """``from_dict`` / ``to_dict`` for a frozen config dataclass.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Demo(FromDictMixin):
    ...     sigma: float = 1.0
    >>> Demo.from_dict({"sigma": 2.0})
    Demo(sigma=2.0)
    >>> Demo.from_dict({"sigmaa": 2.0})
    Traceback (most recent call last):
    ...
    lgpr_common.errors.ConfigError: unknown key 'sigmaa' for Demo (did you mean 'sigma'?); ...
    """

    @classmethod
    def from_dict(cls: type[T], data: Mapping[str, Any]) -> T:
        """Build from plain data (JSON, CLI), rejecting unknown keys by name."""
        return config_from_dict(cls, data)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready data (the inverse of :meth:`from_dict`)."""
        return config_to_dict(self)


def _convert(hint: Any, value: Any) -> Any:
    if value in ("inf", "-inf") and float in _hint_options(hint):
        return float(value)
    for candidate in _hint_options(hint):
        if dataclasses.is_dataclass(candidate) and isinstance(value, Mapping):
            return config_from_dict(candidate, value)
        origin = typing.get_origin(candidate)
        if origin is tuple and isinstance(value, list):
            args = typing.get_args(candidate)
            inner = args[0] if args else None
            return tuple(_convert(inner, v) for v in value)
    if isinstance(value, list):
        return tuple(value)
    return value


def _hint_options(hint: Any) -> tuple[Any, ...]:
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        return typing.get_args(hint)
    return (hint,)
