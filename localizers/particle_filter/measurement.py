"""Measurement model of the particle filter: NCC of map frames with the recent query scans.

:class:`MapMatcher` keeps the standardised map descriptors, the last ``L``
query descriptors and a table ``(n_map, L, S)`` of their similarities (``S =
1`` in 1D, ``S = 2K + 1`` lateral channel shifts in 2D). Each update fills the
table only for the map frames that particles touch (one gather and one
matmul), or for the whole map with one matmul when most frames are touched,
and the filter interpolates particles' similarities from it.

Exact and projected similarity
    Descriptors are standardised (zero mean, unit norm), so their NCC is the
    dot product ``q . m``. :func:`fit_projection` fits on the map an
    orthonormal basis ``P`` ``(d, k)`` of its top-``k`` principal directions
    (uncentred PCA: the top right singular vectors), and ``(P^T q) . (P^T m) =
    q . m - q_perp . m_perp``: the dot product of the parts outside the
    subspace is dropped. Since ``|m_perp|^2`` is the map energy the basis
    discards (:attr:`MapMatcher.energy` is the fraction kept), the error is at
    most ``sqrt(1 - energy_m)`` for a map frame and is usually far smaller.
    The projected map is ``(n_map, k)`` instead of ``(n_map, D)``, which is
    what makes an update with particles spread over the whole map cheap: it
    is used when the particles touch more than ``exact_max_frames`` frames,
    and the exact NCC otherwise (a converged filter touches a few dozen).
2D (lateral shifts)
    Shift ``k`` pairs query channel ``c`` with map channel ``c + k`` and
    averages the per-channel NCC over the overlapping channels. That is one
    dot product of the flattened map frame ``(C * d1,)`` with a shifted,
    weighted copy of the query, so all shifts and lags are one matmul with an
    ``(L * S, C * d1)`` query matrix. The projection is fitted per channel
    (``d1 -> k1``), so the same holds in the projected space.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from lgpr_common import ConfigError

#: At most this many map descriptor rows (evenly spaced) are used to fit the projection.
FIT_ROWS = 2048
_RANK_TOL = 1e-6  # principal directions with variance below this fraction of the top are dropped


def fit_projection(rows: NDArray, dim: int, max_rows: int = FIT_ROWS) -> NDArray[np.float32]:
    """Orthonormal basis of the top principal directions (uncentred) of ``rows``.

    Parameters
    ----------
    rows : NDArray, shape ``(n, d)``
        Descriptor rows (e.g. standardised map descriptors); at most
        ``max_rows`` evenly spaced ones are used.
    dim : int
        Wanted dimension ``k`` (>= 1); fewer are returned when the rows span
        fewer (numerical rank).
    max_rows : int
        Cap on the rows used for the fit.

    Returns
    -------
    NDArray[np.float32], shape ``(d, k)``
        Orthonormal columns, strongest direction first. Deterministic (no
        random sketch): the eigenvectors of the ``d x d`` second-moment
        matrix, or of the Gram matrix of the rows when ``d`` exceeds their number.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.array([[3.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-3.0, 0.0, 0.0]])
    >>> np.abs(fit_projection(x, 5)).round(6).T.tolist()
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    """
    x = np.asarray(rows, dtype=np.float32)
    if x.ndim != 2 or len(x) == 0:
        raise ConfigError(f"rows must be a non-empty (n, d) array, got shape {x.shape}")
    if dim < 1:
        raise ConfigError(f"dim must be >= 1, got {dim}")
    if len(x) > max_rows:
        x = x[np.linspace(0, len(x) - 1, max_rows).round().astype(np.intp)]
    n, d = x.shape
    gram_route = d > n
    moment = (x @ x.T) if gram_route else (x.T @ x)  # float32 product, float64 eigensolver
    m = len(moment)
    k = min(dim, m)
    w, v = scipy.linalg.eigh(moment.astype(np.float64), subset_by_index=[m - k, m - 1])
    w, v = w[::-1], v[:, ::-1]
    keep = w > _RANK_TOL * max(float(w[0]), np.finfo(np.float64).tiny)
    w, v = w[keep], v[:, keep]
    basis = (x.T.astype(np.float64) @ v) / np.sqrt(w) if gram_route else v
    return np.ascontiguousarray(basis, dtype=np.float32)


def shift_pairs(channels: int, max_shift: int) -> tuple[NDArray, ...]:
    """Channel pairs of each lateral shift: ``(shift index, map channel, query channel, weight)``.

    Shift ``k`` in ``-max_shift..max_shift`` (index ``k + max_shift``) pairs
    query channel ``c`` with map channel ``c + k`` where both exist; the
    weight is ``1 / overlap`` so that each shift's weights sum to 1.

    Examples
    --------
    >>> idx, cm, cq, w = shift_pairs(3, 1)
    >>> list(zip(idx.tolist(), cm.tolist(), cq.tolist()))
    [(0, 0, 1), (0, 1, 2), (1, 0, 0), (1, 1, 1), (1, 2, 2), (2, 1, 0), (2, 2, 1)]
    >>> np.bincount(idx, weights=w).round(6).tolist()
    [1.0, 1.0, 1.0]
    """
    shifts = np.arange(-max_shift, max_shift + 1)
    cq_all = np.arange(channels)
    cm_all = cq_all[None, :] + shifts[:, None]  # (2K+1, C)
    valid = (cm_all >= 0) & (cm_all < channels)
    idx, cq = np.nonzero(valid)
    weight = (1.0 / valid.sum(axis=1))[idx].astype(np.float32)
    return idx, cm_all[idx, cq], cq, weight


@dataclasses.dataclass(frozen=True, eq=False)
class Projection:
    """The map's PCA projection: basis ``(d, k)``, projected map ``(n_map, k')``, energy kept.

    ``basis`` is ``None`` (and ``flat`` empty, ``energy`` 1) when the projection is off.
    """

    basis: NDArray[np.float32] | None
    flat: NDArray[np.float32]
    energy: float


def project_map(map_desc: NDArray[np.float32], projection_dim: int) -> Projection:
    """:func:`fit_projection` on the standardised map descriptors, and the map projected.

    ``map_desc`` is ``(n_map, D)`` (1D) or ``(n_map, C, d1)`` (2D: fitted per
    channel, ``ceil(projection_dim / C)`` dimensions); 0 dimensions, or not
    fewer than the descriptor's, switch the projection off.
    """
    n_map, d_last = len(map_desc), map_desc.shape[-1]
    two_d = map_desc.ndim == 3
    dim = math.ceil(projection_dim / map_desc.shape[1]) if two_d else projection_dim
    if not 0 < dim < d_last:
        return Projection(None, np.zeros((n_map, 0), np.float32), 1.0)
    basis = fit_projection(map_desc.reshape(-1, d_last), dim)
    projected = map_desc @ basis  # (n_map, k) or (n_map, C, k1)
    total = _sum_squares(map_desc.reshape(n_map, -1))
    kept = _sum_squares(projected.reshape(n_map, -1))
    energy = kept / total if total > 0 else 1.0
    flat = np.ascontiguousarray(projected.reshape(n_map, -1))
    basis.flags.writeable = flat.flags.writeable = False  # shared between filters (map_model)
    return Projection(basis, flat, energy)


class MapMatcher:
    """Similarity table of the map against the last ``history`` query descriptors.

    Parameters
    ----------
    map_desc : NDArray[np.float32], shape ``(n_map, D)`` or ``(n_map, C, d1)``
        Standardised map descriptors: whole scans (1D) or per channel (2D).
    max_shift : int
        2D: largest lateral shift ``K`` [channels]; 0 in 1D.
    history : int
        Number of query scans ``L`` kept.
    projection_dim : int
        ``k`` of the projection (per channel in 2D: ``ceil(projection_dim / C)``);
        0, or not smaller than the descriptor, disables it.
    exact_max_frames : int
        Exact NCC when at most this many distinct map frames are touched.
    dense_fraction : float
        1D: fill the whole table with one matmul when more than this fraction
        of the map is touched.
    projection : Projection, optional
        :func:`project_map` of ``map_desc`` and ``projection_dim``, when the caller
        has it already (the filter's memoised :mod:`~localizers.particle_filter.map_model`).

    Attributes
    ----------
    basis : NDArray[np.float32] | None
        The projection ``(d, k)`` (``d = D`` or ``d1``), ``None`` when disabled.
    energy : float
        Fraction of the map descriptors' squared norm the projection keeps (1 when disabled).
    last_projected : bool
        Whether the last :meth:`fill` used the projection.
    """

    def __init__(
        self,
        map_desc: NDArray[np.float32],
        *,
        max_shift: int,
        history: int,
        projection_dim: int,
        exact_max_frames: int,
        dense_fraction: float,
        projection: Projection | None = None,
    ) -> None:
        self.map_desc = map_desc
        n_map = len(map_desc)
        self.two_d = map_desc.ndim == 3
        self.max_shift = max_shift
        self.n_shift = 2 * max_shift + 1 if self.two_d else 1
        self.exact_max_frames = exact_max_frames
        self.dense_fraction = dense_fraction
        self.table = np.zeros((n_map, history, self.n_shift), np.float32)
        self._touched = np.zeros(n_map, bool)
        self._flat = map_desc.reshape(n_map, -1)
        if self.two_d:
            self._pairs = shift_pairs(map_desc.shape[1], max_shift)
        if projection is None:
            projection = project_map(map_desc, projection_dim)
        self.basis: NDArray[np.float32] | None = projection.basis
        self.energy = projection.energy
        if projection.basis is not None:
            self._proj_flat = projection.flat
        self.last_projected = False
        self.clear()

    # ------------------------------------------------------------------ query history

    def clear(self) -> None:
        """Forget the query history."""
        history, shape = self.table.shape[1], self.map_desc.shape[1:]
        self.hist_desc = np.zeros((history, *shape), np.float32)
        k = 0 if self.basis is None else self.basis.shape[1]
        self._hist_proj = np.zeros((history, *shape[:-1], k), np.float32)
        self._proj_ok = np.zeros(history, bool)  # is _hist_proj[i] the projection of hist_desc[i]
        self.back = np.zeros(history)  # distance driven since each past scan [m]
        self.n_hist = 0
        self._full_lags = 0  # newest lags whose table rows are full and exact (push(full_row))

    def push(self, q: NDArray[np.float32], ds: float, *, full_row: bool = False) -> None:
        """Add the newest query descriptor after driving ``ds`` [m].

        ``full_row`` (1D): also compute its exact similarity with every map
        frame now (one matrix-vector product, :attr:`last_row`), so that
        :meth:`fill` has nothing left to do while every row is full. A caller
        that needs the whole row anyway (the hybrid localizer's sequence
        matcher) then pays for one similarity pass per frame, not two.
        """
        if len(self.hist_desc) > 1:
            self.hist_desc[1:] = self.hist_desc[:-1].copy()
            self._hist_proj[1:] = self._hist_proj[:-1].copy()
            self._proj_ok[1:] = self._proj_ok[:-1].copy()
            self.back[1:] = self.back[:-1] + ds
            if full_row:  # the table is indexed by lag: the older rows move one lag back
                self.table[:, 1:] = self.table[:, :-1].copy()
        self.hist_desc[0] = q
        self._proj_ok[0] = False
        self.back[0] = 0.0
        self.n_hist = min(self.n_hist + 1, len(self.hist_desc))
        if full_row:
            if self.two_d:
                raise ConfigError("full similarity rows are kept in 1D only")
            # einsum, not BLAS gemv: steady on shared cores (as ncc_against; bench_localizers)
            self.table[:, 0, 0] = np.einsum("nd,d->n", self._flat, q.reshape(-1))
            self._full_lags = min(self._full_lags + 1, len(self.hist_desc))
        else:
            self._full_lags = 0

    @property
    def newest(self) -> NDArray[np.float32]:
        """The newest query descriptor pushed (standardised; a view, valid until the next push)."""
        return self.hist_desc[0]

    @property
    def last_row(self) -> NDArray[np.float32]:
        """Exact similarity ``(n_map,)`` of the newest query descriptor with every map frame.

        Only after a :meth:`push` with ``full_row=True``; a view into the table.
        """
        if self._full_lags == 0:
            raise ConfigError("no full similarity row: push(..., full_row=True) first")
        return self.table[:, 0, 0]

    @property
    def rows_full(self) -> bool:
        """Every lag of the table holds a full, exact row (:meth:`fill` is a no-op)."""
        return self.n_hist > 0 and self._full_lags >= self.n_hist

    def _projected_history(self) -> NDArray[np.float32]:
        n_lag = self.n_hist
        todo = np.flatnonzero(~self._proj_ok[:n_lag])
        if len(todo):
            self._hist_proj[todo] = self.hist_desc[todo] @ self.basis
            self._proj_ok[todo] = True
        return self._hist_proj[:n_lag]

    # ------------------------------------------------------------------ the table

    def match(self, frames: NDArray[np.float32], query: NDArray[np.float32]) -> NDArray:
        """Similarities ``(t, L, S)`` of ``frames`` ``(t, *shape)`` with ``query`` ``(L, *shape)``.

        ``shape`` is ``(D,)`` or ``(C, d)`` (map or projected descriptors).
        """
        t, n_lag = len(frames), len(query)
        if self.two_d:
            idx, cm, cq, weight = self._pairs
            _, channels, d = query.shape
            shifted = np.zeros((n_lag, self.n_shift, channels, d), np.float32)
            shifted[:, idx, cm] = query[:, cq] * weight[:, None]
            query = shifted.reshape(n_lag * self.n_shift, channels * d)
        return (frames.reshape(t, -1) @ query.T).reshape(t, n_lag, self.n_shift)

    def fill(self, j: NDArray[np.intp]) -> None:
        """Fill the table rows of every map frame ``j`` or ``j + 1`` touches, all lags."""
        if self.rows_full:
            self.last_projected = False
            return
        mask = self._touched
        mask[j] = True
        mask[j + 1] = True
        idx = np.flatnonzero(mask)
        mask[idx] = False
        n_lag = self.n_hist
        self.last_projected = self.basis is not None and len(idx) > self.exact_max_frames
        if self.last_projected:
            frames, query = self._proj_flat, self._projected_history()
        else:
            frames, query = self._flat, self.hist_desc[:n_lag]
        # 1D is memory-bound: one product over the whole map beats a gather once many
        # frames are touched. 2D is compute-bound (2K+1 products per frame): gather.
        if not self.two_d and len(idx) > self.dense_fraction * len(mask):
            self.table[:, :n_lag] = self.match(frames, query)
        else:
            self.table[idx, :n_lag] = self.match(np.take(frames, idx, axis=0), query)

    def similarity(
        self, j: NDArray[np.intp], a: NDArray, shift: tuple[NDArray, NDArray] | None = None
    ) -> NDArray[np.float64]:
        """Particles' mean similarity over the lags, shape ``(N,)``.

        Parameters
        ----------
        j, a : NDArray, shape ``(L, N)``
            Map frame left of each particle's past position and the fraction
            towards ``j + 1`` (linear interpolation in similarity).
        shift : tuple of NDArray ``(N,)``, optional
            2D: shift index ``k`` left of each particle's lateral offset and
            the fraction ``b`` towards ``k + 1`` (bilinear with ``a``).
        """
        self.fill(j)
        table = self.table.reshape(-1)  # flat indices: one take per corner
        _, history, n_shift = self.table.shape
        row = history * n_shift  # table stride of one map frame
        at = j * row
        if self.n_hist > 1:
            at += (np.arange(self.n_hist) * n_shift)[:, None]
        if shift is None:
            sim = _lerp(table.take(at), table.take(at + row), a)
        else:
            k, b = shift
            at += k
            left = _lerp(table.take(at), table.take(at + 1), b)
            right = _lerp(table.take(at + row), table.take(at + row + 1), b)
            sim = _lerp(left, right, a)
        return sim.mean(axis=0)


def _lerp(x0: NDArray, x1: NDArray, a: NDArray) -> NDArray[np.float64]:
    """``x0 (1 - a) + x1 a``, float64."""
    return x0 + (x1 - x0.astype(np.float64)) * a


def _sum_squares(x: NDArray[np.float32]) -> float:
    """Sum of squares of a 2D float32 array, accumulated in float64."""
    return float(np.einsum("ij,ij->", x, x, dtype=np.float64))
