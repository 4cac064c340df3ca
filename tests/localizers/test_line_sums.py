"""Line sums in float32 and 16-bit fixed point: tiling, map ends, the reference loop."""

from __future__ import annotations

import numpy as np
import pytest

from lgpr_common import ConfigError
from localizers.sequence.fixed_point import FixedPoint, value_range
from localizers.sequence.line_sums import block_best
from localizers.sequence.matching import SequenceMatchConfig, match_sequences, match_sequences_loop


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(11)


def brute_best(rows: np.ndarray, n_rows: int, offsets: np.ndarray, pos: int) -> np.ndarray:
    """Best exact line sum through each frame at row ``pos`` (float64; -inf: no line)."""
    n_map = rows.shape[1]
    length = offsets.shape[1]
    best = np.full((n_rows, n_map), -np.inf)
    for b in range(n_rows):
        for r in offsets:
            starts = np.arange(n_map - r[-1])
            sums = rows[b + np.arange(length)[:, None], starts[None, :] + r[:, None]].sum(
                axis=0, dtype=np.float64
            )
            np.maximum.at(best[b], starts + r[pos], sums)
    return best


@pytest.mark.parametrize("n_map", [37, 300, 1030])
@pytest.mark.parametrize("pos", [9, 5])
def test_fixed_point_block_best_is_exact_and_tile_free(n_map: int, pos: int, rng) -> None:
    """uint16 sums equal exact integer sums, 0 where no line fits, for any tiling."""
    offsets = SequenceMatchConfig().offsets()
    q = rng.integers(1, 6553, size=(14, n_map)).astype(np.uint16)
    want = brute_best(q, 5, offsets, pos)
    for tile in (1, 4, 16, 64, 512):  # shorter than a line's reach (14) too
        got = block_best(q, 0, 5, offsets, pos, tile=tile)
        assert got.dtype == np.uint16
        np.testing.assert_array_equal(np.where(got == 0, -np.inf, got), want)


@pytest.mark.parametrize("n_map", [37, 1030])
def test_float_block_best_does_not_depend_on_the_tile(n_map: int, rng) -> None:
    offsets = SequenceMatchConfig().offsets()
    s = rng.normal(size=(14, n_map)).astype(np.float32)
    want = block_best(s, 0, 5, offsets, 9, tile=512).copy()
    np.testing.assert_array_equal(block_best(s, 0, 5, offsets, 9, tile=16), want)
    np.testing.assert_allclose(want, brute_best(s, 5, offsets, 9), rtol=1e-5, atol=1e-5)


def test_fixed16_lines_longer_than_a_tile_equal_the_loop(rng) -> None:
    """Speeds so high that a line spans more than a 512-frame tile (reach 601)."""
    s = rng.random((4, 1200), dtype=np.float32)
    s[0] = -1.0
    cfg = SequenceMatchConfig(
        dl=3, v_min=290.0, v_max=300.0, v_step=10.0, top_k=3, exclusion=0, precision="fixed16"
    )
    fast, slow = match_sequences(s, cfg), match_sequences_loop(s, cfg)
    np.testing.assert_array_equal(fast.indices, slow.indices)
    np.testing.assert_array_equal(fast.scores, slow.scores)


def test_uint16_windows_past_the_matrix_refused() -> None:
    q = np.ones((8, 50), np.uint16)
    with pytest.raises(ValueError, match="must lie inside the matrix"):
        block_best(q, 0, 2, SequenceMatchConfig().offsets(), 9)


@pytest.mark.parametrize("causal", [True, False])
@pytest.mark.parametrize("nms", [0, 3])
def test_fixed16_matcher_equals_its_reference_loop(causal: bool, nms: int, rng) -> None:
    s = rng.uniform(-1, 1, size=(26, 600)).astype(np.float32)
    s[:, 100:110] += 0.5  # a ridge: many near-equal lines
    cfg = SequenceMatchConfig(dl=7, top_k=5, causal=causal, nms_radius=nms, precision="fixed16")
    fast, slow = match_sequences(s, cfg), match_sequences_loop(s, cfg)
    for name in ("indices", "scores", "speeds", "window", "distinctness"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)


def test_fixed16_is_float32_to_within_its_step(rng) -> None:
    """Scores within half a step; the top frame the same wherever float32's margin is wide."""
    s = rng.uniform(-1, 1, size=(80, 700)).astype(np.float32)
    cfg = SequenceMatchConfig(top_k=5)
    exact = match_sequences(s, cfg)
    fixed = match_sequences(s, cfg.replace(precision="fixed16"))
    step = FixedPoint.for_range(*value_range(s), cfg.dl).step
    both = exact.indices == fixed.indices
    assert both[:, 0].mean() > 0.9
    np.testing.assert_allclose(fixed.scores[both], exact.scores[both], atol=0.5 * step + 1e-6)
    wide = exact.scores[:, 0] - exact.scores[:, 1] > step  # mean-score margin of one step
    assert wide.sum() > 40
    np.testing.assert_array_equal(fixed.indices[wide, 0], exact.indices[wide, 0])
    np.testing.assert_allclose(fixed.distinctness, exact.distinctness, atol=0.01)


def test_fixed_point_levels_cover_the_range_without_overflow() -> None:
    for lo, hi in ((-1.0, 1.0), (0.98, 0.9999), (1000.0, 1000.5), (-3e6, 2.0), (0.5, 0.5)):
        fp = FixedPoint.for_range(lo, hi, 10)
        x = np.linspace(lo, hi, 1001, dtype=np.float32)
        q = fp.quantize(np.clip(x, np.float32(lo), np.float32(hi)))
        assert q.min() >= 1 and int(q.max()) <= fp.top and fp.top * 10 <= 65535
        if hi > lo:
            assert q[0] == 1 and q[-1] == fp.top
            err = np.abs(fp.mean_score(q.astype(np.int64), 1) - x)
            assert err.max() <= 0.5 * fp.step * 1.01 + 1e-6 * max(abs(lo), abs(hi))


def test_fixed_point_refuses_bad_ranges_and_precisions() -> None:
    with pytest.raises(ValueError, match=r"finite with lo <= hi, got \[1.0, 0.0\]"):
        FixedPoint.for_range(1.0, 0.0, 10)
    with pytest.raises(ValueError, match="nan"):
        FixedPoint.for_range(float("nan"), 1.0, 10)
    with pytest.raises(ValueError, match=r"too narrow for 16-bit levels.*precision='float32'"):
        FixedPoint.for_range(0.0, 1e-40, 3)
    with pytest.raises(ConfigError, match=r"precision must be one of .*'float16'"):
        SequenceMatchConfig(precision="float16")
    s = np.zeros((20, 60), np.float32)
    s[3, 4] = np.inf
    with pytest.raises(ValueError, match="NaN or Inf"):
        match_sequences(s, SequenceMatchConfig(precision="fixed16"))
