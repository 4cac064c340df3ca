"""The particle filter's model of its map, computed once per map and shared.

Everything the filter derives from the map alone is deterministic in the map
scans, the descriptor, the mode and the projection: the standardised map
descriptors, their mean, the PCA projection (:func:`project_map`) and the
along-track correlation length. Building them is most of a filter's set-up
(the projection's eigen-decomposition, the correlation's 64 lagged products),
and a benchmark or an env builds many filters on one map: the 1D and 2D
filters and the hybrid on every query of a protocol. :func:`memoised`
keeps the last few models by the map's content, so those filters share one
(read-only) copy and compute exactly what each would have computed alone.
"""

from __future__ import annotations

import collections
import dataclasses
import hashlib
from collections.abc import Callable, Hashable
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from localizers.sequence.similarity import standardise

from .likelihood import correlation_length_m
from .measurement import Projection, project_map

T = TypeVar("T")

#: Models kept per process (a benchmark process has one map's 1D and 2D models at a time).
MAX_MODELS = 6


@dataclasses.dataclass(frozen=True, eq=False)
class MapModel:
    """What a particle filter derives from its map alone (arrays read-only).

    Attributes
    ----------
    descriptors : NDArray[np.float32]
        Centred (by ``mean``), standardised map descriptors ``(n_map, D)`` (1D)
        or ``(n_map, C, d1)`` (2D).
    mean : NDArray[np.float32]
        Mean raw map descriptor (the query's running mean starts there).
    projection : Projection
        :func:`~localizers.particle_filter.measurement.project_map` of ``descriptors``.
    correlation_length_m : float
        :func:`~localizers.particle_filter.likelihood.correlation_length_m` of the map
        (NaN when the filter's config fixes it and it was not computed).
    """

    descriptors: NDArray[np.float32]
    mean: NDArray[np.float32]
    projection: Projection
    correlation_length_m: float


def build_map_model(
    raw: NDArray[np.float32], projection_dim: int, spacing_m: float, *, correlation: bool
) -> MapModel:
    """The model of raw map descriptors ``raw`` (``correlation``: also its correlation length)."""
    mean = raw.mean(axis=0, dtype=np.float64).astype(np.float32)
    desc = standardise(raw - mean)
    projection = project_map(desc, projection_dim)
    flat = desc.reshape(len(desc), -1)
    length = correlation_length_m(flat, spacing_m) if correlation else float("nan")
    for a in (desc, mean, projection.flat, projection.basis):
        if a is not None:
            a.flags.writeable = False
    return MapModel(desc, mean, projection, length)


_MODELS: collections.OrderedDict[Hashable, object] = collections.OrderedDict()


def content_key(map_scans: NDArray, *parts: Hashable) -> Hashable:
    """A key naming the map scans by their bytes (BLAKE2b), shape and dtype, plus ``parts``."""
    scans = np.ascontiguousarray(map_scans)
    digest = hashlib.blake2b(memoryview(scans).cast("B"), digest_size=20).hexdigest()
    return (digest, scans.shape, scans.dtype.str, *parts)


def memoised(key: Hashable | None, build: Callable[[], T]) -> T:
    """The memoised value under ``key`` (``build()`` it when absent; ``None``: never kept).

    Keeps the :data:`MAX_MODELS` most recently used (map models, and projections
    of them to other dimensions).
    """
    if key is None:
        return build()
    if key in _MODELS:
        _MODELS.move_to_end(key)
        return _MODELS[key]  # type: ignore[return-value]
    value = _MODELS[key] = build()
    while len(_MODELS) > MAX_MODELS:
        _MODELS.popitem(last=False)
    return value


def clear_map_models() -> None:
    """Forget every memoised value (frees their memory)."""
    _MODELS.clear()
