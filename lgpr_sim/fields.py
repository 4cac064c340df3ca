"""Persistent correlated random fields that need no storage.

A world must look the same in every run and must not need gigabytes for a
10 km road, so its random fields are *stateless*: the value at any point is a
pure function of an integer key (drawn once from the world's ``rng``) and the
point's lattice coordinates, through a counter-based hash (splitmix64).
Values are smooth between lattice nodes (value noise with C1 smoothstep
interpolation), so they are correlated over about one lattice spacing.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse
from numpy.typing import ArrayLike, NDArray
from scipy.special import ndtri

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def _mix(z: NDArray[np.uint64]) -> NDArray[np.uint64]:
    """splitmix64's finaliser, in place on ``z`` (a temporary of the caller's)."""
    z ^= z >> np.uint64(30)
    z *= _M1
    z ^= z >> np.uint64(27)
    z *= _M2
    z ^= z >> np.uint64(31)
    return z


def hash_uniform(key: int, *coords: ArrayLike) -> NDArray[np.float64]:
    """Uniform numbers in (0, 1), a pure function of ``key`` and integer coordinates.

    >>> a = hash_uniform(7, np.arange(3), 0)
    >>> b = hash_uniform(7, np.arange(3), 0)
    >>> bool(np.all(a == b)) and bool(np.all((a > 0) & (a < 1)))
    True
    """
    return _hash(np.asarray(np.uint64(key % 2**64)), coords)


def _hash(h: NDArray[np.uint64], coords: tuple[ArrayLike, ...]) -> NDArray[np.float64]:
    """:func:`hash_uniform` from keys ``h`` (any shape broadcasting with the coordinates)."""
    with np.errstate(over="ignore"):
        for c in coords:
            c64 = np.asarray(c, dtype=np.int64).astype(np.uint64)
            c64 *= _GOLDEN
            c64 += np.uint64(0x632BE59BD9B4E019)
            h = _mix(h ^ c64)
        h >>= np.uint64(11)
    out = h.astype(np.float64)
    out += 0.5
    out *= 2.0**-53
    return out


def hash_normal(key: int, *coords: ArrayLike) -> NDArray[np.float64]:
    """Standard normal numbers, a pure function of ``key`` and integer coordinates."""
    return ndtri(hash_uniform(key, *coords))


def _smoothstep(t: NDArray[np.float64]) -> NDArray[np.float64]:
    return t * t * (3.0 - 2.0 * t)


def _corners(
    s: NDArray[np.float64], u: NDArray[np.float64], spacing_s: float, spacing_u: float
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """Lattice corners ``(P, 4)`` in s and u and their interpolation weights ``(P, 4)``."""
    gs, gu = s / spacing_s, u / spacing_u
    i0, j0 = np.floor(gs).astype(np.int64), np.floor(gu).astype(np.int64)
    ws, wu = _smoothstep(gs - i0), _smoothstep(gu - j0)
    ii = np.stack([i0, i0 + 1, i0, i0 + 1], axis=-1)
    jj = np.stack([j0, j0, j0 + 1, j0 + 1], axis=-1)
    w = np.stack([(1 - ws) * (1 - wu), ws * (1 - wu), (1 - ws) * wu, ws * wu], axis=-1)
    return ii, jj, w


def _distinct_nodes(
    ii: NDArray[np.int64], jj: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Lattice nodes ``(ui, uj)`` covering the corners ``ii, jj`` and each corner's node index.

    Nodes of a compact patch (a stretch of track) are enumerated as the bounding
    box, which needs no sort; scattered points fall back to ``np.unique``. Either
    way the values hashed at a node are the same, so the field does not depend on
    the path taken.
    """
    i0, j0 = int(ii.min()), int(jj.min())
    ni, nj = int(ii.max()) - i0 + 1, int(jj.max()) - j0 + 1
    if ni * nj <= 4 * ii.size:
        grid_i, grid_j = np.divmod(np.arange(ni * nj, dtype=np.int64), nj)
        return grid_i + i0, grid_j + j0, (ii - i0) * nj + (jj - j0)
    code, inverse = np.unique(_node_code(ii, jj), return_inverse=True)
    ui, uj = _node_split(code)
    return ui, uj, inverse.reshape(ii.shape)


def _node_code(ii: NDArray[np.int64], jj: NDArray[np.int64]) -> NDArray[np.int64]:
    """One int64 per lattice node (|indices| < 2^31)."""
    return (ii << 32) + (jj + 2**31)


def _node_split(code: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    return code >> 32, (code & 0xFFFFFFFF) - 2**31


# Corners (i0, j0), (i0 + 1, j0), (i0, j0 + 1), (i0 + 1, j0 + 1) of _corners, sorted by node.
_NODE_ORDER = np.array([0, 2, 1, 3])

# Value noise of one octave has a variance below 1; this restores unit variance
# (sqrt of the mean sum of squared smoothstep-bilinear weights: (2 * 13/35)^2 ** 0.5).
_VALUE_NOISE_STD = 0.7428


@dataclass(frozen=True)
class Field2D:
    """A smooth, zero-mean, unit-variance random field over route coordinates.

    Two octaves of value noise (spacing and half spacing), so the field has
    detail below its correlation length without becoming white.

    Attributes
    ----------
    key : int
        Integer key (draw it from the world's ``rng``).
    spacing_s, spacing_u : float
        Lattice spacing along and across the road [m] (about the correlation length).
    """

    key: int
    spacing_s: float
    spacing_u: float

    def __call__(self, s: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
        """Field values at points ``(s, u)`` [m] of any (broadcast) shape."""
        return field_stack((self,), s, u)[..., 0]

    def one_by_one(self, s: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
        """:meth:`__call__` computed directly (the reference :func:`field_stack` matches)."""
        s, u = np.broadcast_arrays(np.asarray(s, np.float64), np.asarray(u, np.float64))
        total = np.zeros(s.shape)
        for octave, amp in ((0, 1.0), (1, 0.5)):
            scale = 2.0**octave
            ii, jj, w = _corners(s, u, self.spacing_s / scale, self.spacing_u / scale)
            # Nearby points share lattice nodes: hash each distinct node once.
            ui, uj, node = _distinct_nodes(ii, jj)
            vals = hash_normal(self.key, ui, uj, octave)[node]
            total += amp * np.sum(w * vals, axis=-1)
        return total / (_VALUE_NOISE_STD * np.sqrt(1.25))


def field_stack(fields: Sequence[Field2D], s: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
    """Several fields at the same points, ``(*shape, len(fields))``.

    Bit for bit ``np.stack([f.one_by_one(s, u) for f in fields], axis=-1)``, but all fields go
    through each step at once (weights, the nodes of every field's lattice, one
    hash pass), corner by corner without stacking: the forward model evaluates
    nine smooth fields per column. Scattered points, whose lattice boxes would be
    large, take the fields one by one.
    """
    s, u = np.broadcast_arrays(np.asarray(s, np.float64), np.asarray(u, np.float64))
    shape = s.shape
    s, u = s.ravel()[None], u.ravel()[None]
    n_fields = len(fields)
    keys = np.array([f.key % 2**64 for f in fields], dtype=np.uint64)
    spacing = np.array([[f.spacing_s, f.spacing_u] for f in fields]).reshape(-1, 2, 1)
    total = np.zeros((n_fields, s.size))
    for octave, amp in ((0, 1.0), (1, 0.5)):
        scale = 2.0**octave
        gs, gu = s / (spacing[:, 0] / scale), u / (spacing[:, 1] / scale)
        i0, j0 = np.floor(gs).astype(np.int64), np.floor(gu).astype(np.int64)
        ws, wu = _smoothstep(gs - i0), _smoothstep(gu - j0)
        lo_i, lo_j = i0.min(axis=1, keepdims=True), j0.min(axis=1, keepdims=True)
        nj = j0.max(axis=1, keepdims=True) + 2 - lo_j
        sizes = ((i0.max(axis=1, keepdims=True) + 2 - lo_i) * nj).ravel()
        if np.any(sizes > 16 * s.size):  # as _distinct_nodes: too sparse for a box
            values = [f.one_by_one(s[0], u[0]) for f in fields]
            return np.stack(values, axis=-1).reshape(*shape, n_fields)
        start = (np.cumsum(sizes) - sizes)[:, None]
        owner = np.repeat(np.arange(n_fields), sizes)
        grid_i, grid_j = np.divmod(np.arange(int(sizes.sum())) - start[owner, 0], nj[owner, 0])
        grid_i += lo_i[owner, 0]
        grid_j += lo_j[owner, 0]
        vals = ndtri(_hash(keys[owner], (grid_i, grid_j, octave)))
        base = start + (i0 - lo_i) * nj + (j0 - lo_j)  # node of corner (i0, j0)
        # Corners (i0, j0), (i0 + 1, j0), (i0, j0 + 1), (i0 + 1, j0 + 1), summed in
        # that order as np.sum(w * vals, axis=-1) does.
        not_s, not_u = 1 - ws, 1 - wu
        value = (not_s * not_u) * vals[base]
        value += (ws * not_u) * vals[base + nj]
        value += (not_s * wu) * vals[base + 1]
        value += (ws * wu) * vals[base + nj + 1]
        total += amp * value
    total /= _VALUE_NOISE_STD * np.sqrt(1.25)
    return np.moveaxis(total, 0, -1).reshape(*shape, n_fields)


@dataclass(frozen=True)
class DepthTexture:
    """A persistent 3D texture: smooth in ``(s, u)``, white in depth bins.

    ``values(s, u)`` returns ``(P, n_bins)`` standard-normal-ish numbers; the same
    point gives the same numbers in every run. Work scales with the number of
    *distinct* lattice nodes touched, which is small for densely sampled tracks.
    """

    key: int
    spacing: float
    n_bins: int
    coarse_spacing: float = 0.0
    coarse_weight: float = 0.0

    def values(self, s: ArrayLike, u: ArrayLike, n_bins: int | None = None) -> NDArray[np.float32]:
        """Texture at ``P`` points (flattened), ``(P, n_bins)`` float32.

        ``n_bins`` (default: all) keeps only the shallowest bins; their values do not
        depend on it.

        With ``coarse_weight > 0`` a second texture of lattice ``coarse_spacing`` is
        mixed in (lenses and patches larger than the fine grain), keeping unit variance.
        """
        s = np.asarray(s, np.float64).ravel()
        u = np.asarray(u, np.float64).ravel()
        cw = self.coarse_weight
        octaves = [(self.key, self.spacing, float(np.sqrt(1.0 - cw * cw)))]
        if cw > 0:
            octaves.append((self.key + 1, self.coarse_spacing, cw))
        # One sparse interpolation matrix over the lattice nodes of every octave.
        tables, weights, columns, offset = [], [], [], 0
        bins = np.arange(self.n_bins if n_bins is None else n_bins, dtype=np.int64)
        for key, spacing, amp in octaves:
            ii, jj, w = _corners(s, u, spacing, spacing)
            ui, uj, node = _distinct_nodes(ii, jj)
            tables.append(hash_normal(key, ui[:, None], uj[:, None], bins[None, :]))
            # Corners in the order of their node numbers, (i, j) lexicographic, as
            # scipy's canonical CSR keeps them (the matrix product sums in that order).
            weights.append((w * (amp / _VALUE_NOISE_STD))[:, _NODE_ORDER])
            columns.append(node[:, _NODE_ORDER] + offset)
            offset += len(ui)
        table = np.concatenate(tables).astype(np.float32)
        per_row = 4 * len(octaves)
        interp = scipy.sparse.csr_matrix(
            (
                np.concatenate(weights, axis=1).ravel().astype(np.float32),
                np.concatenate(columns, axis=1).ravel(),
                np.arange(0, per_row * len(s) + 1, per_row),
            ),
            shape=(len(s), offset),
        )
        return np.asarray(interp @ table, dtype=np.float32)
