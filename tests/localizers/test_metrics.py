"""Recall@K, paper protocol, along/across-track errors, recall plot."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from localizers.base import Estimate
from localizers.metrics import (
    estimates_to_arrays,
    nearest_map_indices,
    paper_frames,
    paper_recall_at_k,
    plot_recall_curves,
    recall_at_k,
    recall_at_k_frames,
    track_errors,
)


def test_recall_by_hand_in_metres() -> None:
    cands = np.array([[0.0, 10.0, 20.0], [5.0, 2.0, 9.0], [9.0, 9.0, 0.4], [7.0, 8.0, 9.0]])
    truth = np.array([0.5, 2.2, 0.0, 0.0])
    np.testing.assert_allclose(recall_at_k(cands, truth, (1, 2, 3), 1.0), [0.25, 0.5, 0.75])
    np.testing.assert_allclose(recall_at_k(cands, truth, (1,), 0.1), [0.0])


def test_recall_is_monotone_in_k() -> None:
    rng = np.random.default_rng(0)
    r = recall_at_k_frames(
        rng.integers(0, 100, (50, 10)), rng.integers(0, 100, 50), range(1, 11), 3
    )
    assert np.all(np.diff(r) >= 0)


def test_recall_frames_tolerance_is_inclusive() -> None:
    cands = np.array([[15], [16], [5]])
    np.testing.assert_allclose(recall_at_k_frames(cands, np.array([10, 10, 10]), (1,), 5), [2 / 3])


def test_recall_rejects_bad_k_and_shapes() -> None:
    with pytest.raises(ValueError, match=r"\[1, K=2\]"):
        recall_at_k(np.zeros((3, 2)), np.zeros(3), (1, 5))
    with pytest.raises(ValueError, match=r"\(n, K\)"):
        recall_at_k(np.zeros((3, 2)), np.zeros(4), (1,))


def test_paper_protocol() -> None:
    frames = paper_frames(1000)
    assert frames[:3].tolist() == [0, 20, 40] and len(frames) == 50
    map_pos = frames * 0.05  # a map frame every 1 m
    true_q = np.array([10.2, 20.6, 30.0])  # nearest frames 10, 21, 30
    np.testing.assert_array_equal(nearest_map_indices(true_q, map_pos), [10, 21, 30])
    cands = np.array([[15, 0], [30, 26], [0, 1]])
    np.testing.assert_allclose(paper_recall_at_k(cands, true_q, map_pos, (1, 2)), [1 / 3, 2 / 3])


def test_track_errors_and_summary() -> None:
    e = track_errors(np.array([1.0, 2.0, 4.0]), np.array([1.5, 2.0, 3.0]))
    np.testing.assert_allclose(e.along, [-0.5, 0.0, 1.0])
    assert e.across is None
    s = e.summary()
    assert s["along_mean_abs_m"] == pytest.approx(0.5)
    assert s["along_rmse_m"] == pytest.approx(np.sqrt(1.25 / 3))
    e2 = track_errors(np.zeros(2), np.zeros(2), true_lateral=np.array([0.3, -0.1]))
    np.testing.assert_allclose(e2.across, [-0.3, 0.1])
    assert "across_p95_abs_m" in e2.summary()


def test_estimates_to_arrays() -> None:
    est = [Estimate(i, 2.0 * i, 1.0, np.array([i, i + 1]), np.array([1.0, 0.5])) for i in range(3)]
    idx, pos = estimates_to_arrays(est, np.arange(10) * 2.0)
    assert idx.tolist() == [[0, 1], [1, 2], [2, 3]]
    np.testing.assert_allclose(pos, idx * 2.0)


def test_plot_recall_curves(tmp_path: Path) -> None:
    out = plot_recall_curves(
        {"raw": ([1, 5, 10], [0.2, 0.5, 0.7]), "HOVPS": ([1, 5, 10], [0.3, 0.6, 0.8])},
        tmp_path / "recall.png",
    )
    assert out.exists() and out.stat().st_size > 1000


def test_chance_recall_by_hand_and_by_simulation() -> None:
    from localizers.metrics import chance_recall

    assert chance_recall(100, 1, 0) == pytest.approx(0.01)
    assert chance_recall(21, 1, 10, contiguous=True) == pytest.approx(
        np.mean([(min(t + 10, 20) - max(t - 10, 0) + 1) / 21 for t in range(21)])
    )
    rng = np.random.default_rng(0)
    n, k, tol = 120, 5, 3
    truth = rng.integers(0, n, 20_000)
    guesses = np.argsort(rng.random((20_000, n)), axis=1)[:, :k]
    sim = np.mean(np.any(np.abs(guesses - truth[:, None]) <= tol, axis=1))
    assert chance_recall(n, k, tol) == pytest.approx(sim, abs=0.01)
    start = rng.integers(0, n - k + 1, 20_000)[:, None] + np.arange(k)
    sim_c = np.mean(np.any(np.abs(start - truth[:, None]) <= tol, axis=1))
    assert chance_recall(n, k, tol, contiguous=True) == pytest.approx(sim_c, abs=0.01)
    with pytest.raises(ValueError, match="k must"):
        chance_recall(10, 11)
