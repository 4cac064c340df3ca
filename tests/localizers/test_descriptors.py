"""Descriptors: registry, shapes, batching, invariances, bad input."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from localizers.descriptors.catalog import (
    Descriptor,
    HOVPSDescriptor,
    available_descriptors,
    get_descriptor,
    register_descriptor,
    resample_scans,
)


@pytest.fixture
def scans() -> np.ndarray:
    rng = np.random.default_rng(0)
    return rng.normal(size=(5, 11, 96)).astype(np.float32)


def test_registry_lists_the_three_baselines() -> None:
    assert {"raw", "gprHOG", "HOVPS"} <= set(available_descriptors())


def test_typo_suggests_closest_name() -> None:
    with pytest.raises(KeyError, match="did you mean 'gprHOG'"):
        get_descriptor("gprHGO")


def test_unknown_parameter_is_named() -> None:
    with pytest.raises(TypeError, match="'shape'"):
        get_descriptor("raw", shape=(4, 4))


@pytest.mark.parametrize("name", ["raw", "gprHOG", "HOVPS"])
def test_shapes_dtype_and_batch_equals_single(name: str, scans: np.ndarray) -> None:
    d = get_descriptor(name)
    out = d.extract(scans)
    assert out.dtype == np.float32 and out.shape[0] == len(scans)
    assert out.shape[1] == d.dim(scans.shape[1:])
    assert np.all(np.isfinite(out))
    single = np.concatenate([d.extract(s[None]) for s in scans])
    np.testing.assert_allclose(out, single, atol=1e-5)


@pytest.mark.parametrize("name", ["raw", "gprHOG", "HOVPS"])
def test_invariant_to_gain_and_offset(name: str, scans: np.ndarray) -> None:
    d = get_descriptor(name)
    np.testing.assert_allclose(d.extract(3.0 * scans + 7.0), d.extract(scans), atol=1e-4)


@pytest.mark.parametrize("name", ["raw", "gprHOG", "HOVPS"])
def test_constant_scan_gives_finite_descriptor(name: str) -> None:
    out = get_descriptor(name).extract(np.full((2, 11, 96), 5.0))
    assert np.all(np.isfinite(out))


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_nan_or_inf_scans_rejected(bad: float, scans: np.ndarray) -> None:
    scans[2, 3, 4] = bad
    with pytest.raises(ValueError, match=r"NaN or Inf.*\[2\]"):
        get_descriptor("raw").extract(scans)


def test_wrong_rank_rejected() -> None:
    with pytest.raises(ValueError, match=r"\(n_scans, channels, samples\)"):
        get_descriptor("raw").extract(np.zeros((11, 369)))


def test_empty_run_gives_empty_matrix() -> None:
    assert get_descriptor("HOVPS").extract(np.zeros((0, 11, 96))).shape == (0, 8 * 46 * 6)


def test_raw_is_standardised_scan(scans: np.ndarray) -> None:
    out = get_descriptor("raw").extract(scans)
    np.testing.assert_allclose(out.mean(axis=1), 0, atol=1e-5)
    np.testing.assert_allclose(out.std(axis=1), 1, atol=1e-4)


def test_resample_keeps_constant_and_shape() -> None:
    img = resample_scans(np.full((1, 11, 369), 2.0, np.float32), (16, 128))
    assert img.shape == (1, 16, 128)
    np.testing.assert_allclose(img, 2.0, atol=1e-5)


def test_gprhog_rejects_image_smaller_than_a_block() -> None:
    with pytest.raises(ValueError, match="smaller than one block"):
        get_descriptor("gprHOG", image_shape=(4, 16))


def test_hovps_peaks_on_a_symmetric_layer() -> None:
    """A thin bright horizontal layer is even-symmetric: phase symmetry is high on it."""
    img = np.zeros((1, 16, 128), np.float32)
    img[0, 8, :] = 1.0
    d = HOVPSDescriptor(image_shape=(16, 128))
    sym = d.phase_symmetry(img)[0].max(axis=0)  # (16, 128), max over orientations
    assert sym[8, 20:108].mean() > 0.5
    assert sym[8, 20:108].mean() > 5 * sym[2, 20:108].mean()


def test_hovps_rejects_cells_not_dividing_image() -> None:
    with pytest.raises(ValueError, match="multiple of cell_shape"):
        HOVPSDescriptor(cell_shape=(5, 16))


def test_register_rejects_non_descriptor_and_duplicates() -> None:
    with pytest.raises(TypeError):
        register_descriptor(int)  # type: ignore[arg-type]

    @dataclass(frozen=True)
    class Fake(Descriptor):
        name: ClassVar[str] = "raw"

        def _extract(self, scans: np.ndarray) -> np.ndarray:
            return scans.reshape(len(scans), -1)

    with pytest.raises(ValueError, match="already registered"):
        register_descriptor(Fake)


def test_vectorised_hog_equals_scikit_image() -> None:
    from skimage.feature import hog as skimage_hog

    from localizers.descriptors.hog import hog

    rng = np.random.default_rng(0)
    images = rng.normal(size=(3, 16, 96)).astype(np.float32)
    ours = hog(images, (4, 16), (2, 2), 9)
    ref = np.stack(
        [
            skimage_hog(
                im,
                orientations=9,
                pixels_per_cell=(4, 16),
                cells_per_block=(2, 2),
                block_norm="L2-Hys",
                feature_vector=True,
            )
            for im in images
        ]
    )
    np.testing.assert_allclose(ours, ref, atol=1e-6)


def test_signed_hog_tells_a_reflection_from_its_negative() -> None:
    from localizers.descriptors.hog import hog

    rng = np.random.default_rng(1)
    im = rng.normal(size=(1, 16, 64)).astype(np.float32)
    both = np.concatenate([im, -im])
    unsigned = hog(both, (4, 8), (2, 2), 9)
    signed = hog(both, (4, 8), (2, 2), 9, signed=True)
    np.testing.assert_allclose(unsigned[0], unsigned[1], atol=1e-6)
    assert np.abs(signed[0] - signed[1]).max() > 0.05
