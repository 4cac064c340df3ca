"""Fix times in frames, scans, seconds and metres; no fix credited at the map's end."""

from __future__ import annotations

import numpy as np
import pytest

from lgpr_eval.commands.compare import run_comparison
from localizers.base import Estimate, Localizer


class StuckAtEnd(Localizer):
    """Always answers the map's last frame (a filter that ran off the end)."""

    def __init__(self, positions: np.ndarray) -> None:
        self.positions, self.scan_shape = positions, (2, 4)

    def _reset(self) -> None:
        pass

    def _update(self, scan, odometry) -> Estimate:
        last = len(self.positions) - 1
        return Estimate(last, float(self.positions[last]), 1.0, np.array([last]))


class Truthful(StuckAtEnd):
    """Answers the true position, handed in from outside, after ``delay`` frames."""

    def __init__(self, positions: np.ndarray, truth: np.ndarray, delay: int) -> None:
        super().__init__(positions)
        self.truth, self.delay, self.i = truth, delay, 0

    def _reset(self) -> None:
        self.i = 0

    def _update(self, scan, odometry) -> Estimate:
        p = self.truth[self.i] if self.i >= self.delay else -100.0
        self.i += 1
        return Estimate(0, float(p), 1.0, np.array([0]))


def test_stuck_at_the_end_is_no_fix_and_units_are_right() -> None:
    map_pos = np.arange(0.0, 50.0, 0.5)
    truth = np.arange(0.0, 49.9, 0.5)  # the query drives onto the map's end
    n = len(truth)
    odo = np.zeros((n, 2))
    odo[1:, 0] = 0.5
    locs = {"stuck": StuckAtEnd(map_pos), "good": Truthful(map_pos, truth, delay=10)}
    res = run_comparison(
        np.zeros((len(map_pos), 2, 4)),
        map_pos,
        np.zeros((n, 2, 4)),
        odo,
        truth,
        scan_period_s=0.1,
        rng=np.random.default_rng(0),
        tolerance_m=1.0,
        localizers=locs,
        scans_per_frame=5,
    )
    stuck, good = res.runs["stuck"].metrics, res.runs["good"].metrics
    assert stuck.recall_at_1 > 0  # it is "right" at the very end ...
    assert stuck.first_fix_frames is None  # ... but that is not a fix
    assert good.first_fix_frames == 10 and good.first_fix_scans == 50
    assert good.first_fix_s == pytest.approx(1.0) and good.first_fix_m == pytest.approx(5.0)
