"""SeqSLAM baseline: patch normalisation, contrast enhancement, localisation."""

from __future__ import annotations

import numpy as np
import pytest

from localizers.sequence.seqslam import (
    SeqSLAMConfig,
    SeqSLAMLocalizer,
    contrast_enhance,
    patch_normalise,
    seqslam_confidence,
)
from localizers.sequence.similarity import l1_distance_matrix


@pytest.fixture
def world() -> dict:
    rng = np.random.default_rng(5)
    map_scans = rng.normal(size=(150, 11, 64)).astype(np.float32)
    truth = np.floor(20 + 0.9 * np.arange(100) + 0.5).astype(int)
    query = 2.0 * map_scans[truth] + 1.5 * rng.normal(size=(100, 11, 64)).astype(np.float32)
    return {"map": map_scans, "positions": np.arange(150) * 0.5, "query": query, "truth": truth}


def test_patches_are_normalised() -> None:
    rng = np.random.default_rng(0)
    scans = rng.normal(size=(3, 11, 64)).astype(np.float32)
    cfg = SeqSLAMConfig()
    out = patch_normalise(scans, cfg).reshape(3, 2, 4, 8, 8)
    np.testing.assert_allclose(out.mean(axis=(2, 4)), 0, atol=1e-5)
    np.testing.assert_allclose(out.std(axis=(2, 4)), 1, atol=1e-4)
    assert np.all(patch_normalise(np.ones((1, 11, 64)), cfg) == 0)


def test_contrast_enhancement_matches_naive_loop() -> None:
    d = np.random.default_rng(1).random((4, 30))
    out = contrast_enhance(d, 10)
    for i in range(4):
        for j in range(30):
            w = d[i, max(0, j - 5) : j + 6]
            assert out[i, j] == pytest.approx((d[i, j] - w.mean()) / w.std(), abs=1e-5)


def test_similarity_rows_in_blocks_are_the_whole_matrix_bit_for_bit(world: dict) -> None:
    """Blocks of query rows bound the enhancement's float64 memory and change no byte."""
    cfg = SeqSLAMConfig()
    loc = SeqSLAMLocalizer(world["map"], world["positions"], max_bytes=64 * 150 * 7)  # 7 rows
    whole = -contrast_enhance(
        l1_distance_matrix(patch_normalise(world["query"], cfg), loc._map_images),
        cfg.contrast_window,
    )
    rows = loc.similarity_rows(world["query"])
    assert rows.dtype == np.float32 and np.array_equal(rows, whole)


def test_seqslam_finds_the_query(world: dict) -> None:
    loc = SeqSLAMLocalizer(world["map"], world["positions"])
    est = loc.localize(world["query"])
    idx = np.array([e.index for e in est])
    assert np.mean(np.abs(idx[9:] - world["truth"][9:]) <= 1) >= 0.95
    assert loc.confidence(est[50].candidates, est[50].candidate_scores) > 0


def test_streaming_equals_batch(world: dict) -> None:
    loc = SeqSLAMLocalizer(world["map"], world["positions"])
    batch = [e.candidates for e in loc.localize(world["query"][:40])]
    loc.reset()
    stream = [loc.update(s).candidates for s in world["query"][:40]]
    for b, s in zip(batch, stream, strict=True):
        np.testing.assert_array_equal(b, s)


def test_centred_original_window(world: dict) -> None:
    seq = SeqSLAMConfig().sequence.replace(causal=False)
    loc = SeqSLAMLocalizer(world["map"], world["positions"], SeqSLAMConfig(sequence=seq))
    idx = np.array([e.index for e in loc.localize(world["query"])])
    assert np.mean(np.abs(idx - world["truth"]) <= 1) >= 0.95
    with pytest.raises(ValueError, match="non-causal"):
        loc.update(world["query"][0])


def test_confidence_margin_by_hand() -> None:
    assert seqslam_confidence(np.array([50, 52, 80]), np.array([3.0, 2.5, 1.0]), 10) == 2.0
    assert seqslam_confidence(np.array([50, 52]), np.array([3.0, 2.5]), 10) == 0.5


def test_config_validation_and_from_dict() -> None:
    with pytest.raises(ValueError, match="must divide"):
        SeqSLAMConfig(patch_shape=(3, 8))
    cfg = SeqSLAMConfig.from_dict({"contrast_window": 6, "sequence": {"dl": 5}})
    assert cfg.contrast_window == 6 and cfg.sequence.dl == 5
    with pytest.raises(ValueError, match="'window'"):
        SeqSLAMConfig.from_dict({"window": 3})
