"""Frame protocols, the frames they cut and the chance level."""

from __future__ import annotations

import numpy as np
import pytest

from lgpr_common import ConfigError, UnknownNameError
from lgpr_eval.core.protocols import PROTOCOLS, Protocol, cut_frames
from lgpr_sim.run import Run


def _run(n: int = 400, step_m: float = 0.16) -> Run:
    s = np.arange(n) * step_m
    su = np.stack([np.repeat(s[:, None], 3, 1), np.tile([-0.1, 0.0, 0.1], (n, 1))], axis=2)
    xy = su.copy()
    odo = np.zeros((n, 2))
    odo[1:, 0] = np.diff(s) * 1.01  # a wheel that reads 1 % long
    return Run(
        scans=np.zeros((n, 3, 8), np.float32),
        t=np.arange(n) / 126.0,
        vehicle_pose=np.stack([s, np.zeros(n), np.zeros(n)], 1),
        channel_xy=xy,
        channel_su=su,
        odometry=odo,
    )


def test_paper_protocol_takes_every_20th_scan() -> None:
    idx = PROTOCOLS["paper"].frame_indices(_run())
    assert idx.tolist() == list(range(0, 400, 20))


def test_distance_protocol_spaces_frames_by_odometry() -> None:
    run = _run()
    f = cut_frames(run, PROTOCOLS["distance"].frame_indices(run))
    # 0.25 m of odometry reading 1 % long is 0.2475 m of road on average
    assert f.spacing_m == pytest.approx(0.25 / 1.01, rel=0.03)
    # odometry summed per frame adds up to the odometry up to the last frame
    assert f.odometry[:, 0].sum() == pytest.approx(run.odometry[1 : f.index[-1] + 1, 0].sum())
    assert f.odometry[0].tolist() == [0.0, 0.0]


def test_bad_protocols_are_rejected() -> None:
    with pytest.raises(UnknownNameError, match="paper"):
        Protocol("papr")
    with pytest.raises(ConfigError, match="tolerance_frames"):
        Protocol("paper", tolerance_frames=-1)
    with pytest.raises(ConfigError, match="increasing"):
        cut_frames(_run(), np.array([3, 1]))
