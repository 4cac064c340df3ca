"""OpenBLAS thread counts are read, set and restored at run time (numpy's and scipy's builds)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg  # noqa: F401  (loads scipy's own OpenBLAS beside numpy's)

from lgpr_common import ConfigError
from lgpr_common.blas import blas_threads, get_blas_threads, set_blas_threads


def test_both_builds_are_found_and_the_count_is_set_and_restored() -> None:
    before = get_blas_threads()
    assert len(before) >= 1  # numpy's OpenBLAS at least (Linux CI)
    with blas_threads(1):
        assert get_blas_threads() == [1] * len(before)
        a = np.ones((64, 64), np.float32)
        assert float((a @ a)[0, 0]) == 64.0  # products still work
    assert get_blas_threads() == before


def test_bad_thread_counts_are_refused_by_value() -> None:
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ConfigError, match="BLAS threads must be an int >= 1"):
            set_blas_threads(bad)  # type: ignore[arg-type]
