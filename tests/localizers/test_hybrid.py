"""Hybrid localizer on synthetic truth: kidnap recovery, no teleport, one row per frame, faces."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy import ndimage

from lgpr_common import ConfigError, ConfigTypeError, UnknownNameError
from localizers import HybridConfig, HybridLocalizer, ParticleFilterConfig, ParticleFilterLocalizer
from localizers.hybrid.config import HYBRID_FILTER, hybrid_filter
from localizers.particle_filter.births import Births, prior_log_weights
from localizers.particle_filter.filter import MODE_INTERVAL_WEIGHT
from localizers.particle_filter.measurement import MapMatcher, fit_projection
from localizers.registry import LocalizerSettings, build_localizer
from localizers.sequence.matching import SequenceMatchConfig

CHANNELS, SAMPLES = 4, 24
MAP_STEP_M = 0.2  # map frame spacing [m]
MAP_LENGTH_M = 120.0
STEP_M = 0.2  # distance per query scan [m]
KIDNAP_AT = 80  # the scan at which the kidnapped run teleports
N_PARTICLES = 600


def ground_scans(rng: np.random.Generator, length_m: float) -> tuple[NDArray, NDArray]:
    """A smooth random subsurface sampled every 0.05 m: ``(n, CHANNELS, SAMPLES)`` and positions."""
    grid = np.arange(0.0, length_m, 0.05)
    white = rng.standard_normal((len(grid), CHANNELS, SAMPLES))
    field = ndimage.gaussian_filter(white, (8.0, 0.7, 1.5))  # ~0.4 m along track
    return (field / field.std()).astype(np.float32), grid


@pytest.fixture(scope="module")
def world() -> dict[str, NDArray]:
    rng = np.random.default_rng(0)
    scans, grid = ground_scans(rng, MAP_LENGTH_M + 5.0)
    positions = np.arange(0.0, MAP_LENGTH_M, MAP_STEP_M)
    at = np.searchsorted(grid, positions)
    return {"scans": scans, "grid": grid, "map": scans[at], "positions": positions}


def drive(world, start_m: float, n: int, seed: int) -> tuple[NDArray, NDArray, NDArray]:
    """Noisy scans, odometry ``(n, 2)`` (1 % scale noise) and true positions [m] of a run."""
    rng = np.random.default_rng(seed)
    true = start_m + STEP_M * np.arange(n)
    at = np.searchsorted(world["grid"], true)
    scans = world["scans"][at] + 0.6 * rng.standard_normal((n, CHANNELS, SAMPLES))
    odo = np.zeros((n, 2))
    odo[1:, 0] = STEP_M * (1 + 0.01 * rng.standard_normal(n - 1))
    return scans.astype(np.float32), odo, true


def kidnapped(world) -> tuple[NDArray, NDArray, NDArray]:
    """80 scans from 10 m, then a teleport to 70 m (the odometry does not see it), 120 scans."""
    a, odo_a, true_a = drive(world, 10.0, KIDNAP_AT, seed=1)
    b, odo_b, true_b = drive(world, 70.0, 120, seed=2)
    odo_b[0] = odo_a[-1]
    return np.concatenate([a, b]), np.concatenate([odo_a, odo_b]), np.concatenate([true_a, true_b])


def make(world, seed: int = 3, **changes) -> HybridLocalizer:
    cfg = HybridConfig(particle_filter=hybrid_filter(n_particles=N_PARTICLES), **changes)
    return HybridLocalizer(world["map"], world["positions"], cfg, rng=np.random.default_rng(seed))


def run(loc, scans, odo, start_m: float | None) -> tuple[NDArray, NDArray, list]:
    loc.set_start(np.random.default_rng(7), start_m, None if start_m is None else 1.0)
    est = loc.localize(scans, odo)
    return np.array([e.position for e in est]), np.array([e.confident for e in est]), est


def recovered_after(pos, conf, true, at: int) -> int | None:
    """Scans from ``at`` to the first confident estimate within 2 m."""
    ok = np.flatnonzero(conf[at:] & (np.abs(pos[at:] - true[at:]) <= 2.0))
    return int(ok[0]) if len(ok) else None


# ----------------------------------------------------------------------------- behaviour


def test_recovers_from_kidnapping_where_the_filter_alone_does_not(world) -> None:
    scans, odo, true = kidnapped(world)
    pos, conf, _ = run(make(world), scans, odo, 10.0)
    assert np.abs(pos[20:KIDNAP_AT] - true[20:KIDNAP_AT]).max() < 1.0  # tracked first
    hybrid = recovered_after(pos, conf, true, KIDNAP_AT)
    assert hybrid is not None and hybrid <= 25  # 23 over six generator seeds
    pf = ParticleFilterLocalizer(
        world["map"],
        world["positions"],
        ParticleFilterConfig(n_particles=N_PARTICLES),
        rng=np.random.default_rng(3),
    )
    pf_pos, pf_conf, _ = run(pf, scans, odo, 10.0)
    alone = recovered_after(pf_pos, pf_conf, true, KIDNAP_AT)
    assert alone is None or alone > 40  # 55-111 or never over the same six
    # no confident wrong fix on the way, beyond the frame or two it takes to notice
    wrong = conf[KIDNAP_AT:] & (np.abs(pos - true)[KIDNAP_AT:] > 5.0)
    assert not wrong[3:].any()


def test_the_sharper_filter_inside_the_hybrid_recovers_sooner_with_no_wrong_fix(world) -> None:
    """HYBRID_FILTER against the plain filter's evidence model (outlier 0.5, cap 2, persist 1)."""
    scans, odo, true = kidnapped(world)
    plain = HybridConfig(
        particle_filter=ParticleFilterConfig(n_particles=N_PARTICLES), birth_mass=0.3
    )
    frames = {}
    for name, cfg in (("hybrid", make(world).config), ("plain evidence", plain)):
        loc = HybridLocalizer(world["map"], world["positions"], cfg, rng=np.random.default_rng(3))
        pos, conf, _ = run(loc, scans, odo, 10.0)
        frames[name] = recovered_after(pos, conf, true, KIDNAP_AT)
        wrong = conf[KIDNAP_AT:] & (np.abs(pos - true)[KIDNAP_AT:] > 5.0)
        assert not wrong[3:].any(), name
    assert frames["plain evidence"] is not None and frames["hybrid"] is not None
    assert frames["hybrid"] <= frames["plain evidence"] - 5  # 23 against 30, six seeds


def test_interval_scale_rescales_only_the_tracked_modes_interval(world) -> None:
    """Same run, same bits but the spread: ``std_m`` and the mode's interval scale about
    the estimate; a whole-cloud interval (the mode under 95 % of the weight) does not."""
    scans, odo, _ = kidnapped(world)
    _, _, one = run(make(world, interval_scale=1.0), scans, odo, 10.0)
    _, _, half = run(make(world, interval_scale=0.5), scans, odo, 10.0)
    scaled = 0
    for a, b in zip(one, half, strict=True):
        for field in ("index", "position", "confident", "mode_weight", "diagnostics"):
            assert getattr(a, field) == getattr(b, field), field
        assert np.array_equal(a.candidates, b.candidates)
        assert np.array_equal(a.covariance, b.covariance)
        assert b.std_m == pytest.approx(0.5 * a.std_m)
        (lo1, hi1), (lo2, hi2), p = a.interval_m, b.interval_m, a.position
        if a.mode_weight >= MODE_INTERVAL_WEIGHT:
            scaled += 1
            assert (lo2 - p, hi2 - p) == pytest.approx((0.5 * (lo1 - p), 0.5 * (hi1 - p)))
        else:
            assert (lo2, hi2) == (lo1, hi1)
    assert 0 < scaled < len(one)  # both kinds of frame occur on this run
    # The "mean" estimator's "mode" is the whole cloud: nothing is rescaled.
    mean_filter = hybrid_filter(n_particles=N_PARTICLES, estimator="mean")
    spreads = []
    for scale in (1.0, 0.5):
        cfg = HybridConfig(particle_filter=mean_filter, interval_scale=scale)
        loc = HybridLocalizer(world["map"], world["positions"], cfg, rng=np.random.default_rng(3))
        _, _, est = run(loc, scans[:60], odo[:60], 10.0)
        spreads.append([(e.interval_m, e.std_m) for e in est])
    assert spreads[0] == spreads[1]


def test_the_hybrids_filter_defaults_survive_partial_configs(world) -> None:
    assert HybridConfig().particle_filter == hybrid_filter()
    from_dict = HybridConfig.from_dict({"particle_filter": {"n_particles": 300}})
    assert from_dict.particle_filter == hybrid_filter(n_particles=300)
    for key, value in HYBRID_FILTER.items():
        assert getattr(from_dict.particle_filter, key) == value
        assert getattr(ParticleFilterConfig(), key) != value  # the plain filter is unchanged
    assert HybridConfig.from_dict(from_dict.to_dict()) == from_dict
    hyb = make(world)
    length = hyb.filter.correlation_length_m
    assert hyb.filter.tracker.persist_m == pytest.approx(0.5 * length)
    plain = ParticleFilterLocalizer(
        world["map"],
        world["positions"],
        ParticleFilterConfig(n_particles=50),
        rng=np.random.default_rng(0),
    )
    assert plain.tracker.persist_m == pytest.approx(plain.correlation_length_m)


def test_one_wrong_distinct_candidate_never_moves_the_estimate(world, monkeypatch) -> None:
    scans, odo, true = drive(world, 10.0, 140, seed=4)
    hyb = make(world)
    push = hyb.matcher.push
    wrong = int(np.searchsorted(world["positions"], 90.0))
    calls = {"n": 0}

    def lying_push(row):  # frame 60: a perfectly distinct line at 90 m, never again
        idx, scores, speeds, dist = push(row)
        calls["n"] += 1
        if calls["n"] == 60:
            idx = np.full_like(idx, wrong)
            idx[1:] = wrong + 10 * np.arange(1, len(idx))
            return idx, np.sort(scores)[::-1] + 1.0, np.ones_like(speeds), 1.0
        return idx, scores, speeds, dist

    monkeypatch.setattr(hyb.matcher, "push", lying_push)
    pos, conf, est = run(hyb, scans, odo, 10.0)
    assert est[59].diagnostics["born"] > 0.01  # the lie was believed enough to place particles
    assert np.abs(pos - true)[20:].max() < 1.0  # ... but the estimate never went there
    assert not conf[59]  # the challenged estimate was not called confident meanwhile
    assert conf[100:].all()


def line_ahead(hyb: HybridLocalizer, positions: NDArray, true: NDArray, speed: float):
    """A matcher ``push`` that lies every frame: a distinct line (trust 0.9) 30 m ahead of
    the truth, moving with it at ``speed`` map frames per query frame."""
    push = hyb.matcher.push

    def lying_push(row):
        idx, scores, speeds, _ = push(row)
        j = int(np.searchsorted(positions, true[hyb.matcher.count - 1] + 30.0))
        idx = j + 10 * np.arange(len(idx))
        return idx, np.sort(scores)[::-1], np.full_like(speeds, speed), 0.9

    return lying_push


def test_a_persistently_wrong_candidate_does_not_win_against_the_scans(world, monkeypatch) -> None:
    scans, odo, true = drive(world, 10.0, 140, seed=5)
    hyb = make(world)
    monkeypatch.setattr(hyb.matcher, "push", line_ahead(hyb, world["positions"], true, 1.0))
    pos, _, est = run(hyb, scans, odo, 10.0)
    assert max(e.diagnostics["born"] for e in est) > 0.01
    assert np.abs(pos - true)[20:].max() < 1.0


@pytest.mark.parametrize("step_m", [0.1, 0.4])  # kappa = ds / L below and above 1 / dl
def test_a_repeated_line_votes_once_per_window_or_correlation_length(
    world, monkeypatch, step_m: float
) -> None:
    """A line re-proposed every frame adds ``trust x birth_mass x min(kappa, 1 / dl)``
    per frame: one vote per correlation length of driving or per window, the longer."""
    n = 60
    rng = np.random.default_rng(13)
    true = 10.0 + step_m * np.arange(n)
    scans = world["scans"][np.searchsorted(world["grid"], true)]
    scans = (scans + 0.6 * rng.standard_normal(scans.shape)).astype(np.float32)
    odo = np.zeros((n, 2))
    odo[1:, 0] = step_m
    hyb = make(world)
    inject, masses = hyb.filter._resample_and_inject, []
    lying_push = line_ahead(hyb, world["positions"], true, step_m / MAP_STEP_M)

    def recording_inject(births=None):
        if births is not None:
            masses.append(births.mass)
        inject(births)

    monkeypatch.setattr(hyb.matcher, "push", lying_push)
    monkeypatch.setattr(hyb.filter, "_resample_and_inject", recording_inject)
    run(hyb, scans, odo, 10.0)
    kappa = step_m / hyb.filter.correlation_length_m
    share = min(kappa, 1.0 / hyb.config.sequence.dl)
    assert len(masses) > 20
    assert masses == pytest.approx([0.9 * hyb.config.birth_mass * share] * len(masses))


def test_one_similarity_row_per_frame_shared_with_the_matcher(world, monkeypatch) -> None:
    scans, odo, _ = drive(world, 10.0, 40, seed=6)
    hyb = make(world)
    counts = {"full": 0, "match": 0, "same": 0}
    push, match = MapMatcher.push, MapMatcher.match

    def counting_push(self, q, ds, *, full_row=False):
        counts["full"] += int(full_row)
        return push(self, q, ds, full_row=full_row)

    def counting_match(self, frames, query):
        counts["match"] += 1
        return match(self, frames, query)

    seq_push = hyb.matcher.push

    def checking_push(row):
        counts["same"] += int(np.array_equal(row, hyb.filter.last_row))
        return seq_push(row)

    monkeypatch.setattr(MapMatcher, "push", counting_push)
    monkeypatch.setattr(MapMatcher, "match", counting_match)
    monkeypatch.setattr(hyb.matcher, "push", checking_push)
    run(hyb, scans, odo, None)
    assert counts == {"full": 40, "match": 0, "same": 40}


def test_projected_row_is_the_ncc_in_the_map_principal_directions(world, monkeypatch) -> None:
    """``row_dim`` below the descriptor's length: the matcher's row is the projected NCC
    (an independent fit on the filter's standardised map), the filter measures exactly,
    and the kidnapping is still recovered from."""
    hyb = make(world, row_dim=16)  # raw descriptor: 4 x 24 = 96 dimensions
    assert not hyb.filter.full_rows
    basis = fit_projection(np.asarray(hyb.filter.matcher.map_desc), 16)
    projected_map = np.asarray(hyb.filter.matcher.map_desc) @ basis
    rows: list[tuple[NDArray, NDArray]] = []
    seq_push = hyb.matcher.push

    def checking_push(row):
        q = hyb.filter.matcher.newest.copy()
        rows.append((row.copy(), projected_map @ (basis.T @ q)))
        return seq_push(row)

    monkeypatch.setattr(hyb.matcher, "push", checking_push)
    scans, odo, true = kidnapped(world)
    pos, conf, _ = run(hyb, scans, odo, 10.0)
    assert len(rows) == len(scans)
    for row, expected in rows:
        np.testing.assert_allclose(row, expected, rtol=1e-4, atol=1e-5)
    exact = np.asarray(hyb.filter.matcher.map_desc) @ hyb.filter.matcher.newest
    assert not np.allclose(rows[-1][0], exact, atol=1e-3)  # a projection, not the exact row
    hybrid = recovered_after(pos, conf, true, KIDNAP_AT)
    assert hybrid is not None and hybrid <= 30


@pytest.mark.parametrize("row_dim", [0, 16])  # the exact shared row, the projected row
def test_batch_equals_stream_and_same_seed_same_bytes(world, row_dim: int) -> None:
    scans, odo, _ = kidnapped(world)
    scans, odo = scans[60:130], odo[60:130]
    batch = make(world, seed=11, row_dim=row_dim).localize(scans, odo)
    a = make(world, seed=11, row_dim=row_dim)
    a.reset()
    stream = [a.update(s, o) for s, o in zip(scans, odo, strict=True)]
    again = make(world, seed=11, row_dim=row_dim).localize(scans, odo)
    for x, y, z in zip(batch, stream, again, strict=True):
        assert x.position == y.position == z.position
        assert x.confident == y.confident == z.confident
        assert x.diagnostics == y.diagnostics == z.diagnostics
    other = make(world, seed=12, row_dim=row_dim).localize(scans, odo)
    assert any(x.position != y.position for x, y in zip(batch, other, strict=True))


def test_unusable_scan_is_flagged_and_the_matcher_keeps_time(world) -> None:
    scans, odo, _ = drive(world, 10.0, 30, seed=8)
    scans[12] = np.nan
    hyb = make(world)
    est = hyb.localize(scans, odo)
    assert est[12].scan_rejected == "non-finite" and est[11].scan_rejected is None
    assert hyb.matcher.count == 30
    assert all(e.diagnostics["trust"] == 0.0 for e in est[12:22])  # window holds a dead row


def test_no_births_while_the_matcher_agrees(world) -> None:
    scans, odo, true = drive(world, 10.0, 120, seed=9)
    pos, conf, est = run(make(world), scans, odo, 10.0)
    assert np.abs(pos - true)[20:].max() < 1.0
    assert sum(e.diagnostics["born"] > 0 for e in est) <= 3
    assert conf[40:].mean() > 0.9


# ----------------------------------------------------------------------------- births


def test_born_particles_carry_their_mass_and_no_more() -> None:
    fresh = np.array([0, 3, 5, 7])
    born = np.array([True, True, False, False])
    w = np.exp(prior_log_weights(20, fresh, born, kidnap_mass=0.02, born_mass=0.1))
    assert w.sum() == pytest.approx(1.0)
    assert w[[0, 3]].sum() == pytest.approx(0.1)
    assert w[[5, 7]].sum() == pytest.approx(0.01)  # their half of the kidnap mass


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"rate": 1.5}, "rate"),
        ({"std_m": 0.0}, "std_m"),
        ({"mass": 0.7}, "mass"),
        ({"weights": np.array([0.5, 0.6])}, "weights"),
        ({"informative": 1.0}, "informative"),
    ],
)
def test_births_are_validated(kwargs: dict, match: str) -> None:
    base = {
        "centres_m": np.array([1.0, 2.0]),
        "weights": np.array([0.5, 0.5]),
        "std_m": 0.5,
        "rate": 0.1,
    }
    with pytest.raises(ConfigError, match=match):
        Births(**(base | kwargs))


# ----------------------------------------------------------------------------- configuration


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"min_trust": 1.5}, r"min_trust must lie in \[0.0, 1.0\]"),
        ({"n_proposals": 0}, "n_proposals must be an int >= 1"),
        ({"n_proposals": 99}, "n_proposals must be an int <= 15"),
        ({"proposal_std_m": -1.0}, r"proposal_std_m \[m\] must be finite and > 0"),
        ({"base_rate": 0.5, "lost_rate": 0.2}, r"lost_rate must lie in \[0.5, 1.0\]"),
        ({"birth_mass": 0.0}, r"birth_mass must lie in \(0, 0.5\]"),
        ({"agree_m": 0.0}, r"agree_m \[m\] must be finite and > 0"),
        ({"veto_trust": -0.1}, "veto_trust"),
        ({"interval_scale": 0.0}, "interval_scale must be finite and > 0"),
        ({"particle_filter": ParticleFilterConfig(mode="2d")}, "particle_filter.mode must be '1d'"),
        ({"sequence": SequenceMatchConfig(causal=False)}, "sequence.causal must be True"),
    ],
)
def test_config_errors_name_the_field(changes: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        HybridConfig(**changes)


def test_config_from_dict_rejects_unknown_keys() -> None:
    cfg = HybridConfig.from_dict({"min_trust": 0.2, "particle_filter": {"n_particles": 50}})
    assert cfg.min_trust == 0.2 and cfg.particle_filter.n_particles == 50
    with pytest.raises(ConfigError, match="did you mean 'min_trust'"):
        HybridConfig.from_dict({"min_trsut": 0.2})
    assert HybridConfig.from_dict(cfg.to_dict()) == cfg


def test_registered_with_its_config(world) -> None:
    settings = LocalizerSettings(configs={"hybrid": HybridConfig(n_proposals=1)})
    hyb = build_localizer(
        "hybrid", world["map"], world["positions"], rng=np.random.default_rng(0), settings=settings
    )
    assert isinstance(hyb, HybridLocalizer) and hyb.config.n_proposals == 1
    assert settings.config("particle_filter") is None and settings.config("hybrid").n_proposals == 1
    with pytest.raises(ConfigTypeError, match=r"configs\[.hybrid.\] must be a HybridConfig"):
        LocalizerSettings(configs={"hybrid": ParticleFilterConfig()})
    with pytest.raises(UnknownNameError, match="did you mean 'hybrid'"):
        build_localizer("hybird", world["map"], world["positions"], rng=np.random.default_rng(0))


def test_hybrid_needs_odometry(world) -> None:
    hyb = make(world)
    hyb.reset()
    with pytest.raises(ConfigError, match="needs odometry"):
        hyb.update(world["map"][3])
    replaced = dataclasses.replace(hyb.config, min_trust=0.5)
    assert replaced.min_trust == 0.5
