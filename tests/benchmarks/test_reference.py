"""The published code's conventions, one small hand-made case each."""

from __future__ import annotations

import numpy as np
import pytest
from benchlib.reference import (
    ReferenceRerankConfig,
    forecast,
    reference_ds,
    reference_localize,
    reference_offsets,
    reference_window,
    weight_row_in_place,
)


def test_window_is_ds_plus_one_frames_centred_with_ds_rounded_up_to_even() -> None:
    assert [reference_ds(d) for d in (1, 4, 5, 10, 11)] == [2, 4, 6, 10, 12]
    assert reference_window(20, 100, 5) == (17, 23)  # ds 6: 7 frames, 3 each side
    assert reference_window(20, 100, 10) == (15, 25)
    assert reference_window(1, 100, 10) == (0, 6)  # cut at the run's start
    with pytest.raises(ValueError, match="ds"):
        reference_ds(0)


def test_path_offsets_are_floored() -> None:
    off = reference_offsets(np.array([0.6, 1.4]), 6)
    assert off.tolist() == [[0, 0, 1, 1, 2, 3], [0, 1, 2, 4, 5, 7]]
    # rounding (localizers.sequence.matching) would give 1 at k = 1 for V = 0.6
    assert off[0, 1] == 0


def test_match_is_reported_at_path_start_plus_half_ds() -> None:
    """A line at V = 1.4 starting at map frame 10: reported at 10 + ds/2, not where it is at T."""
    n_q, n_map, ds = 11, 60, 10
    s = np.zeros((n_q, n_map), np.float32)
    off = reference_offsets(np.array([1.4]), ds + 1)[0]
    s[np.arange(n_q), 10 + off] = 1.0
    m = reference_localize(s, ds, v_min=1.4, v_max=1.4, top_k=3)
    t = ds // 2  # the only query frame with the whole line in its window
    assert m.indices[t, 0] == 10 + ds // 2  # 15; the line itself is at 10 + floor(1.4 * 5) = 17
    assert m.scores[t, 0] == pytest.approx(1.0)


def test_rerank_weights_the_top_entries_of_the_row_in_place() -> None:
    row = np.array([0.1, 0.9, 0.2, 0.8, 0.3], np.float32)
    weight_row_in_place(row, fore=3.0, config=ReferenceRerankConfig(sigma=2.0, top_n=2))
    expected = [0.1, 0.9 * (np.exp(-1.0) + 1), 0.2, 0.8 * 2.0, 0.3]
    np.testing.assert_allclose(row, expected, rtol=1e-6)


def test_forecast_is_a_regression_over_all_past_matches() -> None:
    assert forecast(np.array([5.0]), np.array([0]), 1) is None
    # slope 1.7 through the mean (1.5, 2.75), at t = 4: 2.75 + 1.7 * 2.5
    assert forecast(np.array([0.0, 2.0, 4.0, 5.0]), np.arange(4), 4) == pytest.approx(7.0)


def test_reference_rerank_modifies_later_windows_only_through_the_copy() -> None:
    rng = np.random.default_rng(0)
    s = rng.uniform(0, 0.1, size=(30, 80)).astype(np.float32)
    truth = 20 + np.arange(30)
    s[np.arange(30), truth] = 1.0
    before = s.copy()
    plain = reference_localize(s, 4, v_min=1.0, v_max=1.0, top_k=5)
    reranked = reference_localize(
        s, 4, v_min=1.0, v_max=1.0, top_k=5, rerank=ReferenceRerankConfig()
    )
    np.testing.assert_array_equal(s, before)  # the caller's matrix is untouched
    assert np.all(np.abs(plain.indices[2:-2, 0] - truth[2:-2]) == 0)
    assert np.all(np.abs(reranked.indices[2:-2, 0] - truth[2:-2]) == 0)
    assert np.all(reranked.scores[5:-2, 0] > plain.scores[5:-2, 0])  # weights (>1) applied
