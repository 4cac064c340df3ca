"""NCC / cosine / L1 similarity matrices and the per-frame helper."""

from __future__ import annotations

import numpy as np
import pytest

from localizers.sequence.similarity import (
    cosine_matrix,
    l1_distance_matrix,
    l1_matrix,
    ncc_against,
    ncc_matrix,
    similarity_matrix,
    standardise,
)


@pytest.fixture
def pair() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(1)
    return rng.normal(size=(37, 23)), rng.normal(size=(51, 23))


def test_ncc_equals_pearson(pair: tuple[np.ndarray, np.ndarray]) -> None:
    q, m = pair
    ref = np.corrcoef(q, m)[: len(q), len(q) :]
    s = ncc_matrix(q, m)
    assert s.dtype == np.float32 and s.shape == (37, 51)
    np.testing.assert_allclose(s, ref, atol=1e-5)


def test_blocking_does_not_change_result(pair: tuple[np.ndarray, np.ndarray]) -> None:
    q, m = pair
    np.testing.assert_allclose(ncc_matrix(q, m, max_bytes=1024), ncc_matrix(q, m), atol=1e-6)


def test_out_parameter_is_filled(pair: tuple[np.ndarray, np.ndarray]) -> None:
    q, m = pair
    out = np.zeros((37, 51), np.float32)
    assert ncc_matrix(q, m, out=out) is out
    np.testing.assert_allclose(out, ncc_matrix(q, m))
    with pytest.raises(ValueError, match="out must be float32"):
        ncc_matrix(q, m, out=np.zeros((3, 3), np.float32))


def test_zero_variance_gives_zero_not_nan() -> None:
    q = np.array([[1.0, 1.0, 1.0], [1.0, 2.0, 4.0]])
    m = np.array([[2.0, 2.0, 2.0], [0.0, 1.0, 3.0]])
    s = ncc_matrix(q, m)
    assert np.all(np.isfinite(s))
    assert s[0].tolist() == [0.0, 0.0] and s[1, 0] == 0.0
    assert s[1, 1] == pytest.approx(1.0, abs=1e-6)


def test_descriptor_length_mismatch_names_both() -> None:
    with pytest.raises(ValueError, match="length 3 but map descriptors have 4"):
        ncc_matrix(np.zeros((2, 3)), np.zeros((2, 4)))


def test_nan_descriptor_rejected() -> None:
    q = np.ones((2, 3))
    q[1, 1] = np.nan
    with pytest.raises(ValueError, match="query descriptors contain NaN"):
        ncc_matrix(q, np.ones((2, 3)))


def test_cosine_and_l1_by_hand(pair: tuple[np.ndarray, np.ndarray]) -> None:
    q, m = pair
    ref = (q / np.linalg.norm(q, axis=1, keepdims=True)) @ (
        m / np.linalg.norm(m, axis=1, keepdims=True)
    ).T
    np.testing.assert_allclose(cosine_matrix(q, m), ref, atol=1e-5)
    l1 = np.abs(q[:, None] - m[None]).mean(axis=2)
    np.testing.assert_allclose(l1_distance_matrix(q, m, max_bytes=2048), l1, atol=1e-5)
    np.testing.assert_allclose(l1_matrix(q, m), -l1, atol=1e-5)


def test_metric_by_name_and_typo() -> None:
    q = np.random.default_rng(0).normal(size=(3, 5))
    np.testing.assert_allclose(similarity_matrix(q, q, "ncc"), ncc_matrix(q, q))
    with pytest.raises(KeyError, match="did you mean 'cosine'"):
        similarity_matrix(q, q, "cosin")


def test_ncc_against_matches_matrix(pair: tuple[np.ndarray, np.ndarray]) -> None:
    q, m = pair
    full = ncc_matrix(q, m)
    ms = standardise(m)
    np.testing.assert_allclose(ncc_against(q[3], ms), full[3], atol=1e-6)
    np.testing.assert_allclose(ncc_against(q[:4], ms), full[:4], atol=1e-6)
    idx = np.array([[0, 5, 5], [50, 1, 2]])
    np.testing.assert_allclose(ncc_against(q[3], ms, idx), full[3][idx], atol=1e-6)
    np.testing.assert_allclose(
        ncc_against(q[:2], ms, idx), np.take_along_axis(full[:2], idx, 1), atol=1e-6
    )
    np.testing.assert_allclose(ncc_against(q[:2], ms, idx[0]), full[:2][:, idx[0]], atol=1e-6)
    with pytest.raises(IndexError, match=r"\[0, 51\)"):
        ncc_against(q[0], ms, np.array([51]))


def test_shifted_ncc_recovers_a_delayed_scan() -> None:
    from localizers.sequence.similarity import shifted_ncc_matrix

    rng = np.random.default_rng(0)
    m = rng.normal(size=(6, 3, 64)).astype(np.float32)
    q = np.roll(m, 3, axis=2)  # every return 3 samples later
    plain = shifted_ncc_matrix(q, m, 0)
    np.testing.assert_allclose(plain, ncc_matrix(q.reshape(6, -1), m.reshape(6, -1)), atol=1e-6)
    shifted = shifted_ncc_matrix(q, m, 4)
    assert np.allclose(np.diag(shifted), 1.0, atol=1e-5)
    assert np.diag(plain).max() < 0.5
    per_channel = m.copy()
    for c, d in enumerate((1, 2, 3)):
        per_channel[:, c] = np.roll(m[:, c], d, axis=1)
    pc = shifted_ncc_matrix(per_channel, m, 4, per_channel=True)
    assert np.allclose(np.diag(pc), 1.0, atol=1e-5)
    with pytest.raises(ValueError, match="max_shift"):
        shifted_ncc_matrix(q, m, 40)


def test_l1_blocks_in_cache_give_the_one_broadcast_bit_for_bit() -> None:
    """The cache-sized blocks change where the differences live, not what is summed."""
    from localizers.sequence.similarity import l1_distance_matrix

    rng = np.random.default_rng(5)
    q = rng.normal(size=(37, 515)).astype(np.float32)  # odd sizes: partial edge blocks
    m = rng.normal(size=(101, 515)).astype(np.float32)
    one = np.abs(q[:, None, :] - m[None]).mean(axis=2)
    for max_bytes in (4096, 1 << 16, 1 << 30):
        got = l1_distance_matrix(q, m, max_bytes=max_bytes)
        assert got.dtype == np.float32 and np.array_equal(got.view(np.uint32), one.view(np.uint32))


@pytest.mark.parametrize("dim", [1, 7, 8, 100, 128, 129, 512, 1000])
@pytest.mark.parametrize("n_q", [1, 15, 16, 37])
def test_l1_matrix_is_the_broadcast_mean_bit_for_bit(dim: int, n_q: int) -> None:
    """The vector sum follows numpy's pairwise order: the same bits as ``mean``, whatever
    the length, the number of query rows (block and broadcast paths) and the memory cap."""
    rng = np.random.default_rng(dim * 100 + n_q)
    q = (rng.normal(size=(n_q, dim)) * rng.uniform(0.1, 50.0, size=(n_q, 1))).astype(np.float32)
    m = rng.normal(size=(53, dim)).astype(np.float32)
    ref = np.abs(q[:, None] - m[None]).mean(axis=2)
    for max_bytes in (1024, 64 * 2**10, 2**28):
        got = l1_distance_matrix(q, m, max_bytes=max_bytes)
        assert got.dtype == np.float32 and np.array_equal(got, ref), max_bytes
