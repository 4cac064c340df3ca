"""Scan descriptors: one vector per scan, extracted in batches.

Every descriptor turns a run of scans ``(n, channels, samples)`` into a float32
matrix ``(n, D)``. They share the abstract base :class:`Descriptor`, which
validates the input once and calls the subclass hook ``_extract``, and a name
registry (:func:`register_descriptor`, :func:`get_descriptor`,
:func:`available_descriptors`). A learned descriptor (MWS-Net, a later issue)
registers itself the same way.

Registered names
----------------
- ``"raw"``: the "Engineered" baseline, the scan itself, standardised.
- ``"gprHOG"``: histogram of oriented gradients of the scan image
  (scikit-image's ``hog``), cell sizes tuned for GPR.
- ``"HOVPS"``: histogram of oriented (vector) phase symmetry.
- ``"mws"``: MWS-Net features (:mod:`localizers.mws`; imported, with torch, on first use).

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> scans = rng.normal(size=(4, 11, 369)).astype(np.float32)
>>> get_descriptor("raw").extract(scans).shape
(4, 4059)
>>> "HOVPS" in available_descriptors()
True
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Hashable
from dataclasses import dataclass
from typing import ClassVar, TypeVar

import numpy as np
import scipy.fft
from numpy.typing import NDArray

from lgpr_common import ConfigError, ConfigTypeError, Registry
from localizers.descriptors.hog import BLOCK_NORMS, hog

DESCRIPTORS: Registry[type[Descriptor]] = Registry("descriptor")
"""The descriptor classes by name (``"mws"`` is lazy: importing it would import torch)."""
DESCRIPTORS.add_lazy("mws", "localizers.mws.descriptor")
_HOVPS_CHUNK = 128  # scans per FFT batch in HOVPS (bounds memory to ~100 MB)
_HOG_CHUNK = 512  # scans per HOG batch

D = TypeVar("D", bound="type[Descriptor]")


@dataclass(frozen=True)
class Descriptor(abc.ABC):
    """A scan descriptor; subclasses are frozen dataclasses of their parameters."""

    #: Registry name, set by each subclass.
    name: ClassVar[str] = ""

    def extract(self, scans: NDArray) -> NDArray[np.float32]:
        """Descriptors of a run of scans.

        Parameters
        ----------
        scans : NDArray, shape ``(n, channels, samples)``
            Any real dtype; converted to float32. Must be finite.

        Returns
        -------
        NDArray[np.float32], shape ``(n, D)``

        Raises
        ------
        ValueError
            If ``scans`` is not 3-D or holds NaN or Inf.
        """
        scans = np.asarray(scans)
        if scans.ndim != 3:
            raise ConfigError(
                f"scans must have shape (n_scans, channels, samples), got {scans.shape}"
            )
        scans = scans.astype(np.float32, copy=False)
        if not np.all(np.isfinite(scans)):
            bad = np.unique(np.nonzero(~np.isfinite(scans))[0])
            raise ConfigError(f"scans contain NaN or Inf values (scan indices {bad[:10].tolist()})")
        if len(scans) == 0:
            return np.zeros((0, self.dim(scans.shape[1:])), np.float32)
        out = self._extract(scans)
        assert out.shape[0] == len(scans) and out.dtype == np.float32
        return out

    def dim(self, scan_shape: tuple[int, int]) -> int:
        """Descriptor length ``D`` for scans of shape ``(channels, samples)``."""
        return int(self._extract(np.zeros((1, *scan_shape), np.float32)).shape[1])

    def identity(self) -> Hashable:
        """A value equal for two descriptors exactly when they compute the same thing.

        The parameters (a frozen dataclass compares by value); a descriptor that reads
        a file adds the file's stamp. Caches of derived data key on it.
        """
        return self

    @abc.abstractmethod
    def _extract(self, scans: NDArray[np.float32]) -> NDArray[np.float32]: ...


def register_descriptor(cls: D) -> D:
    """Class decorator: register a :class:`Descriptor` subclass under ``cls.name``."""
    if not (isinstance(cls, type) and issubclass(cls, Descriptor)):
        raise ConfigTypeError(f"only Descriptor subclasses can be registered, got {cls!r}")
    if not cls.name:
        raise ConfigError(f"{cls.__name__} has no `name`")
    DESCRIPTORS.add(cls.name, cls)
    return cls


def unregister_descriptor(name: str) -> None:
    """Remove the descriptor ``name`` (tests that register a toy one clean up with it)."""
    DESCRIPTORS.remove(name)


def available_descriptors() -> tuple[str, ...]:
    """Names of the registered descriptors, sorted."""
    return tuple(DESCRIPTORS.names())


def get_descriptor(name: str, **params: object) -> Descriptor:
    """Build a registered descriptor by name.

    Raises
    ------
    UnknownNameError
        For an unknown name, suggesting the closest registered one.
    ConfigTypeError
        For a parameter the descriptor does not have, naming it and the valid ones.
    """
    cls = DESCRIPTORS.get(name)
    valid = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(params) - valid)
    if unknown:
        raise ConfigTypeError(f"{name} has no parameter(s) {unknown}; valid: {sorted(valid)}")
    return cls(**params)  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- helpers


def _resample_matrix(n_in: int, n_out: int) -> NDArray[np.float32]:
    """Linear map ``(n_out, n_in)`` resampling an axis: area average down, linear up."""
    if n_out < n_in:  # area (box) average: overlap of input pixel i with output bin r
        edges = np.arange(n_out + 1) * (n_in / n_out)
        lo = np.maximum(edges[:-1, None], np.arange(n_in)[None, :])
        hi = np.minimum(edges[1:, None], np.arange(1, n_in + 1)[None, :])
        w = np.clip(hi - lo, 0.0, None) / (n_in / n_out)
    else:  # linear interpolation between pixel centres
        x = np.clip((np.arange(n_out) + 0.5) * n_in / n_out - 0.5, 0, n_in - 1)
        i0 = np.floor(x).astype(int)
        i1 = np.minimum(i0 + 1, n_in - 1)
        w = np.zeros((n_out, n_in))
        np.add.at(w, (np.arange(n_out), i0), 1.0 - (x - i0))
        np.add.at(w, (np.arange(n_out), i1), x - i0)
    return w.astype(np.float32)


def resample_scans(scans: NDArray[np.float32], shape: tuple[int, int]) -> NDArray[np.float32]:
    """Resample scan images ``(n, C, S)`` to ``(n, *shape)``, separably (two matmuls)."""
    rows = _resample_matrix(scans.shape[1], shape[0])
    cols = _resample_matrix(scans.shape[2], shape[1])
    return np.matmul(np.matmul(rows, scans), cols.T)


def standardise_rows(x: NDArray[np.float32]) -> NDArray[np.float32]:
    """Zero mean, unit standard deviation per row of ``(n, D)``; constant rows become 0."""
    x = x - x.mean(axis=1, keepdims=True)
    std = x.std(axis=1, keepdims=True)
    return np.divide(x, std, out=np.zeros_like(x), where=std > 0)


def _check_shape(name: str, shape: tuple[int, int] | None) -> None:
    if shape is not None and (len(shape) != 2 or min(shape) < 1):
        raise ConfigError(f"{name} must be (rows, cols) of positive ints or None, got {shape}")


# ----------------------------------------------------------------------------- descriptors


@register_descriptor
@dataclass(frozen=True)
class RawDescriptor(Descriptor):
    """ "Engineered" baseline: the scan itself, flattened and standardised.

    Compared with NCC this is the correlation matching of the original LGPR
    (Cornick et al., JFR 2016). ``D = channels * samples`` (or the product of
    ``image_shape`` when resampled).

    Parameters
    ----------
    image_shape : tuple[int, int] | None
        Resample each scan to ``(rows, cols)`` first (area average when
        shrinking); ``None`` keeps the scan as it is.
    """

    name: ClassVar[str] = "raw"
    image_shape: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        _check_shape("image_shape", self.image_shape)

    def _extract(self, scans: NDArray[np.float32]) -> NDArray[np.float32]:
        if self.image_shape is not None:
            scans = resample_scans(scans, self.image_shape)
        return standardise_rows(scans.reshape(len(scans), -1))


@register_descriptor
@dataclass(frozen=True)
class GprHOGDescriptor(Descriptor):
    """gprHOG: HOG of the scan image, with cells shaped for GPR.

    Each scan (channels x samples, e.g. 11 x 369) is standardised and resampled
    to ``image_shape`` (default 16 x 368: channels interpolated up, depth kept
    at full resolution), then described by a vectorised HOG
    (:func:`localizers.descriptors.hog.hog`, equal to scikit-image's for unsigned
    orientations): cells of 4 channels x 8 samples, 2 x 2 cells per block,
    9 orientation bins over 360 degrees (signed), L2-Hys block normalisation;
    4,860 values per scan.

    What the sources fix and what is ours: Torrione et al. (2014) apply the
    HOG of Dalal and Triggs (centred gradients, magnitude-weighted orientation
    histograms in cells, overlapping normalised blocks) to GPR images;
    Reichman et al. (2018) describe the GPR-specific changes that make
    "gprHOG". We did not have their parameter tables, so the cell shape, the
    image resolution and signed bins were chosen on tuning seeds 1-2 of
    ``benchmarks/eval_sequence.py`` to put sunny single-scan Recall@1 near
    raw's, as in the field (raw 0.78, gprHOG 0.76). The earlier 16 x 128
    image with unsigned bins reached 0.32-0.35 there (raw 0.72-0.76): it
    averaged the depth axis by 2.9 and discarded the polarity of returns.
    Signed bins keep it: a reflection and its negative give opposite gradients.

    References
    ----------
    Torrione, Morton, Sakaguchi, Collins, "Histograms of oriented gradients for
    landmine detection in ground-penetrating radar data", IEEE TGRS 52(3), 2014.
    Reichman, Collins, Malof, "gprHOG and the popularity of histogram of oriented
    gradients (HOG) for buried threat detection in ground-penetrating radar",
    arXiv:1806.01349, 2018.
    """

    name: ClassVar[str] = "gprHOG"
    image_shape: tuple[int, int] = (16, 368)
    orientations: int = 9
    pixels_per_cell: tuple[int, int] = (4, 8)
    cells_per_block: tuple[int, int] = (2, 2)
    block_norm: str = "L2-Hys"
    signed: bool = True

    def __post_init__(self) -> None:
        if self.block_norm not in BLOCK_NORMS:
            raise ConfigError(f"block_norm must be one of {BLOCK_NORMS}, got {self.block_norm!r}")
        _check_shape("image_shape", self.image_shape)
        _check_shape("pixels_per_cell", self.pixels_per_cell)
        _check_shape("cells_per_block", self.cells_per_block)
        if self.orientations < 1:
            raise ConfigError(f"orientations must be >= 1, got {self.orientations}")
        for axis in (0, 1):
            need = self.pixels_per_cell[axis] * self.cells_per_block[axis]
            if self.image_shape[axis] < need:
                raise ConfigError(
                    f"image_shape {self.image_shape} is smaller than one block "
                    f"({self.pixels_per_cell} px/cell x {self.cells_per_block} cells)"
                )

    def _extract(self, scans: NDArray[np.float32]) -> NDArray[np.float32]:
        flat = standardise_rows(scans.reshape(len(scans), -1)).reshape(scans.shape)
        images = resample_scans(flat, self.image_shape)
        out = np.empty((len(scans), self._dim()), np.float32)
        for i in range(0, len(scans), _HOG_CHUNK):
            out[i : i + _HOG_CHUNK] = hog(
                images[i : i + _HOG_CHUNK],
                self.pixels_per_cell,
                self.cells_per_block,
                self.orientations,
                signed=self.signed,
                block_norm=self.block_norm,
            )
        return out

    def _dim(self) -> int:
        rows, cols = (i // c for i, c in zip(self.image_shape, self.pixels_per_cell, strict=True))
        by, bx = self.cells_per_block
        return (rows - by + 1) * (cols - bx + 1) * by * bx * self.orientations


def _log_gabor_bank(
    shape: tuple[int, int],
    n_scales: int,
    n_orientations: int,
    min_wavelength: float,
    mult: float,
    sigma_on_f: float,
    d_theta_on_sigma: float,
) -> NDArray[np.float32]:
    """One-sided (oriented) log-Gabor filters in the frequency domain, ``(nO, nS, H, W)``.

    Kovesi's construction: a radial log-Gabor ``exp(-log(f/f0)^2 / (2 log(sigma_on_f)^2))``
    with ``f0 = 1 / (min_wavelength * mult**s)`` [cycles/px], times a low-pass
    Butterworth (cut-off 0.45, order 15), times an angular Gaussian around each
    orientation that covers one half of the frequency plane only, so that the
    inverse FFT is complex: real part even-symmetric, imaginary part odd.
    """
    fy = np.fft.fftfreq(shape[0])[:, None]
    fx = np.fft.fftfreq(shape[1])[None, :]
    radius = np.sqrt(fx**2 + fy**2)
    radius[0, 0] = 1.0
    theta = np.arctan2(-fy, fx)
    lowpass = 1.0 / (1.0 + (radius / 0.45) ** 30)
    radial = []
    for s in range(n_scales):
        f0 = 1.0 / (min_wavelength * mult**s)
        g = np.exp(-(np.log(radius / f0) ** 2) / (2 * np.log(sigma_on_f) ** 2)) * lowpass
        g[0, 0] = 0.0
        radial.append(g)
    theta_sigma = np.pi / n_orientations / d_theta_on_sigma
    bank = np.empty((n_orientations, n_scales, *shape), np.float32)
    for o in range(n_orientations):
        angle = o * np.pi / n_orientations
        ds = np.sin(theta) * np.cos(angle) - np.cos(theta) * np.sin(angle)
        dc = np.cos(theta) * np.cos(angle) + np.sin(theta) * np.sin(angle)
        spread = np.exp(-(np.arctan2(ds, dc) ** 2) / (2 * theta_sigma**2))
        for s in range(n_scales):
            bank[o, s] = radial[s] * spread
    return bank


@register_descriptor
@dataclass(frozen=True)
class HOVPSDescriptor(Descriptor):
    """HOVPS: histogram of oriented (vector) phase symmetry.

    What is implemented, per scan:

    1. Standardise the scan and resample it to ``image_shape`` (default 16 x 368,
       the depth axis at full resolution).
    2. Filter it with a bank of one-sided log-Gabor filters (``n_scales`` x
       ``n_orientations``, built in the frequency domain; FFTs batched over
       scans). At scale ``s`` and orientation ``o`` the complex response gives
       the even part ``e_so`` (real) and the odd part ``o_so`` (imaginary).
    3. Kovesi's phase symmetry, kept per orientation (the "vector" of phase
       symmetry, one component per orientation):
       ``PS_o = max(sum_s(|e_so| - |o_so|) - T_o, 0) / (sum_s A_so + eps)``
       with amplitude ``A = |e + i o|`` and the noise threshold ``T_o`` from the
       smallest scale's median amplitude (Rayleigh model:
       ``tau = median(A_o0) / sqrt(ln 4)``, summed over scales geometrically,
       ``T = mean + noise_k * std`` of the noise energy), both polarities.
    4. Orientation histogram per cell: ``PS_o`` summed over the pixels of each
       ``cell_shape`` cell, for each orientation; cells concatenated.
       ``D = (H / ch) * (W / cw) * n_orientations`` (8 x 46 x 6 = 2,208 by default).
       No per-cell normalisation: phase symmetry is already invariant to
       contrast, and the NCC that follows standardises the whole vector.

    What the sources fix and what is ours: Kovesi fixes the filter bank's form
    (log-Gabor, ``sigma_on_f`` 0.55, ``mult`` 2.1, minimum wavelength 3 px, 6
    orientations, angular spread ``d_theta_on_sigma`` 1.2, noise threshold
    ``k`` 2: the defaults of his ``phasesym``), kept here, except 3 scales
    instead of his 5: the fifth wavelength, 3 x 2.1^4 = 58 px, is far taller
    than the 16-row image. The image
    resolution and cells are ours: 16 x 368 with 2 x 8 cells was chosen on
    tuning seeds 1-2 (sunny single-scan Recall@1 0.67 against raw's 0.72);
    the earlier 16 x 128 image with 4 x 16 cells gave 0.39.

    References
    ----------
    Kovesi, "Symmetry and asymmetry from local phase", Proc. AI'97, 1997;
    Kovesi, "Image features from phase congruency", Videre 1(3), 1999.
    Lei et al., "Vector phase symmetry for stable hyperbola detection in
    ground-penetrating radar images", IEEE TGRS, 2022, doi:10.1109/TGRS.2021.3131496
    (where HOVPS is introduced for GPR; we follow its idea, not its code).
    """

    name: ClassVar[str] = "HOVPS"
    image_shape: tuple[int, int] = (16, 368)
    n_scales: int = 3
    n_orientations: int = 6
    min_wavelength: float = 3.0  # [px]
    mult: float = 2.1
    sigma_on_f: float = 0.55
    d_theta_on_sigma: float = 1.2
    noise_k: float = 2.0
    cell_shape: tuple[int, int] = (2, 8)

    def __post_init__(self) -> None:
        _check_shape("image_shape", self.image_shape)
        _check_shape("cell_shape", self.cell_shape)
        if any(i % c for i, c in zip(self.image_shape, self.cell_shape, strict=True)):
            raise ConfigError(
                f"image_shape {self.image_shape} must be a multiple of cell_shape {self.cell_shape}"
            )
        if self.n_scales < 1 or self.n_orientations < 1:
            raise ConfigError(
                f"n_scales and n_orientations must be >= 1, "
                f"got {self.n_scales} and {self.n_orientations}"
            )
        if not (self.min_wavelength >= 2.0 and self.mult > 1.0 and 0 < self.sigma_on_f < 1):
            raise ConfigError(
                "need min_wavelength >= 2 px, mult > 1 and 0 < sigma_on_f < 1, got "
                f"{self.min_wavelength}, {self.mult}, {self.sigma_on_f}"
            )

    def phase_symmetry(self, images: NDArray[np.float32]) -> NDArray[np.float32]:
        """Per-orientation phase symmetry ``(n, n_orientations, H, W)`` of images ``(n, H, W)``."""
        bank = _log_gabor_bank(
            self.image_shape,
            self.n_scales,
            self.n_orientations,
            self.min_wavelength,
            self.mult,
            self.sigma_on_f,
            self.d_theta_on_sigma,
        )
        spectrum = scipy.fft.fft2(images)[:, None, None]  # (n, 1, 1, H, W) complex64
        resp = scipy.fft.ifft2(spectrum * bank[None])  # (n, nO, nS, H, W)
        amp = np.abs(resp)
        energy = (np.abs(resp.real) - np.abs(resp.imag)).sum(axis=2)
        tau = np.median(amp[:, :, 0], axis=(-2, -1)) / np.sqrt(np.log(4.0))
        total_tau = tau * (1 - (1 / self.mult) ** self.n_scales) / (1 - 1 / self.mult)
        thresh = total_tau * (np.sqrt(np.pi / 2) + self.noise_k * np.sqrt((4 - np.pi) / 2))
        sym = np.maximum(energy - thresh[..., None, None], 0.0) / (amp.sum(axis=2) + 1e-4)
        return sym.astype(np.float32)

    def _extract(self, scans: NDArray[np.float32]) -> NDArray[np.float32]:
        flat = standardise_rows(scans.reshape(len(scans), -1)).reshape(scans.shape)
        images = resample_scans(flat, self.image_shape)
        (h, w), (ch, cw) = self.image_shape, self.cell_shape
        out = np.empty((len(scans), (h // ch) * (w // cw) * self.n_orientations), np.float32)
        for i in range(0, len(scans), _HOVPS_CHUNK):
            sym = self.phase_symmetry(images[i : i + _HOVPS_CHUNK])
            cells = sym.reshape(len(sym), self.n_orientations, h // ch, ch, w // cw, cw)
            hist = cells.sum(axis=(3, 5)).transpose(0, 2, 3, 1)  # (n, rows, cols, nO)
            out[i : i + len(sym)] = hist.reshape(len(sym), -1)
        return out
