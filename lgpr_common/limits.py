"""Size and work caps: refuse a job before allocating it, with the estimate in the message.

Every place that allocates in proportion to user input (polyline points, drive
steps, sweeps, scan bytes, scatterers, particles, grid bins) estimates the size
first and calls :func:`check_bytes` or :func:`check_count`. Beyond the cap it
raises :class:`SizeLimitError` (a :class:`~lgpr_common.errors.ConfigError`, so
also a ``ValueError``) naming the input, the estimate and the cap, instead of
hanging or dying in the allocator.

Caps (defaults; documented in README "Limits")
-----------------------------------------------
``max_bytes`` = 8 GiB
    One array or one run (in RAM or on disk), estimated before it exists.
``max_items`` = 2e8
    Elements of any one working array whose size follows from a config value
    (route polyline points, sweep triggers, scatterers of a tile, particles,
    grid bins, lanes x tiles).
``max_steps`` = 2e6
    Steps of a time-stepped loop (the drive simulation).

Users with big machines raise them with environment variables
``LGPR_MAX_BYTES``, ``LGPR_MAX_ITEMS``, ``LGPR_MAX_STEPS`` (read at each check),
or in code with :func:`override`.

Examples
--------
>>> check_count("route polyline points", 1e6, hint="raise resolution")
>>> check_count("route polyline points", 1e13, hint="raise resolution")
Traceback (most recent call last):
...
lgpr_common.limits.SizeLimitError: route polyline points: about 1e+13 needed, cap max_items = ...
>>> with override(max_items=1e14):
...     check_count("route polyline points", 1e13)
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Callable, Iterator

from lgpr_common.errors import ConfigError

DEFAULTS: dict[str, float] = {"max_bytes": 8.0 * 2**30, "max_items": 2e8, "max_steps": 2e6}
_ENV = {"max_bytes": "LGPR_MAX_BYTES", "max_items": "LGPR_MAX_ITEMS", "max_steps": "LGPR_MAX_STEPS"}
_overrides: dict[str, float] = {}


class SizeLimitError(ConfigError):
    """A job's estimated size or work exceeds a cap of :mod:`lgpr_common.limits`."""


def cap(name: str) -> float:
    """The current value of cap ``name`` (override, then environment, then default)."""
    if name in _overrides:
        return _overrides[name]
    text = os.environ.get(_ENV[name])
    if text is None:
        return DEFAULTS[name]
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not value > 0:
        raise ConfigError(f"environment variable {_ENV[name]} must be a number > 0, got {text!r}")
    return value


@contextlib.contextmanager
def override(**caps: float) -> Iterator[None]:
    """Temporarily set caps (``max_bytes=``, ``max_items=``, ``max_steps=``)."""
    unknown = sorted(set(caps) - set(DEFAULTS))
    if unknown:
        raise ConfigError(f"unknown cap {unknown[0]!r}; caps are {', '.join(sorted(DEFAULTS))}")
    saved = dict(_overrides)
    _overrides.update({k: float(v) for k, v in caps.items()})
    try:
        yield
    finally:
        _overrides.clear()
        _overrides.update(saved)


def _check(kind: str, what: str, estimate: float, hint: str, fmt: Callable[[float], str]) -> None:
    limit = cap(kind)
    if not math.isfinite(estimate) or estimate > limit:
        tip = f"{hint}; " if hint else ""
        raise SizeLimitError(
            f"{what}: about {fmt(estimate)} needed, cap {kind} = {fmt(limit)} "
            f"({tip}set {_ENV[kind]} to allow more)"
        )


def check_count(what: str, estimate: float, *, hint: str = "") -> None:
    """Raise :class:`SizeLimitError` if ``estimate`` items exceed ``max_items``."""
    _check("max_items", what, float(estimate), hint, "{:.3g}".format)


def check_steps(what: str, estimate: float, *, hint: str = "") -> None:
    """Raise :class:`SizeLimitError` if ``estimate`` loop steps exceed ``max_steps``."""
    _check("max_steps", what, float(estimate), hint, "{:.3g}".format)


def check_bytes(what: str, estimate: float, *, hint: str = "") -> None:
    """Raise :class:`SizeLimitError` if ``estimate`` bytes exceed ``max_bytes``."""
    _check("max_bytes", what, float(estimate), hint, _gib)


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB" if math.isfinite(n) else "unbounded"
