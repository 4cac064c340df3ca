"""Particle-filter localizer on synthetic truth: convergence, tracking, kidnapping, 2D, errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy import ndimage

from localizers.base import Estimate
from localizers.descriptors.catalog import Descriptor, get_descriptor
from localizers.particle_filter.filter import ParticleFilterConfig, ParticleFilterLocalizer, Prior
from localizers.particle_filter.map_model import clear_map_models

CHANNELS, SAMPLES = 11, 32
ARRAY_M = 1.52  # array width [m]
GRID_M = 0.05  # texture grid along track [m]
GRID_Y_M = ARRAY_M / CHANNELS / 3  # texture grid across track [m]
MAP_STEP_M = 0.1  # map frame spacing [m]
MAP_LENGTH_M = 60.0
LOOK_N = 30  # scans (6 m) of the far look-alike stretch
KIDNAP_AT = 60  # the scan at which kidnap_run teleports the vehicle


class SyntheticGround:
    """A smooth random subsurface: a few depth wavelets with 2D-correlated amplitudes."""

    def __init__(self, rng: np.random.Generator, length_m: float, corr_m: float = 0.3) -> None:
        n_basis, width_m = 6, 2.6
        shape = (n_basis, int(length_m / GRID_M) + 2, int(width_m / GRID_Y_M) + 2)
        white = rng.standard_normal(shape)
        self.fields = ndimage.gaussian_filter(white, (0, corr_m / GRID_M, corr_m / GRID_Y_M))
        self.fields /= self.fields.std()
        self.width_m = width_m
        z = np.linspace(0.0, 1.0, SAMPLES)
        centres = np.linspace(0.1, 0.9, n_basis)[:, None]
        self.basis = np.exp(-((z - centres) ** 2) / 0.01) * np.cos(
            15 * z + np.arange(n_basis)[:, None]
        )

    def scans(
        self,
        along_m: NDArray,
        lateral_m: float | NDArray = 0.0,
        noise: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> NDArray[np.float32]:
        """Scans ``(n, 11, 32)`` at along-track positions [m] and lateral offsets [m]."""
        along_m = np.asarray(along_m, float)
        lateral = np.broadcast_to(np.asarray(lateral_m, float), along_m.shape)
        offsets = (np.arange(CHANNELS) - (CHANNELS - 1) / 2) * ARRAY_M / CHANNELS
        y = (self.width_m / 2 + lateral[:, None] + offsets) / GRID_Y_M
        x = np.broadcast_to(along_m[:, None] / GRID_M, y.shape)
        coef = np.stack(
            [ndimage.map_coordinates(f, [x.ravel(), y.ravel()], order=1) for f in self.fields]
        ).reshape(len(self.fields), *y.shape)
        out = np.einsum("bnc,bs->ncs", coef, self.basis)
        if noise:
            out = out + noise * rng.standard_normal(out.shape)
        return out.astype(np.float32)


@pytest.fixture(scope="module")
def ground() -> SyntheticGround:
    return SyntheticGround(np.random.default_rng(0), MAP_LENGTH_M + 5.0)


@pytest.fixture(scope="module")
def prior_map(ground: SyntheticGround) -> tuple[NDArray, NDArray]:
    positions = np.arange(0.0, MAP_LENGTH_M, MAP_STEP_M)
    return ground.scans(positions), positions


def drive(
    ground: SyntheticGround,
    steps_m: NDArray,
    start_m: float,
    lateral_m: float = 0.0,
    seed: int = 1,
    odo_scale_std: float = 0.03,
) -> tuple[NDArray, NDArray, NDArray]:
    """A query run: noisy scans, noisy odometry ``(n, 2)``, true positions [m]."""
    rng = np.random.default_rng(seed)
    steps_m = np.asarray(steps_m, float)
    true = start_m + np.concatenate([[0.0], np.cumsum(steps_m[1:])])
    scans = ground.scans(true, lateral_m, noise=0.7, rng=rng)
    odometry = np.zeros((len(true), 2))
    odometry[1:, 0] = steps_m[1:] * (1 + odo_scale_std * rng.standard_normal(len(true) - 1))
    odometry[1:, 1] = 0.01 * rng.standard_normal(len(true) - 1)
    return scans, odometry, true


def make_pf(prior_map, seed: int = 3, **changes) -> ParticleFilterLocalizer:
    cfg = ParticleFilterConfig(n_particles=800, **changes)
    scans, positions = prior_map
    return ParticleFilterLocalizer(scans, positions, cfg, rng=np.random.default_rng(seed))


def errors(estimates: list[Estimate], true: NDArray) -> NDArray:
    return np.abs(np.array([e.position for e in estimates]) - true)


# ----------------------------------------------------------------------------- behaviour


def test_converges_from_global_start(ground, prior_map) -> None:
    scans, odo, true = drive(ground, np.full(120, 0.15), start_m=20.0)
    pf = make_pf(prior_map)
    pf.reset()
    assert pf.particles[:, 0].std() > 10.0  # starts spread over the map
    est = pf.localize(scans, odo)
    err = errors(est, true)
    assert err[15:].max() < 0.3
    assert np.median(err[15:]) < 0.1
    assert all(e.confident for e in est[40:])  # confident once one tight mode dominates
    assert not any(e.reinitialised for e in est)


def test_tracks_through_speed_changes(ground, prior_map) -> None:
    steps = np.concatenate([np.full(60, 0.08), np.full(60, 0.3), np.full(60, 0.04)])
    steps *= 1 + 0.2 * np.sin(np.arange(len(steps)) / 7)
    scans, odo, true = drive(ground, steps, start_m=3.0, odo_scale_std=0.05)
    est = make_pf(prior_map).localize(scans, odo)
    err = errors(est, true)
    assert err[15:].max() < 0.3
    assert np.median(err[15:]) < 0.1


def kidnap_run(ground) -> tuple[NDArray, NDArray, NDArray]:
    """60 scans from 5 m, a teleport 18 m ahead at scan 60, then 125 scans (25 m) from 35 m."""
    scans_a, odo_a, true_a = drive(ground, np.full(KIDNAP_AT, 0.2), start_m=5.0, seed=1)
    scans_b, odo_b, true_b = drive(ground, np.full(125, 0.2), start_m=35.0, seed=2)
    scans = np.concatenate([scans_a, scans_b])
    odo = np.concatenate([odo_a, odo_b])
    odo[KIDNAP_AT] = odo_a[-1]  # odometry does not see the teleport
    return scans, odo, np.concatenate([true_a, true_b])


def test_recovers_from_kidnapping(ground, prior_map) -> None:
    scans, odo, true = kidnap_run(ground)
    est = make_pf(prior_map).localize(scans, odo)
    err = errors(est, true)
    assert err[20:KIDNAP_AT].max() < 0.3
    assert err[KIDNAP_AT] > 15.0  # kidnapped
    # Recovered: injection waits for a persistent drop, the injected particles
    # carry only the jump prior (kidnap_rate_per_m x distance) and the far mode
    # must outweigh the whole drift region over one correlation length before
    # the estimate jumps; the tempered evidence then tightens it. Over seven
    # generator seeds the last scan off by more than 0.3 m was 107-168 (93-126
    # with informative_switch = 0: the kidnapped place then keeps losing weight
    # instead of turning "uninformative").
    assert err[175:].max() < 0.3
    # it is the random-particle injection of augmented MCL that recovers
    lost = errors(make_pf(prior_map, max_injection=0.0).localize(scans, odo), true)
    assert lost[KIDNAP_AT + 50 :].min() > 5.0


def test_estimates_lateral_offset_in_2d(ground, prior_map) -> None:
    scans, odo, true = drive(ground, np.full(100, 0.15), start_m=10.0, lateral_m=0.3)
    est = make_pf(prior_map, mode="2d").localize(scans, odo)
    err = errors(est, true)
    lateral = np.array([e.lateral for e in est])
    assert err[20:].max() < 0.3
    assert np.abs(lateral[20:] - 0.3).max() < 0.12
    assert est[-1].covariance.shape == (2, 2)


def test_history_of_several_scans_converges(ground, prior_map) -> None:
    scans, odo, true = drive(ground, np.full(80, 0.12), start_m=30.0)
    est = make_pf(prior_map, history=4).localize(scans, odo)
    assert errors(est, true)[15:].max() < 0.3


def test_prior_start(ground, prior_map) -> None:
    scans, odo, true = drive(ground, np.full(40, 0.15), start_m=25.0)
    pf = make_pf(prior_map)
    pf.prior = Prior(position_m=25.5, std_m=1.0)
    pf.reset()
    assert np.abs(pf.particles[:, 0] - 25.5).max() < 6.0
    est = pf.localize(scans, odo)
    assert errors(est, true)[8:].max() < 0.3  # 0.15-0.21 m over five generator seeds


def test_mean_estimator_and_estimate_fields(ground, prior_map) -> None:
    scans, odo, true = drive(ground, np.full(40, 0.15), start_m=12.0)
    pf = make_pf(prior_map, estimator="mean", n_candidates=3)
    est = pf.localize(scans, odo)[-1]
    assert abs(est.position - true[-1]) < 0.3
    assert est.candidates[0] == est.index and len(est.candidates) == 3
    assert abs(prior_map[1][est.index] - est.position) <= MAP_STEP_M / 2 + 1e-9
    assert 1.0 <= est.ess <= 800.0
    assert est.covariance.shape == (1, 1) and est.lateral is None
    np.testing.assert_allclose(pf.weights.sum(), 1.0)


def test_descriptor_by_name_or_instance(ground) -> None:
    positions = np.arange(0.0, 20.0, MAP_STEP_M)
    map_scans = ground.scans(positions)
    scans, odo, true = drive(ground, np.full(40, 0.15), start_m=8.0)
    by_name = ParticleFilterLocalizer(
        map_scans,
        positions,
        ParticleFilterConfig(n_particles=300, descriptor="gprHOG"),
        rng=np.random.default_rng(0),
    )
    assert by_name.descriptor_shape == (get_descriptor("gprHOG").dim((CHANNELS, SAMPLES)),)
    by_instance = ParticleFilterLocalizer(
        map_scans,
        positions,
        ParticleFilterConfig(n_particles=300),
        rng=np.random.default_rng(0),
        descriptor=get_descriptor("raw", image_shape=(11, 16)),
    )
    assert by_instance.descriptor_shape == (11 * 16,)
    assert errors(by_instance.localize(scans, odo), true)[15:].max() < 0.3


def test_lossy_projection_still_converges_and_recovers(ground, prior_map) -> None:
    """Projected NCC on every update, with a subspace that drops a quarter of the map energy."""
    lossy = {"projection_dim": 8, "exact_max_frames": 0}
    scans, odo, true = drive(ground, np.full(120, 0.15), start_m=20.0)
    pf = make_pf(prior_map, **lossy)
    assert pf.matcher.basis.shape[1] == 8 and pf.matcher.energy < 0.8
    est = pf.localize(scans, odo)
    assert pf.matcher.last_projected
    err = errors(est, true)
    assert err[15:].max() < 0.3
    assert np.median(err[15:]) < 0.1
    scans_a, odo_a, true_a = drive(ground, np.full(100, 0.2), start_m=5.0, seed=1)
    scans_b, odo_b, true_b = drive(ground, np.full(100, 0.2), start_m=40.0, seed=2)
    odo = np.concatenate([odo_a, odo_b])
    odo[100] = odo_a[99]
    est = make_pf(prior_map, **lossy).localize(np.concatenate([scans_a, scans_b]), odo)
    err = errors(est, np.concatenate([true_a, true_b]))
    assert err[20:100].max() < 0.3
    # Recovery within 80 scans (134-169 over generator seeds 3-6): the kidnap
    # hypothesis carries only the jump prior, and with 8 dimensions the evidence
    # per frame is weaker (the background is standardised in the same subspace).
    assert err[180:].max() < 0.3
    # Injected particles draw a fresh odometry scale (1 +- 1 %); the re-localised
    # mode settles its scale over a few metres, so allow 0.15 m on average here.
    assert err[180:].mean() < 0.15


def test_projection_while_spread_exact_once_converged(ground, prior_map) -> None:
    # 60 scans: with outlier_prob 0.5 a wrong place loses at most log 2 nats per
    # independent frame, so the cloud collapses (resamples) later than before
    scans, odo, true = drive(ground, np.full(60, 0.15), start_m=20.0)
    pf = make_pf(prior_map)
    assert 0 < pf.matcher.basis.shape[1] <= 128 and pf.matcher.energy > 0.99
    used = []
    for scan, o in zip(scans, odo, strict=True):
        pf.update(scan, o)
        used.append(pf.matcher.last_projected)
    assert used[0] and not any(used[-10:])
    exact = make_pf(prior_map, projection_dim=0)
    assert exact.matcher.basis is None
    assert errors(exact.localize(scans, odo), true)[15:].max() < 0.3


# ----------------------------------------------------------------------------- contracts


def test_batch_equals_stream_and_same_seed_same_result(ground, prior_map) -> None:
    scans, odo, _ = drive(ground, np.full(30, 0.15), start_m=15.0)
    batch = make_pf(prior_map, seed=9).localize(scans, odo)
    pf = make_pf(prior_map, seed=9)
    pf.reset()
    stream = [pf.update(s, o) for s, o in zip(scans, odo, strict=True)]
    assert [e.position for e in batch] == [e.position for e in stream]
    other = make_pf(prior_map, seed=9).localize(scans, odo)
    assert [e.position for e in batch] == [e.position for e in other]


def test_filters_on_one_map_share_its_model_and_compute_the_same(ground, prior_map) -> None:
    """The memoised map model (map_model): a second filter on the same scans, descriptor,
    mode and projection reads the first one's read-only arrays, and its estimates are
    exactly those of a filter built from nothing; another mode, projection or map does not."""
    scans, odo, _ = drive(ground, np.full(30, 0.15), start_m=15.0)
    clear_map_models()
    first = make_pf(prior_map, seed=9)
    second = make_pf(prior_map, seed=9)
    assert second.matcher.map_desc is first.matcher.map_desc
    assert not second.matcher.map_desc.flags.writeable
    assert second.correlation_length_m == first.correlation_length_m
    shared = [e.position for e in second.localize(scans, odo)]
    clear_map_models()
    alone = [e.position for e in make_pf(prior_map, seed=9).localize(scans, odo)]
    assert shared == alone
    assert make_pf(prior_map, mode="2d").matcher.map_desc is not first.matcher.map_desc
    assert make_pf(prior_map, projection_dim=8).matcher.basis.shape[1] == 8
    other_map = (prior_map[0] + 0.0, prior_map[1])
    other_map[0][0, 0, 0] += 1.0  # one sample differs: another map
    moved = ParticleFilterLocalizer(
        *other_map, ParticleFilterConfig(), rng=np.random.default_rng(0)
    )
    assert not np.array_equal(moved.matcher.map_desc, first.matcher.map_desc)


def test_nan_or_constant_input_is_flagged_and_does_not_move_the_filter(ground, prior_map) -> None:
    scans, odo, _ = drive(ground, np.full(10, 0.15), start_m=15.0)
    pf = make_pf(prior_map)
    pf.localize(scans, odo)
    before = pf.particles.copy()
    bad = np.full(pf.descriptor_shape, np.nan, np.float32)
    est = pf.update_descriptor(bad, np.zeros(2))
    assert est.scan_rejected == "non-finite" and not est.reinitialised
    assert np.isfinite(est.position) and np.all(np.isfinite(pf.weights))
    # motion only, with zero odometry: the particles move by the floor noise alone
    assert np.abs(pf.particles[:, 0] - before[:, 0]).max() < 0.1
    for scan, reason in [
        (np.full((CHANNELS, SAMPLES), np.nan, np.float32), "non-finite"),
        (np.zeros((CHANNELS, SAMPLES), np.float32), "constant"),
    ]:
        est = pf.update(scan, np.zeros(2))
        assert est.scan_rejected == reason and not est.reinitialised
        assert np.isfinite(est.position)
    after = pf.update(scans[0], odo[1])
    assert after.scan_rejected is None and np.isfinite(after.position)


def test_all_zero_likelihoods_reinitialise(ground, prior_map) -> None:
    """At the smallest temperature every likelihood underflows to exactly zero."""
    scans, odo, _ = drive(ground, np.full(5, 0.15), start_m=15.0)
    pf = make_pf(prior_map, likelihood="temperature", temperature=5e-324)
    est = pf.localize(scans, odo)
    assert all(e.reinitialised for e in est)
    assert all(np.isfinite(e.position) and np.isfinite(e.ess) for e in est)


def test_sharp_likelihood_never_gives_nan(ground, prior_map) -> None:
    """Tiny (but representable) temperatures underflow in linear space, not in logs."""
    scans, odo, _ = drive(ground, np.full(30, 0.15), start_m=15.0)
    est = make_pf(prior_map, likelihood="temperature", temperature=1e-6).localize(scans, odo)
    assert all(np.isfinite(e.position) and not e.reinitialised for e in est)


def test_constant_scan_is_handled(prior_map) -> None:
    pf = make_pf(prior_map)
    est = pf.update(np.ones((CHANNELS, SAMPLES), np.float32), np.zeros(2))
    assert np.isfinite(est.position) and np.isfinite(est.score)


@pytest.mark.parametrize("odometry", [np.zeros(3), np.zeros((1, 2)), np.array([np.nan, 0.0])])
def test_bad_odometry_raises(prior_map, odometry) -> None:
    pf = make_pf(prior_map)
    scan = prior_map[0][0]
    with pytest.raises(ValueError, match="odometry must"):
        pf.update(scan, odometry)
    with pytest.raises(ValueError, match="odometry must"):
        pf.update_descriptor(np.zeros(pf.descriptor_shape, np.float32), odometry)


def test_missing_or_mis_shaped_inputs_raise(prior_map) -> None:
    pf = make_pf(prior_map)
    scans = prior_map[0][:4]
    with pytest.raises(ValueError, match="needs odometry"):
        pf.update(scans[0])
    with pytest.raises(ValueError, match=r"odometry must have shape \(4, 2\)"):
        pf.localize(scans, np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"odometry must be finite.*row 0"):
        pf.localize(scans, np.full((4, 2), np.nan))
    with pytest.raises(ValueError, match="query scan has shape"):
        pf.update(scans[0][:, :-1], np.zeros(2))
    with pytest.raises(ValueError, match="query descriptor has shape"):
        pf.update_descriptor(np.zeros(7, np.float32), np.zeros(2))


def test_bad_map_and_arguments_raise(prior_map) -> None:
    scans, positions = prior_map
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="strictly increasing"):
        ParticleFilterLocalizer(scans, positions[::-1], rng=rng)
    with pytest.raises(ValueError, match="map positions must have shape"):
        ParticleFilterLocalizer(scans, positions[:-1], rng=rng)
    with pytest.raises(ValueError, match="map scans must be"):
        ParticleFilterLocalizer(scans[0], positions, rng=rng)
    with pytest.raises(TypeError, match=r"rng must be a numpy\.random\.Generator"):
        ParticleFilterLocalizer(scans, positions, rng=np.random.RandomState(0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="max_lateral_m"):
        ParticleFilterLocalizer(
            scans, positions, ParticleFilterConfig(mode="2d", max_lateral_m=1.4), rng=rng
        )
    with pytest.raises(KeyError, match="unknown descriptor"):
        ParticleFilterLocalizer(scans, positions, ParticleFilterConfig(descriptor="rwa"), rng=rng)


class _NotADescriptor:
    def extract(self, scans: NDArray) -> NDArray:
        return np.zeros((len(scans), 3), np.float32)


def test_descriptor_type_is_checked(prior_map) -> None:
    with pytest.raises(TypeError, match="descriptor must be a Descriptor"):
        ParticleFilterLocalizer(
            *prior_map, rng=np.random.default_rng(0), descriptor=_NotADescriptor()
        )  # type: ignore[arg-type]
    assert issubclass(type(get_descriptor("raw")), Descriptor)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"n_particles": 1}, "n_particles"),
        ({"mode": "3d"}, "mode"),
        ({"temperature": 0.0}, "temperature"),
        ({"resample_threshold": 1.5}, "resample_threshold"),
        ({"alpha_slow": 0.2, "alpha_fast": 0.1}, "alpha_slow"),
        ({"resampler": "best"}, "resampler"),
        ({"max_injection": -0.1}, "max_injection"),
        ({"motion_noise_frac": -1.0}, "motion_noise_frac"),
        ({"history": 0}, "history"),
        ({"projection_dim": -1}, "projection_dim"),
        ({"projection_dim": 2.5}, "projection_dim"),
        ({"exact_max_frames": True}, "exact_max_frames"),
        ({"temperature": float("inf")}, "temperature"),
        ({"motion_noise_frac": float("inf")}, "motion_noise_frac"),
        ({"motion_noise_floor_m": float("nan")}, "motion_noise_floor_m"),
        ({"n_particles": 2.5}, "n_particles"),
        ({"n_particles": "100"}, "n_particles"),
        ({"max_lateral_m": float("inf")}, "max_lateral_m"),
        ({"outlier_prob": 0.0}, "outlier_prob"),
        ({"max_log_lr": float("inf")}, "max_log_lr"),
        ({"snr_init": 9.0}, "snr_init"),
        ({"likelihood": "exact"}, "likelihood"),
        ({"injection_log_penalty": -1.0}, "injection_log_penalty"),
        ({"kidnap_rate_per_m": -0.01}, "kidnap_rate_per_m"),
        ({"drift_bound_frac": float("inf")}, "drift_bound_frac"),
        ({"confirm_lengths": -1.0}, "confirm_lengths"),
        ({"lost_fast_rate": 0.0}, "lost_fast_rate"),
        ({"reference_snr_weights": 1}, "reference_snr_weights"),
        ({"informative_switch": 0.6}, "informative_switch"),
        ({"informative_switch": float("nan")}, "informative_switch"),
    ],
)
def test_config_validation(changes: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        ParticleFilterConfig(**changes)


def test_config_from_dict() -> None:
    cfg = ParticleFilterConfig.from_dict({"n_particles": 100, "mode": "2d"})
    assert cfg == dataclasses.replace(ParticleFilterConfig(), n_particles=100, mode="2d")
    assert cfg.alpha_slow == 0.001 and cfg.alpha_fast == 0.1
    with pytest.raises(ValueError, match="unknown key 'temprature'"):
        ParticleFilterConfig.from_dict({"temprature": 0.1})
    with pytest.raises(TypeError, match="needs a mapping"):
        ParticleFilterConfig.from_dict([("n_particles", 3)])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="std_m"):
        Prior(position_m=1.0, std_m=0.0)
    with pytest.raises(ValueError, match="std_m must be finite"):
        Prior(position_m=1.0, std_m=float("inf"))
    with pytest.raises(ValueError, match="lateral_std_m"):
        Prior(position_m=1.0, std_m=1.0, lateral_std_m=float("nan"))
    with pytest.raises(ValueError, match="position_m"):
        Prior(position_m=float("inf"), std_m=1.0)


def test_2d_shift_similarity_matches_brute_force(prior_map) -> None:
    """Shift k pairs query channel c with map channel c + k; mean NCC over the overlap."""
    pf = make_pf(prior_map, mode="2d", max_lateral_m=0.3)
    frames = pf.matcher.map_desc[100:104]
    query = pf.matcher.map_desc[[200, 300]]  # two lags
    got = pf.matcher.match(frames, query)  # (4, 2, 2K+1)
    k_max = pf._max_shift
    assert got.shape == (4, 2, 2 * k_max + 1)
    for t in range(4):
        for lag in range(2):
            for k in range(-k_max, k_max + 1):
                pairs = [(c + k, c) for c in range(CHANNELS) if 0 <= c + k < CHANNELS]
                want = np.mean([frames[t, cm] @ query[lag, cq] for cm, cq in pairs])
                assert got[t, lag, k + k_max] == pytest.approx(want, abs=1e-5)


def look_alike_run(ground, prior_map):
    """A run started at the truth whose scans 60-89 (6 m) come from a place 30 m ahead.

    Without the odometry-consistency prior (pf2's filter) the estimate jumps there:
    12.6x the bound of 2 m + 2 % of the distance driven.
    """
    scans, odo, true = drive(ground, np.full(160, 0.2), start_m=5.0, seed=4)
    elsewhere, _, _ = drive(ground, np.full(LOOK_N, 0.2), start_m=true[60] + 30.0, seed=5)
    scans[60 : 60 + LOOK_N] = elsewhere
    return scans, odo, true


def test_a_far_look_alike_for_a_while_does_not_move_the_estimate(ground, prior_map) -> None:
    scans, odo, true = look_alike_run(ground, prior_map)
    pf = make_pf(prior_map)
    pf.prior = Prior(position_m=5.0, std_m=0.5)
    est = pf.localize(scans, odo)
    err = errors(est, true)
    driven = np.cumsum(np.abs(odo[:, 0]))
    assert np.all(err <= 2.0 + 0.02 * driven)  # never beyond the odometry bound
    assert not any(e.confident and x > 5.0 for e, x in zip(est, err, strict=True))
    assert err[100:].max() < 0.3  # and back on the truth afterwards


def test_kidnap_recovers_with_no_false_fix_before(ground, prior_map) -> None:
    scans, odo, true = kidnap_run(ground)
    est = make_pf(prior_map).localize(scans, odo)
    err = errors(est, true)
    conf = np.array([e.confident for e in est])
    fixed = np.flatnonzero(conf[KIDNAP_AT:] & (err[KIDNAP_AT:] <= 2.0))
    # recovered (48-109 scans after the jump over seven generator seeds)
    assert len(fixed) and fixed[0] < 115
    after = slice(KIDNAP_AT, KIDNAP_AT + fixed[0])
    assert not np.any(conf[after] & (err[after] > 5.0))


def test_uninformative_stretch_is_recognised_and_never_confident(ground, prior_map) -> None:
    """Scans 60-179 (24 m) come from unrelated ground: no place looks right.

    The weighted "informative" probability must fall below one half during the stretch
    (no fix is claimed then), come back above 0.9 on the mapped ground, and the
    estimate must stay within the odometry bound throughout.
    """
    scans, odo, true = drive(ground, np.full(240, 0.2), start_m=5.0, seed=4)
    other = SyntheticGround(np.random.default_rng(9), MAP_LENGTH_M + 5.0)
    scans[60:180] = other.scans(true[60:180], noise=0.7, rng=np.random.default_rng(6))
    pf = make_pf(prior_map)  # the default: informative_switch = 0.1
    pf.prior = Prior(position_m=5.0, std_m=0.5)
    est = pf.localize(scans, odo)
    p = np.array([e.diagnostics["informative"] for e in est])
    conf = np.array([e.confident for e in est])
    err = errors(est, true)
    assert p[20:60].min() > 0.9 and p[220:].min() > 0.9  # informative on the map's ground
    assert np.median(p[100:180]) < 0.5  # ... not on the unrelated ground
    assert not np.any(conf & (p < 0.5))
    assert np.all(err <= 2.0 + 0.02 * np.cumsum(np.abs(odo[:, 0])))
    assert conf[220:].all() and err[220:].max() < 0.3
    off = make_pf(prior_map, informative_switch=0.0)  # off: the scans are always informative
    off.prior = Prior(position_m=5.0, std_m=0.5)
    assert min(e.diagnostics["informative"] for e in off.localize(scans, odo)) > 0.999


def test_every_place_is_informative_until_the_first_fix(ground, prior_map) -> None:
    """From an unknown start no place may explain its scans away as "uninformative".

    The two-state model (``informative_switch``) protects a fix; before the first
    one it would only let wrong places keep their weight and slow the search.
    """
    scans, odo, true = drive(ground, np.full(120, 0.15), start_m=20.0)
    est = make_pf(prior_map).localize(scans, odo)
    first = next(i for i, e in enumerate(est) if e.confident)
    p = np.array([e.diagnostics["informative"] for e in est])
    # one frame's update from 1 each time (0.98); letting the places keep their
    # state before the fix gave a minimum of 0.83-0.86 (three generator seeds)
    assert p[:first].min() > 0.95
    assert errors(est, true)[first] < 0.3


def test_more_looks_before_the_first_fix_find_the_place_sooner(ground, prior_map) -> None:
    """``looks_before_fix`` scales the evidence a frame carries until the first fix: from
    the same global start and the same scans, two looks find the place sooner than one and
    both end at the truth; from a start prior (a fix from the start) nothing changes, bit for
    bit. The default stays one look."""
    assert ParticleFilterConfig().looks_before_fix == 1.0
    scans, odo, true = drive(ground, np.full(80, 0.15), start_m=20.0)
    weights, final, first, tracked = {}, {}, {}, {}
    for looks in (1.0, 2.0):
        est = make_pf(prior_map, seed=9, looks_before_fix=looks).localize(scans, odo)
        weights[looks] = np.array([e.mode_weight for e in est])
        final[looks] = abs(est[-1].position - true[-1])
        first[looks] = next(i for i, e in enumerate(est) if e.confident)
        pf = make_pf(prior_map, seed=9, looks_before_fix=looks)
        pf.set_start(np.random.default_rng(4), float(true[0]), 1.0)
        tracked[looks] = [e.position for e in pf.localize(scans, odo)]
    assert weights[2.0][5:20].mean() > weights[1.0][5:20].mean()  # 0.78 against 0.42
    assert first[2.0] < first[1.0]  # 13 against 23 scans
    assert max(final.values()) < 1.0
    assert tracked[1.0] == tracked[2.0]
