"""Similarity between query and map descriptors (METHOD.md eq. 3).

Normalised cross-correlation of descriptors ``q`` and ``m`` is

    S = sum((q - mean q)(m - mean m)) / sqrt(sum (q - mean q)^2 * sum (m - mean m)^2)

Here it is computed as :func:`standardise` (each row centred and scaled to unit
Euclidean norm) followed by one float32 matrix product, in blocks so that the
working memory stays under ``max_bytes``. A row with zero variance becomes the
zero vector, so its similarity with anything is 0, never NaN.

Conventions: descriptors are ``(n, D)``; ``S[i, j]`` compares query frame ``i``
with map frame ``j``; every similarity here is "higher is better".

Examples
--------
>>> import numpy as np
>>> q = np.array([[1.0, 2.0, 3.0], [5.0, 5.0, 5.0]])
>>> m = np.array([[2.0, 4.0, 6.0], [3.0, 2.0, 1.0]])
>>> ncc_matrix(q, m).round(6).tolist()
[[1.0, -1.0], [0.0, 0.0]]
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from lgpr_common import ConfigError, ConfigTypeError, Registry

#: Default cap on working memory of the blocked similarity products [bytes].
DEFAULT_MAX_BYTES = 256 * 2**20
L1_BLOCK_ROWS = 16
"""Query rows per block of :func:`l1_distance_matrix` (fewer rows: one broadcast block)."""
L1_BLOCK_BYTES = 2**20
"""Bytes of one block of broadcast L1 differences (1 MB: about one core's L2 cache)."""
L1_BLOCK_ELEMENTS = 16 * 4096
"""(query, map) pairs per block of :func:`l1_distance_matrix` (16 rows x 4,096 map
frames: fastest of the sizes tried on a 1 MB-L2, 8 MB-L3 EPYC with two such jobs at once)."""
_F32 = 4  # [bytes]


def _check_desc(name: str, desc: NDArray) -> NDArray[np.float32]:
    desc = np.asarray(desc)
    if desc.ndim != 2:
        raise ConfigError(f"{name} descriptors must be (n, D), got shape {desc.shape}")
    desc = desc.astype(np.float32, copy=False)
    if not np.all(np.isfinite(desc)):
        raise ConfigError(f"{name} descriptors contain NaN or Inf values")
    return desc


def _check_pair(query: NDArray, map_: NDArray) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    query, map_ = _check_desc("query", query), _check_desc("map", map_)
    if query.shape[1] != map_.shape[1]:
        raise ConfigError(
            f"query descriptors have length {query.shape[1]} but map descriptors have "
            f"{map_.shape[1]}"
        )
    return query, map_


def standardise(desc: NDArray, *, centre: bool = True) -> NDArray[np.float32]:
    """Rows centred (if ``centre``) and scaled to unit Euclidean norm, float32.

    Parameters
    ----------
    desc : NDArray, shape ``(n, D)`` or ``(D,)``
    centre : bool
        Subtract each row's mean first (NCC); ``False`` gives cosine.

    Returns
    -------
    NDArray[np.float32], same shape; all-zero rows where the norm is zero.
    """
    x = np.asarray(desc, dtype=np.float32)
    # one new array, scaled in place: two passes fewer than copy, centre, divide
    x = x - x.mean(axis=-1, keepdims=True) if centre else x.copy()
    norm = np.sqrt(np.einsum("...d,...d->...", x, x))[..., None]
    x *= np.divide(1.0, norm, out=np.zeros_like(norm), where=norm > 0)
    return x


def _blocked_product(
    query: NDArray[np.float32],
    map_: NDArray[np.float32],
    centre: bool,
    max_bytes: int,
    out: NDArray[np.float32] | None,
) -> NDArray[np.float32]:
    """``standardise(query) @ standardise(map).T`` in blocks under ``max_bytes``."""
    n_q, dim = query.shape
    n_map = len(map_)
    if out is None:
        out = np.empty((n_q, n_map), np.float32)
    elif out.shape != (n_q, n_map) or out.dtype != np.float32:
        raise ConfigError(
            f"out must be float32 of shape {(n_q, n_map)}, got {out.dtype} {out.shape}"
        )
    if n_q == 0 or n_map == 0:
        return out
    # map columns per block: the whole map if its standardised copy takes <= half the cap
    cols = min(n_map, max(1, max_bytes // (2 * _F32 * max(dim, 1))))
    # the product goes straight into `out` (not working memory): only the
    # standardised query block counts, so a 10k x 10k x 400 NCC is one GEMM
    rows = max(1, (max_bytes - _F32 * cols * dim) // (_F32 * max(dim, 1)))
    for c0 in range(0, n_map, cols):
        m_std = standardise(map_[c0 : c0 + cols], centre=centre)
        for r0 in range(0, n_q, rows):
            q_std = standardise(query[r0 : r0 + rows], centre=centre)
            np.matmul(q_std, m_std.T, out=out[r0 : r0 + rows, c0 : c0 + cols])
    return out


def ncc_matrix(
    query_desc: NDArray,
    map_desc: NDArray,
    *,
    max_bytes: int = DEFAULT_MAX_BYTES,
    out: NDArray[np.float32] | None = None,
) -> NDArray[np.float32]:
    """NCC between every query and every map descriptor (eq. 3).

    Parameters
    ----------
    query_desc : NDArray, shape ``(n_q, D)``
    map_desc : NDArray, shape ``(n_map, D)``
    max_bytes : int
        Cap on the working memory (standardised blocks and block products) [bytes].
        The result itself, ``4 n_q n_map`` bytes, is not counted: pass a
        ``numpy.memmap`` as ``out`` to keep it off RAM for very long runs.
    out : NDArray[np.float32] | None, shape ``(n_q, n_map)``
        Where to write the result.

    Returns
    -------
    NDArray[np.float32], shape ``(n_q, n_map)``, values in [-1, 1]; 0 where
    either descriptor has zero variance.

    Raises
    ------
    ValueError
        For non-2-D or non-finite input, different ``D``, or a bad ``out``.
    """
    query, map_ = _check_pair(query_desc, map_desc)
    return _blocked_product(query, map_, True, _check_max_bytes(max_bytes), out)


def cosine_matrix(
    query_desc: NDArray, map_desc: NDArray, *, max_bytes: int = DEFAULT_MAX_BYTES
) -> NDArray[np.float32]:
    """Cosine similarity ``(n_q, n_map)``: like :func:`ncc_matrix` without centring."""
    query, map_ = _check_pair(query_desc, map_desc)
    return _blocked_product(query, map_, False, _check_max_bytes(max_bytes), None)


def l1_distance_matrix(
    query_desc: NDArray, map_desc: NDArray, *, max_bytes: int = DEFAULT_MAX_BYTES
) -> NDArray[np.float32]:
    """Mean absolute difference ``(n_q, n_map)`` between descriptors (lower is closer).

    Bit for bit ``np.abs(q[:, None] - m[None]).mean(axis=2)`` in float32, which
    sums each ``D`` row pairwise (:func:`_pairwise_abs_sum`), but computed a
    block of (query, map) pairs at a time: the descriptors are transposed so
    that every step of that sum is one contiguous vector operation over the
    block, and the block's accumulators stay in the cache. A broadcast and
    ``mean`` walk each pair's ``D`` differences one scalar at a time and pass
    over them three times; this is 1.6-1.8x faster on a 12,000-frame map with
    ``D = 512`` (SeqSLAM's matrix, issue 24; a test compares with ``mean``).
    Working memory: the transposed map block and two float32 accumulators of
    ``8 x rows x cols`` (:data:`L1_BLOCK_ELEMENTS`), within ``max_bytes``.
    """
    query, map_ = _check_pair(query_desc, map_desc)
    max_bytes = _check_max_bytes(max_bytes)
    n_q, dim = query.shape
    n_map = len(map_)
    out = np.empty((n_q, n_map), np.float32)
    if n_q == 0 or n_map == 0 or dim == 0:
        out.fill(0.0)
        return out
    if n_q < L1_BLOCK_ROWS:  # a streaming row: transposing the map would cost more
        return _l1_broadcast(query, map_, max_bytes, out)
    rows = L1_BLOCK_ROWS
    budget = max(1, max_bytes // _F32)  # float32 elements
    per_col = 2 * _LANES * rows + dim  # two accumulators and the transposed map
    cols = min(n_map, max(1, L1_BLOCK_ELEMENTS // rows), max(1, budget // per_col))
    for c0 in range(0, n_map, cols):
        map_t = np.ascontiguousarray(map_[c0 : c0 + cols].T)  # (D, cols)
        lanes = np.empty((2, _LANES, rows, map_t.shape[1]), np.float32)
        for r0 in range(0, n_q, rows):
            query_t = np.ascontiguousarray(query[r0 : r0 + rows].T)  # (D, rows)
            acc, scratch = lanes[:, :, : query_t.shape[1]]
            total = _pairwise_abs_sum(query_t, map_t, 0, dim, acc, scratch)
            np.divide(total, np.float32(dim), out=out[r0 : r0 + rows, c0 : c0 + cols])
    return out


def _l1_broadcast(
    query: NDArray[np.float32], map_: NDArray[np.float32], max_bytes: int, out: NDArray[np.float32]
) -> NDArray[np.float32]:
    """:func:`l1_distance_matrix` for a few query rows: each block of ``(rows, cols, D)``
    differences in one cache-sized scratch buffer, averaged by ``mean`` (the same bits)."""
    n_q, dim = query.shape
    n_map = len(map_)
    cols = min(n_map, max(1, min(max_bytes, L1_BLOCK_BYTES) // (_F32 * dim * n_q)))
    scratch = np.empty(n_q * cols * dim, np.float32)
    for c0 in range(0, n_map, cols):
        m = map_[None, c0 : c0 + cols]
        diff = scratch[: n_q * m.shape[1] * dim].reshape(n_q, m.shape[1], dim)
        np.subtract(query[:, None, :], m, out=diff)
        np.abs(diff, out=diff)
        np.mean(diff, axis=2, out=out[:, c0 : c0 + cols])
    return out


_LANES = 8  # numpy's pairwise sum: eight interleaved accumulators per block
_PAIRWISE_BLOCK = 128  # and blocks of at most 128 terms (PW_BLOCKSIZE)


def _pairwise_abs_sum(
    query_t: NDArray[np.float32],
    map_t: NDArray[np.float32],
    lo: int,
    n: int,
    acc: NDArray[np.float32],
    scratch: NDArray[np.float32],
) -> NDArray[np.float32]:
    """``sum_d |q_d - m_d|`` over ``d`` in ``[lo, lo + n)`` for every pair ``(rows, cols)``,
    adding in the order of numpy's float32 ``pairwise_sum`` (numpy/_core/src/umath/
    loops_utils.h): fewer than 8 terms one by one; up to 128 in 8 interleaved partial
    sums (term ``i`` into sum ``i % 8``), combined as ``((s0+s1)+(s2+s3))+((s4+s5)+(s6+s7))``,
    then the remainder; longer runs split at half (rounded down to a multiple of 8)
    and the halves' sums added. ``acc`` and ``scratch``: ``(8, rows, cols)`` work arrays.
    """
    if n > _PAIRWISE_BLOCK:
        half = n // 2 - (n // 2) % _LANES
        first = _pairwise_abs_sum(query_t, map_t, lo, half, acc, scratch)
        return first + _pairwise_abs_sum(query_t, map_t, lo + half, n - half, acc, scratch)
    if n < _LANES:
        total = np.zeros(acc.shape[1:], np.float32)
        start = lo
    else:
        _abs_diff(query_t, map_t, lo, lo + _LANES, acc)
        start = lo + n - n % _LANES
        for i in range(lo + _LANES, start, _LANES):
            acc += _abs_diff(query_t, map_t, i, i + _LANES, scratch)
        total = ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]))
    for d in range(start, lo + n):
        total += _abs_diff(query_t, map_t, d, d + 1, scratch[:1])[0]
    return total


def _abs_diff(
    query_t: NDArray[np.float32], map_t: NDArray[np.float32], d0: int, d1: int, out: NDArray
) -> NDArray[np.float32]:
    """``|q_d - m_d|`` of terms ``d0 <= d < d1`` for every pair, into ``out``
    ``(d1 - d0, rows, cols)``."""
    np.subtract(query_t[d0:d1, :, None], map_t[d0:d1, None, :], out=out)
    return np.abs(out, out=out)


def l1_matrix(
    query_desc: NDArray, map_desc: NDArray, *, max_bytes: int = DEFAULT_MAX_BYTES
) -> NDArray[np.float32]:
    """L1 similarity ``(n_q, n_map)``: minus the mean absolute difference (higher is better)."""
    return -l1_distance_matrix(query_desc, map_desc, max_bytes=max_bytes)


SIMILARITY_METRICS: Registry[Callable[..., NDArray[np.float32]]] = Registry("similarity metric")
"""Similarity-matrix functions by name: ``f(query_desc, map_desc, *, max_bytes)``."""
SIMILARITY_METRICS.add("ncc", ncc_matrix)
SIMILARITY_METRICS.add("cosine", cosine_matrix)
SIMILARITY_METRICS.add("l1", l1_matrix)


def similarity_matrix(
    query_desc: NDArray,
    map_desc: NDArray,
    metric: str = "ncc",
    *,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> NDArray[np.float32]:
    """Similarity ``(n_q, n_map)`` by metric name: ``"ncc"``, ``"cosine"`` or ``"l1"``."""
    return get_metric(metric)(query_desc, map_desc, max_bytes=max_bytes)


def get_metric(metric: str) -> Callable[..., NDArray[np.float32]]:
    """The similarity-matrix function for a metric name; suggests the closest on a typo."""
    return SIMILARITY_METRICS.get(metric)


def ncc_against(
    desc: NDArray,
    map_standardised: NDArray[np.float32],
    indices: NDArray | None = None,
) -> NDArray[np.float32]:
    """NCC of one or a few query descriptors against chosen (or all) map frames.

    For a particle filter or a streaming localizer: the map is standardised once
    with :func:`standardise`, then each call costs one dot product per pair.

    Parameters
    ----------
    desc : NDArray, shape ``(D,)`` or ``(B, D)``
        Query descriptor(s), raw (standardised here).
    map_standardised : NDArray[np.float32], shape ``(n_map, D)``
        Output of ``standardise(map_desc)``.
    indices : NDArray | None
        Map frames to compare with: ``None`` for all; for ``(D,)`` input an
        integer array of any shape ``I``; for ``(B, D)`` input ``(P,)`` (the same
        frames for every row) or ``(B, P)`` (one set per row).

    Returns
    -------
    NDArray[np.float32]
        ``(n_map,)`` / ``I`` for one descriptor; ``(B, n_map)`` / ``(B, P)`` for a batch.

    Examples
    --------
    >>> m = standardise(np.array([[0.0, 1.0, 2.0], [2.0, 1.0, 0.0]]))
    >>> ncc_against(np.array([1.0, 2.0, 3.0]), m, np.array([1, 0, 1])).round(6).tolist()
    [-1.0, 1.0, -1.0]
    """
    desc = np.asarray(desc, dtype=np.float32)
    if desc.ndim not in (1, 2) or desc.shape[-1] != map_standardised.shape[1]:
        raise ConfigError(
            f"desc must be (D,) or (B, D) with D = {map_standardised.shape[1]}, got {desc.shape}"
        )
    if not np.all(np.isfinite(desc)):
        raise ConfigError("query descriptor contains NaN or Inf values")
    q = standardise(desc)
    if indices is None and q.ndim == 1:
        # einsum, not BLAS gemv: single-threaded and steady (a threaded gemv of
        # this size stalls when the cores are shared; see bench_localizers)
        return np.einsum("nd,d->n", map_standardised, q)
    if indices is None:
        return q @ map_standardised.T
    indices = np.asarray(indices)
    if not np.issubdtype(indices.dtype, np.integer):
        raise ConfigTypeError(f"indices must be integers, got dtype {indices.dtype}")
    n_map = len(map_standardised)
    if indices.size and (indices.min() < -n_map or indices.max() >= n_map):
        raise IndexError(
            f"indices must lie in [0, {n_map}), got [{indices.min()}, {indices.max()}]"
        )
    frames = map_standardised[indices]
    if q.ndim == 1:
        return frames @ q
    if indices.ndim == 1:
        return q @ frames.T
    if indices.shape[0] != q.shape[0]:
        raise ConfigError(f"indices {indices.shape} must be (P,) or ({q.shape[0]}, P)")
    return np.einsum("bpd,bd->bp", frames, q)


def _check_max_bytes(max_bytes: int) -> int:
    if not isinstance(max_bytes, int | np.integer) or max_bytes < 1024:
        raise ConfigError(f"max_bytes must be an int >= 1024, got {max_bytes!r}")
    return int(max_bytes)


def shifted_ncc_matrix(
    query_scans: NDArray,
    map_scans: NDArray,
    max_shift: int,
    *,
    per_channel: bool = False,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> NDArray[np.float32]:
    """NCC of scans maximised over time shifts of up to ``max_shift`` samples.

    Moisture slows the wave, so a wet query's returns arrive later than the
    dry map's. For each shift ``d`` in ``[-max_shift, max_shift]`` the query is
    cropped to samples ``[s + d, S - s + d)`` and the map to ``[s, S - s)``
    (``s = max_shift``), and the NCC of the crops is computed as one matrix
    product (:func:`ncc_matrix`); the result is the maximum over ``d``:
    ``2 s + 1`` GEMMs in all.

    Parameters
    ----------
    query_scans, map_scans : NDArray, shapes ``(n_q, C, S)`` and ``(n_map, C, S)``
    max_shift : int
        Largest shift [samples], >= 0 (0 gives the plain NCC of the scans).
    per_channel : bool
        Maximise each channel's NCC over its own shift and average over
        channels (``C (2 s + 1)`` smaller products), instead of one shift per scan.
    max_bytes : int
        Working-memory cap of each product [bytes].

    Returns
    -------
    NDArray[np.float32], shape ``(n_q, n_map)``
    """
    q, m = np.asarray(query_scans, np.float32), np.asarray(map_scans, np.float32)
    if q.ndim != 3 or m.ndim != 3 or q.shape[1:] != m.shape[1:]:
        raise ConfigError(f"scans must be (n, C, S) with equal (C, S), got {q.shape} and {m.shape}")
    s = max_shift
    if not isinstance(s, int | np.integer) or s < 0 or 2 * s >= q.shape[2]:
        raise ConfigError(f"max_shift must be an int in [0, S/2), got {max_shift!r}")
    samples = q.shape[2]
    mc = m[:, :, s : samples - s]
    out = np.full((len(q), len(m)), -np.inf, np.float32)
    tmp = np.empty_like(out)
    for d in range(-s, s + 1):
        qc = q[:, :, s + d : samples - s + d]
        if not per_channel:
            ncc_matrix(qc.reshape(len(q), -1), mc.reshape(len(m), -1), max_bytes=max_bytes, out=tmp)
            np.maximum(out, tmp, out=out)
            continue
        if d == -s:
            best = np.full((q.shape[1], len(q), len(m)), -np.inf, np.float32)
        for c in range(q.shape[1]):
            ncc_matrix(qc[:, c], mc[:, c], max_bytes=max_bytes, out=tmp)
            np.maximum(best[c], tmp, out=best[c])
    if per_channel:
        out = best.mean(axis=0)
    return out
