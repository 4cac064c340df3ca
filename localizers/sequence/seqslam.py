"""SeqSLAM baseline (Milford and Wyeth, ICRA 2012; METHOD.md section 3).

Steps, on scan images instead of camera images:

1. Patch normalisation: each scan is standardised, resampled to
   ``image_shape`` (area average when shrinking), cut into ``patch_shape``
   patches, and every patch is set to zero mean and unit standard deviation
   (a constant patch becomes 0).
2. Difference matrix: mean absolute difference between the normalised
   images of every query and map frame, ``D[i, j]``.
3. Local contrast enhancement over ``R`` map frames:
   ``D^[i, j] = (D[i, j] - mean_w D[i, .]) / std_w D[i, .]`` over the window
   ``w = j - R//2 .. j + R//2`` (cut at the map's ends); zero spread gives 0.
   Each query frame is enhanced on its own, so this step is causal.
4. The same straight-line trajectory search as the sequence localizer
   (:mod:`localizers.sequence.matching`) on ``-D^`` (lowest summed difference wins),
   with SeqSLAM's speeds 0.8-1.2 by default. OpenSeqSLAM centres the window on
   the current frame, which is not causal: that is ``causal=False`` here; the
   default is the causal, past-only window, so the baseline can run online.

Confidence: OpenSeqSLAM divides the best line's cost by the best one outside
an exclusion window. The enhanced costs here are signed, so such a ratio has
no fixed meaning; :func:`seqslam_confidence` gives the margin instead: best
score minus the best score among the top-K candidates more than ``exclusion``
frames away (or the K-th score if none is, a lower bound).

References
----------
Milford, Wyeth, "SeqSLAM: Visual route-based navigation for sunny summer days
and stormy winter nights", ICRA 2012. Sunderhauf, Neubert, Protzel, "Are we
there yet? Challenging SeqSLAM on a 3000 km journey across all four seasons",
ICRA workshop 2013 (OpenSeqSLAM).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from lgpr_common import ConfigError, FromDictMixin
from localizers.descriptors.catalog import resample_scans, standardise_rows
from localizers.sequence.localizer import SequenceRowLocalizer, check_map
from localizers.sequence.matching import SequenceMatchConfig
from localizers.sequence.rerank import RerankConfig
from localizers.sequence.similarity import DEFAULT_MAX_BYTES, l1_distance_matrix


def _seqslam_sequence() -> SequenceMatchConfig:
    return SequenceMatchConfig(dl=10, v_min=0.8, v_max=1.2, v_step=0.1, top_k=15)


@dataclass(frozen=True)
class SeqSLAMConfig(FromDictMixin):
    """SeqSLAM parameters.

    Attributes
    ----------
    image_shape : tuple[int, int]
        Scan image size after resampling (OpenSeqSLAM works on 64 x 32 images).
    patch_shape : tuple[int, int]
        Patch normalisation tile; must divide ``image_shape``.
    contrast_window : int
        ``R``: map frames in the local contrast window (10 in OpenSeqSLAM), >= 2.
    exclusion : int
        Frames around the best match excluded for the confidence margin.
    sequence : SequenceMatchConfig
        Trajectory search (ds = 10, speeds 0.8-1.2, causal by default).
    """

    image_shape: tuple[int, int] = (8, 64)
    patch_shape: tuple[int, int] = (4, 8)
    contrast_window: int = 10
    exclusion: int = 10
    sequence: SequenceMatchConfig = field(default_factory=_seqslam_sequence)

    def __post_init__(self) -> None:
        for name in ("image_shape", "patch_shape"):
            shape = getattr(self, name)
            if len(shape) != 2 or min(shape) < 1:
                raise ConfigError(f"{name} must be two positive ints, got {shape}")
        if any(i % p for i, p in zip(self.image_shape, self.patch_shape, strict=True)):
            raise ConfigError(
                f"patch_shape {self.patch_shape} must divide image_shape {self.image_shape}"
            )
        if self.contrast_window < 2:
            raise ConfigError(
                f"contrast_window must be >= 2 map frames, got {self.contrast_window}"
            )
        if self.exclusion < 0:
            raise ConfigError(f"exclusion must be >= 0 frames, got {self.exclusion}")


def patch_normalise(scans: NDArray, config: SeqSLAMConfig) -> NDArray[np.float32]:
    """Patch-normalised scan images, flattened: ``(n, C, S)`` -> ``(n, H * W)`` float32."""
    scans = np.asarray(scans, dtype=np.float32)
    flat = standardise_rows(scans.reshape(len(scans), -1)).reshape(scans.shape)
    img = resample_scans(flat, config.image_shape)
    (h, w), (ph, pw) = config.image_shape, config.patch_shape
    tiles = img.reshape(len(img), h // ph, ph, w // pw, pw)
    mean = tiles.mean(axis=(2, 4), keepdims=True)
    std = tiles.std(axis=(2, 4), keepdims=True)
    tiles = np.divide(tiles - mean, std, out=np.zeros_like(tiles), where=std > 1e-6)
    return tiles.reshape(len(img), -1)


def contrast_enhance(diff: NDArray, window: int) -> NDArray[np.float32]:
    """Local contrast enhancement of a difference matrix ``(n_q, n_map)`` along the map axis.

    Window of ``window`` map frames, ``j - window//2 .. j + window//2``, cut
    at the ends; moving mean and standard deviation by cumulative sums in float64.

    Examples
    --------
    >>> contrast_enhance(np.array([[0.0, 1.0, 2.0, 3.0]]), 2).round(3).tolist()
    [[-1.0, 0.0, 0.0, 1.0]]
    """
    d = np.asarray(diff, dtype=np.float64)
    n_map = d.shape[1]
    half = window // 2
    zero = np.zeros((len(d), 1))
    c1 = np.concatenate([zero, np.cumsum(d, axis=1)], axis=1)
    c2 = np.concatenate([zero, np.cumsum(d * d, axis=1)], axis=1)
    j = np.arange(n_map)
    lo, hi = np.maximum(j - half, 0), np.minimum(j + half + 1, n_map)
    count = hi - lo
    mean = (c1[:, hi] - c1[:, lo]) / count
    var = np.maximum((c2[:, hi] - c2[:, lo]) / count - mean**2, 0.0)
    std = np.sqrt(var)
    out = np.divide(d - mean, std, out=np.zeros_like(d), where=std > 1e-12)
    return out.astype(np.float32)


#: Peak working bytes of :func:`contrast_enhance` per matrix element (float64 copies, sums).
_ENHANCE_BYTES_PER_ELEMENT = 64


def seqslam_confidence(candidates: NDArray, scores: NDArray, exclusion: int) -> float:
    """Margin between the best score and the best one more than ``exclusion`` frames away."""
    candidates, scores = np.asarray(candidates), np.asarray(scores)
    far = np.abs(candidates - candidates[0]) > exclusion
    other = scores[far][0] if far.any() else scores[-1]
    return float(scores[0] - other)


class SeqSLAMLocalizer(SequenceRowLocalizer):
    """SeqSLAM as a localizer with the usual two faces (batch and streaming).

    Parameters
    ----------
    map_scans : NDArray, shape ``(n_map, C, S)``
    map_positions : NDArray, shape ``(n_map,)``
        Along-track positions [m], non-decreasing.
    config : SeqSLAMConfig
    rerank : RerankConfig | None
        Off by default (SeqSLAM has no reranking); may be turned on.
    max_bytes : int
        Working-memory cap of the batch difference matrix [bytes].
    """

    def __init__(
        self,
        map_scans: NDArray,
        map_positions: NDArray,
        config: SeqSLAMConfig | None = None,
        rerank: RerankConfig | None = None,
        *,
        max_bytes: int = DEFAULT_MAX_BYTES,
    ) -> None:
        self.config = config if config is not None else SeqSLAMConfig()
        map_scans, map_positions = check_map(map_scans, map_positions)
        super().__init__(map_scans, map_positions, self.config.sequence, rerank)
        self.max_bytes = max_bytes
        self._map_images = patch_normalise(map_scans, self.config)

    def similarity_rows(self, scans: NDArray[np.float32]) -> NDArray[np.float32]:
        """Minus the contrast-enhanced L1 differences ``(n_q, n_map)``, in blocks of query
        rows: the enhancement works in float64 with several temporaries per element
        (about 10 GB at once for a 12,000 x 12,000 matrix), and each row is
        independent, so the blocks give the same bytes within ``max_bytes``."""
        images = patch_normalise(scans, self.config)
        n_map = len(self._map_images)
        out = np.empty((len(images), n_map), np.float32)
        rows = max(1, self.max_bytes // (_ENHANCE_BYTES_PER_ELEMENT * max(n_map, 1)))
        for r0 in range(0, len(images), rows):
            diff = l1_distance_matrix(
                images[r0 : r0 + rows], self._map_images, max_bytes=self.max_bytes
            )
            enhanced = contrast_enhance(diff, self.config.contrast_window)
            np.negative(enhanced, out=out[r0 : r0 + rows])
        return out

    def similarity_row(self, scan: NDArray[np.float32]) -> NDArray[np.float32]:
        return self.similarity_rows(scan[None])[0]

    def confidence(self, candidates: NDArray, scores: NDArray) -> float:
        """:func:`seqslam_confidence` with this localizer's exclusion window."""
        return seqslam_confidence(candidates, scores, self.config.exclusion)
