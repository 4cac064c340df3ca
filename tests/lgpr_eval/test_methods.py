"""The benchmark's method rows call the localizers the way the localizers mean."""

from __future__ import annotations

import numpy as np

from lgpr_eval.core import methods
from lgpr_eval.core.protocols import Frames


class _Sims:
    """A SimilarityCache stand-in: one planted diagonal, noise elsewhere."""

    def __init__(self, n: int = 120) -> None:
        rng = np.random.default_rng(3)
        self.sim = rng.normal(0, 0.1, (n, n)).astype(np.float32)
        self.sim[np.arange(n), np.arange(n)] += 1.0
        z = np.zeros(n)
        self.m = Frames(
            np.arange(n),
            np.zeros((n, 1, 1), np.float32),
            np.arange(n) * 0.25,
            z,
            np.zeros((n, 2)),
            z,
        )
        self._matches: dict = {}

    matches = methods.SimilarityCache.matches  # the real memo over this stand-in's matrix

    def get(self, descriptor: str) -> np.ndarray:
        return self.sim


def test_rerank_row_gives_the_tracker_line_speeds_and_distinctness(monkeypatch) -> None:
    """Without them every raw winner counts as distinct and the tracker follows raw."""
    import localizers.sequence.rerank as rerank

    seen = {}
    real = rerank.rerank_matches

    def spy(indices: np.ndarray, scores: np.ndarray, config: object = None, **kwargs: object):
        seen.update(kwargs)
        return real(indices, scores, config, **kwargs)

    monkeypatch.setattr(rerank, "rerank_matches", spy)
    sims = _Sims()
    cands = methods.sequence(sims, "raw", 10, rerank=True)
    assert seen["speeds"].shape == (120, methods.K_MAX)
    assert seen["distinctness"].shape == (120,)
    assert np.all(np.isfinite(seen["speeds"]))
    # the planted diagonal is found, reranked or not
    assert np.mean(cands.indices[10:, 0] == np.arange(10, 120)) > 0.95
