"""Monte Carlo localisation (particle filter) against an LGPR prior map.

State per particle: position ``s`` along the mapped route [m] and, in the 2D
mode, lateral offset ``u`` across it [m] (positive towards increasing channel
index). The filter follows Probabilistic Robotics (Thrun, Burgard, Fox 2005):

Motion model (ch. 5, sample form)
    ``s += k ds + N(0, (frac |ds| + floor)^2)`` from the odometry's
    ``delta_distance_m``, with a per-particle odometry scale factor ``k``
    (a slow random walk around 1: the odometer's systematic scale error is
    estimated with the position, as in odometry calibration by augmented
    state, Probabilistic Robotics ch. 5.4); in 2D ``u`` does a random walk with standard
    deviation ``lateral_frac |ds| + lateral_floor``. The map carries no route
    heading, so ``delta_yaw`` cannot be told apart from the road's own
    curvature and is not used (a relative-heading state would integrate the
    curvature of every bend into ``u``).
Measurement model
    The similarity of a particle is the NCC (METHOD.md eq. 3) between the
    standardised query descriptor and the map descriptors, linearly
    interpolated in similarity between the two map frames around ``s``. With
    ``history = L > 1`` it is the mean over the last ``L`` query scans, each
    compared at ``s`` minus the odometry distance driven since. In 2D the
    descriptor is taken per channel (each channel as a one-channel scan, which
    suits per-trace descriptors such as ``"raw"``; image descriptors such as
    gprHOG see a degenerate one-row image) and
    the similarity is the mean per-channel NCC over the channels that overlap
    when the array is shifted by ``u / channel_spacing`` channels
    (bilinear in frame and shift). Likelihood ``exp((ncc - 1) / temperature)``:
    proportional to ``exp(ncc / T)`` and bounded by 1, so it never overflows;
    the default ``"calibrated"`` likelihood is :mod:`localizers.particle_filter.likelihood`.
Resampling and recovery
    Low-variance resampling when the effective sample size falls below
    ``resample_threshold * N``; augmented MCL (ch. 8.3.5, Table 8.3) keeps slow
    and fast averages of the predictive likelihood (in the log domain) and
    replaces each particle with a uniformly drawn one with probability
    ``min(max_injection, max(0, 1 - w_fast / w_slow))``. The averaged weight
    is the likelihood at ``injection_temperature`` (by default softer than the
    filter's own): with the sharp filter likelihood, ordinary frame-to-frame
    changes of the NCC move the mean weight by orders of magnitude and keep
    injection on all the time; set it equal to ``temperature`` for Thrun's
    exact scheme. The averages and the injection probability:
    :mod:`localizers.particle_filter.injection`.
Odometry consistency (a jump-Markov prior)
    With odometry good to ~1 %, the vehicle is within ``mode_window_m +
    drift_bound_frac d`` of the dead-reckoned tracked mode, ``d`` the distance
    since the last confident fix, unless it was kidnapped. Injected particles
    are importance samples of the kidnap hypothesis and together carry its
    prior mass ``min(0.5, kidnap_rate_per_m d)``, however many there are; the
    estimate leaves for a mode beyond that radius only when it outweighs the
    whole drift region by ``switch_log_odds`` over one correlation length
    (:class:`localizers.particle_filter.modes.ModeTracker`). ``confident`` also needs the
    lost detector, slow and fast, to have said "tracking" over
    ``confirm_lengths`` correlation lengths (:mod:`localizers.particle_filter.confidence`).
Uninformative spells (a two-state model per particle)
    In another lane than the map's, or in heavy rain, the true place can look
    like any other for hundreds of metres. Each particle carries the
    probability that the scans are informative (``informative_switch`` per
    correlation length; :mod:`localizers.particle_filter.informative`), so a place whose
    scans look no better than a wrong place's stops losing weight, and the
    least-wrong of many chance places no longer overtakes the truth. The
    model acts from the first fix on: it protects a fix, and before one it
    would only slow the search.

The similarity is computed only against the map frames that particles touch
(one gather + one matmul), or against the whole map with one matmul when most
frames are touched (:class:`localizers.particle_filter.measurement.MapMatcher`), so an
update costs ``O(touched frames x D)`` and is independent of the map length
once the filter has converged. While the particles are spread (more than
``exact_max_frames`` touched frames: global start, kidnapping) the NCC is
taken in a ``projection_dim``-dimensional PCA subspace fitted on the map,
which drops only the product of the parts the subspace discards; see
:mod:`localizers.particle_filter.measurement`. Configuration:
:mod:`localizers.particle_filter.config`.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from lgpr_common import ConfigError, ConfigTypeError
from lgpr_common.arrays import check_real
from lgpr_common.limits import check_count
from localizers.base import (
    ODOMETRY_WIDTH,
    Estimate,
    Localizer,
    check_map_domain,
    check_odometry,
    check_scan,
)
from localizers.descriptors.catalog import Descriptor, get_descriptor
from localizers.particle_filter.births import Births, draw_births, prior_log_weights
from localizers.particle_filter.confidence import LostDetector, confidence
from localizers.particle_filter.config import ParticleFilterConfig, Prior
from localizers.particle_filter.estimate import ParticleEstimate
from localizers.particle_filter.informative import (
    INFORMATIVE_START,
    INJECTED_START,
    informative_update,
)
from localizers.particle_filter.injection import InjectionController
from localizers.particle_filter.inputs import check_positions, require_odometry, unusable
from localizers.particle_filter.likelihood import (
    SnrEstimator,
    background_indices,
    log_likelihood,
    standardise_similarity,
)
from localizers.particle_filter.map_model import MapModel, build_map_model, content_key, memoised
from localizers.particle_filter.measurement import MapMatcher, Projection, project_map
from localizers.particle_filter.modes import Mode, ModeTracker, heaviest_bins, weighted_quantiles
from localizers.particle_filter.resampling import RESAMPLERS
from localizers.sequence.similarity import standardise

__all__ = [
    "MODE_INTERVAL_WEIGHT",
    "ParticleEstimate",
    "ParticleFilterConfig",
    "ParticleFilterLocalizer",
    "Prior",
]

#: Fraction of the weight the tracked mode must hold for its own interval to be reported
#: (else the whole cloud's; the hybrid rescales only the mode's).
MODE_INTERVAL_WEIGHT = 0.95


class ParticleFilterLocalizer(Localizer):
    """Monte Carlo localisation against a prior map of LGPR scans.

    Parameters
    ----------
    map_scans : NDArray, shape ``(n_map, channels, samples)``
        The prior map's scans.
    map_positions : NDArray, shape ``(n_map,)``
        Their along-track positions [m], strictly increasing.
    config : ParticleFilterConfig, optional
        Filter parameters (defaults if omitted).
    rng : numpy.random.Generator
        The filter's only source of randomness.
    descriptor : Descriptor, optional
        A descriptor instance; overrides ``config.descriptor``.
    prior : Prior, optional
        Start pose prior used by :meth:`reset`; ``None`` starts globally
        (uniform over the map and, in 2D, over ``+-max_lateral_m``).
    full_rows : bool
        1D only: compute each query scan's exact similarity with the whole map
        (one matrix-vector product, :attr:`last_row`) and read every
        particle's similarity from it, instead of the touched frames only
        (and the projection while spread). For a caller that needs the row
        anyway: the hybrid localizer (:mod:`localizers.hybrid`).

    Notes
    -----
    :meth:`update` needs odometry (``[delta_distance_m, delta_yaw_rad]``) for
    every scan. It returns a :class:`ParticleEstimate`: the tracked mode's
    ``position`` [m] (not snapped to a map frame), its weight, standard
    deviation and 95 % interval, the nearest map frame as ``index``, the
    weighted mean similarity as ``score``, the heaviest histogram bins as
    candidates (best first; the first is ``index``), the covariance of
    ``(position[, lateral])`` about the estimate (all particles), the ESS,
    ``confident`` (one tight mode holds most of the weight and the mean
    likelihood has not collapsed), and ``reinitialised`` when the weights
    degenerated (NaN or all zero) and the filter restarted globally. A scan
    with NaN/Inf values or no variation is not used and is flagged in
    ``scan_rejected``; the filter then only applies the odometry.

    ``matcher`` (:class:`~localizers.particle_filter.measurement.MapMatcher`) holds the map
    descriptors and the similarity table; ``matcher.energy`` is the fraction
    of the map's descriptor energy the projection keeps and
    ``matcher.last_projected`` tells whether the last update used it.
    """

    def __init__(
        self,
        map_scans: NDArray,
        map_positions: NDArray,
        config: ParticleFilterConfig | None = None,
        *,
        rng: np.random.Generator,
        descriptor: Descriptor | None = None,
        prior: Prior | None = None,
        full_rows: bool = False,
    ) -> None:
        self.config = config if config is not None else ParticleFilterConfig()
        if not isinstance(self.config, ParticleFilterConfig):
            raise ConfigTypeError(
                f"config must be a ParticleFilterConfig, got {type(config).__name__}"
            )
        if not isinstance(rng, np.random.Generator):
            raise ConfigTypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        if prior is not None and not isinstance(prior, Prior):
            raise ConfigTypeError(f"prior must be a Prior or None, got {type(prior).__name__}")
        if full_rows and self.config.mode != "1d":
            raise ConfigError(
                f"full_rows needs mode '1d' (one similarity row per scan), got {self.config.mode!r}"
            )
        self.rng = rng
        self.prior = prior
        self.full_rows = bool(full_rows)
        self.descriptor = (
            descriptor if descriptor is not None else get_descriptor(self.config.descriptor)
        )
        if not isinstance(self.descriptor, Descriptor):
            raise ConfigTypeError(
                f"descriptor must be a Descriptor, got {type(descriptor).__name__}"
            )
        map_scans, map_positions = check_map_domain(map_scans, map_positions)
        if map_scans.ndim != 3:
            raise ConfigError(
                f"map scans must be (n_map, channels, samples), got shape {map_scans.shape}"
            )
        self.map_positions = check_positions(map_positions, len(map_scans))
        self.scan_shape = (int(map_scans.shape[1]), int(map_scans.shape[2]))
        self._set_geometry()
        cfg = self.config
        model = self._map_model(map_scans)
        self.descriptor_shape: tuple[int, ...] = tuple(model.descriptors.shape[1:])
        self.map_mean = model.mean
        self.matcher = MapMatcher(
            model.descriptors,
            max_shift=self._max_shift,
            history=cfg.history,
            projection_dim=cfg.projection_dim,
            exact_max_frames=cfg.exact_max_frames,
            dense_fraction=cfg.dense_fraction,
            projection=model.projection,
        )
        self.correlation_length_m = cfg.correlation_length_m or model.correlation_length_m
        self._background = background_indices(len(self.map_positions), cfg.n_background)
        self._background_rows = np.ascontiguousarray(self.matcher._flat[self._background])
        self._background_proj = (
            None
            if self.matcher.basis is None
            else np.ascontiguousarray(self.matcher._proj_flat[self._background])
        )
        self.snr = SnrEstimator(cfg.snr_init, cfg.snr_min, cfg.snr_max, cfg.snr_rate)
        # The SNR the lost detector compares with: learnt only while it favours tracking.
        self.snr_ref = SnrEstimator(cfg.snr_init, cfg.snr_min, cfg.snr_max, cfg.snr_rate)
        self.tracker = ModeTracker(
            cfg.mode_window_m,
            cfg.switch_frames,
            cfg.switch_log_odds,
            cfg.switch_persist_lengths * self.correlation_length_m,
        )
        self.lost_detector = LostDetector(cfg.lost_rate, cfg.lost_fast_rate)
        self.injection = InjectionController(cfg)
        self._reset()
        self._rng_at_reset: np.random.Generator | None = None  # taken at the next reset

    # ------------------------------------------------------------------ set-up

    def _set_geometry(self) -> None:
        p = self.map_positions
        self._p0, self._p1 = float(p[0]), float(p[-1])
        steps = np.diff(p)
        self._dp = float(steps.mean())
        self._uniform = bool(np.allclose(steps, self._dp, rtol=1e-6, atol=1e-9))
        channels = self.scan_shape[0]
        self.channel_spacing_m = self.config.array_width_m / channels
        self._max_shift = 0
        if self.config.mode == "2d":
            self._max_shift = math.ceil(self.config.max_lateral_m / self.channel_spacing_m - 1e-9)
            if channels - self._max_shift < 2:
                raise ConfigError(
                    f"max_lateral_m {self.config.max_lateral_m} shifts the {channels}-channel "
                    f"array by up to {self._max_shift} channels, leaving fewer than 2 overlapping; "
                    f"use max_lateral_m < {(channels - 2) * self.channel_spacing_m:.3f}"
                )
        span_bins = (self._p1 - self._p0) / self.config.mode_bin_m
        check_count(f"mode bins ({self._p1 - self._p0:.4g} m map / mode_bin_m)", span_bins)
        bins = math.floor(span_bins) + 1
        self._n_bins = int(bins)

    def _map_model(self, map_scans: NDArray) -> MapModel:
        """The map's :class:`~localizers.particle_filter.map_model.MapModel`, shared by
        every filter built on the same scans with the same descriptor, mode and projection."""
        cfg = self.config
        need_length = not cfg.correlation_length_m
        identity = self.descriptor.identity()
        try:
            hash(identity)
        except TypeError:  # a descriptor without value identity: nothing to share safely
            key = None
        else:
            parts = (identity, cfg.mode, cfg.projection_dim, self._dp, need_length)
            key = content_key(map_scans, *parts)

        def build() -> MapModel:
            raw = self._describe(map_scans)  # (n_map, D) or (n_map, C, d1)
            return build_map_model(raw, cfg.projection_dim, self._dp, correlation=need_length)

        self._model_key = key
        return memoised(key, build)

    def map_projection(self, dim: int) -> Projection:
        """The standardised map's PCA projection to ``dim`` dimensions, memoised with the
        map model (:func:`~localizers.particle_filter.measurement.project_map`)."""
        key = None if self._model_key is None else (self._model_key, "projection", dim)
        return memoised(key, lambda: project_map(self.matcher.map_desc, dim))

    def _describe(self, scans: NDArray) -> NDArray[np.float32]:
        """Raw descriptors: ``(n, D)`` in 1D, per channel ``(n, C, d1)`` in 2D."""
        if self.config.mode == "1d":
            return np.asarray(self.descriptor.extract(scans), dtype=np.float32)
        n, channels, samples = scans.shape
        per_channel = self.descriptor.extract(np.reshape(scans, (n * channels, 1, samples)))
        return np.asarray(per_channel, dtype=np.float32).reshape(n, channels, -1)

    def describe(self, scan: NDArray) -> NDArray[np.float32]:
        """Descriptor of one query scan (before centring), shape :attr:`descriptor_shape`.

        Feed it to :meth:`update_descriptor`; the filter centres and
        standardises it (``config.centre_rate``).
        """
        return self._describe(check_scan(scan, self.scan_shape)[None])[0]

    # ------------------------------------------------------------------ initialisation

    def set_start(
        self, rng: np.random.Generator, position_m: float | None, std_m: float | None
    ) -> None:
        """The next query's generator, and its start prior (uniform over the map if ``None``).

        The next :meth:`reset` draws from ``rng`` itself; every later one replays
        the same draws (a copy of ``rng`` as it was then), so that ``localize``
        and ``reset`` are pure functions of the inputs and this seed.
        """
        self.rng = rng
        self._rng_at_reset = None
        self.prior = None if position_m is None else Prior(position_m=position_m, std_m=std_m)

    def _reset(self) -> None:
        # The reset contract: the first reset after construction or set_start takes a
        # copy of the generator, every later one starts again from that copy.
        if getattr(self, "_rng_at_reset", None) is None:
            self._rng_at_reset = copy.deepcopy(self.rng)
        else:
            self.rng = copy.deepcopy(self._rng_at_reset)
        self._query_mean = self.map_mean.astype(np.float64)
        self.snr.reset()
        self.snr_ref.reset()
        if self.prior is None:
            self.initialise_global()
        else:
            self.initialise_prior(self.prior)

    def _clear_history(self) -> None:
        cfg = self.config
        self._log_w = np.full(cfg.n_particles, -math.log(cfg.n_particles))
        self.injection.reset()
        self.matcher.clear()
        self.tracker.reset()
        self._confident = False  # the last estimate was confident
        self._tight = False  # ... one tight mode held the weight (w_fast / w_slow aside)
        self._tracked_weight = 1.0  # weight of the tracked mode at the last estimate
        self._injected = 0.0
        self._born = 0.0  # fraction of particles born from a proposal after the last update
        self.lost_detector.reset()
        self._z = np.zeros(cfg.n_particles)  # standardised similarity of the last update
        self._info = np.full(cfg.n_particles, INFORMATIVE_START)  # P(scans informative)
        self._fixed = False  # a confident fix (or a start prior) anchors the odometry bound
        self._since_fix_m = 0.0  # distance driven since the last confident fix [m]
        self._since_inject_m = 0.0  # ... since the kidnap prior was last placed [m]

    def initialise_global(self) -> None:
        """Spread the particles uniformly over the map (and the lateral range in 2D)."""
        self._clear_history()
        n = self.config.n_particles
        self._s = self.rng.uniform(self._p0, self._p1, n)
        self._u = self._uniform_lateral(n)
        self._k = self._draw_scale(n)

    def initialise_prior(self, prior: Prior) -> None:
        """Draw the particles from a Gaussian :class:`Prior` (clipped to the map)."""
        if not isinstance(prior, Prior):
            raise ConfigTypeError(f"prior must be a Prior, got {type(prior).__name__}")
        self._clear_history()
        self._fixed = True  # the prior is the first fix
        n = self.config.n_particles
        self._s = np.clip(self.rng.normal(prior.position_m, prior.std_m, n), self._p0, self._p1)
        if self.config.mode == "2d":
            lim = self.config.max_lateral_m
            self._u = np.clip(self.rng.normal(prior.lateral_m, prior.lateral_std_m, n), -lim, lim)
        else:
            self._u = np.zeros(n)
        self._k = self._draw_scale(n)

    def _draw_scale(self, n: int) -> NDArray[np.float64]:
        """Per-particle odometry scale factors ``1 + N(0, odometry_scale_std^2)``."""
        std = self.config.odometry_scale_std
        return 1.0 + std * self.rng.standard_normal(n) if std > 0 else np.ones(n)

    def _uniform_lateral(self, n: int) -> NDArray[np.float64]:
        if self.config.mode == "1d":
            return np.zeros(n)
        lim = self.config.max_lateral_m
        return self.rng.uniform(-lim, lim, n)

    # ------------------------------------------------------------------ state views

    @property
    def particles(self) -> NDArray[np.float64]:
        """Copy of the particle states ``(N, 2)``: ``[position_m, lateral_m]``."""
        return np.stack([self._s, self._u], axis=1)

    @property
    def weights(self) -> NDArray[np.float64]:
        """Copy of the normalised particle weights ``(N,)``."""
        w = np.exp(self._log_w - self._log_w.max())
        return w / w.sum()

    # ------------------------------------------------------------------ the two faces

    def update(self, scan: NDArray, odometry: NDArray | None = None) -> ParticleEstimate:
        """One query scan and its odometry; a NaN/Inf or constant scan is flagged, not used."""
        arr = np.asarray(scan)
        if arr.shape == self.scan_shape:
            reason = unusable(arr)
            if reason is not None:
                return self._skip(require_odometry(odometry), reason)
        return super().update(scan, odometry)  # type: ignore[return-value]

    def localize(self, scans: NDArray, odometry: NDArray | None = None) -> list[Estimate]:
        """Batch face; odometry is required and must be finite in every row."""
        if odometry is not None:
            odo = check_real("odometry", odometry).astype(np.float64, copy=False)
            if odo.ndim == 2 and odo.shape[1] == ODOMETRY_WIDTH:
                bad = np.flatnonzero(~np.all(np.isfinite(odo), axis=1))
                if len(bad):
                    raise ConfigError(
                        f"odometry must be finite, got {odo[bad[0]].tolist()} in row {bad[0]} "
                        f"({len(bad)} of {len(odo)} rows non-finite)"
                    )
        return super().localize(scans, odometry)

    def _update(self, scan: NDArray[np.float32], odometry: NDArray | None) -> ParticleEstimate:
        ds = require_odometry(odometry)
        return self._step(self._describe(scan[None])[0], ds)

    def update_descriptor(
        self,
        query_descriptor: NDArray,
        odometry: NDArray,
        proposal: Callable[[ParticleEstimate], Births | None] | None = None,
    ) -> ParticleEstimate:
        """:meth:`update` from a precomputed query descriptor (see :meth:`describe`).

        Parameters
        ----------
        query_descriptor : NDArray, shape :attr:`descriptor_shape`
            Descriptor of the current scan. Non-finite or constant values are
            flagged in ``scan_rejected`` and not used.
        odometry : NDArray, shape ``(2,)``
            ``[delta_distance_m, delta_yaw_rad]`` since the previous scan.
        proposal : callable, optional
            Called once the scan was measured, with this frame's estimate
            (and, with ``full_rows``, :attr:`last_row` filled); the
            :class:`~localizers.particle_filter.births.Births` it returns say
            where particles injected after this frame are born besides
            uniformly (sensor-resetting / Mixture-MCL), ``None`` for none.
            Born particles join after the estimate, with the kidnap
            hypothesis' prior mass: they cannot move this frame's estimate.
        """
        q = np.asarray(query_descriptor, dtype=np.float32)
        if q.shape != self.descriptor_shape:
            raise ConfigError(
                f"query descriptor has shape {q.shape} but the map's are {self.descriptor_shape}"
            )
        ds = float(check_odometry(odometry)[0])
        reason = unusable(q)
        if reason is not None:
            return self._skip(ds, reason)
        return self._step(q, ds, proposal)

    # ------------------------------------------------------------------ the update

    def _skip(self, ds: float, reason: str) -> ParticleEstimate:
        """Motion only: the scan is unusable. The history lags still advance by ``ds``."""
        self._predict(ds)
        self.matcher.back[: self.matcher.n_hist] += ds
        sim = np.zeros_like(self._s)
        return self._estimate(sim, ds, reinitialised=False, rejected=reason)

    def _centred(self, raw: NDArray[np.float32]) -> NDArray[np.float32]:
        """Centre by the query's running mean (started at the map mean), then standardise."""
        centred = standardise(raw - self._query_mean.astype(np.float32))
        rate = self.config.centre_rate
        if rate > 0:
            self._query_mean += rate * (raw - self._query_mean)
        return centred

    @property
    def last_row(self) -> NDArray[np.float32]:
        """With ``full_rows``: the last used scan's similarity with every map frame ``(n_map,)``.

        The NCC of the centred, standardised descriptors (the filter's own
        measurement), a read-only view valid until the next update.
        """
        if not self.full_rows:
            raise ConfigError("last_row needs a filter built with full_rows=True")
        row = self.matcher.last_row.view()
        row.flags.writeable = False
        return row

    def _step(
        self,
        raw: NDArray[np.float32],
        ds: float,
        proposal: Callable[[ParticleEstimate], Births | None] | None = None,
    ) -> ParticleEstimate:
        self._predict(ds)
        self.matcher.push(self._centred(raw), ds, full_row=self.full_rows)
        sim = self._similarity()
        ok = self._reweight(sim, ds)
        if not ok:
            self.initialise_global()
            sim = np.zeros_like(self._s)
        estimate = self._estimate(sim, ds, reinitialised=not ok)
        self._injected = self._born = 0.0
        births = proposal(estimate) if proposal is not None else None
        if ok:
            self._resample_and_inject(births)
        return estimate

    def _fresh_positions(
        self, n: int, births: Births | None, born_share: float
    ) -> tuple[NDArray, NDArray[np.bool_] | None]:
        """Positions of ``n`` injected particles: uniform, or a ``born_share`` from ``births``.

        Also which of them were born (``None`` without births).
        """
        if births is None or born_share <= 0.0:
            return self.rng.uniform(self._p0, self._p1, n), None
        born = self.rng.random(n) < born_share
        out = self.rng.uniform(self._p0, self._p1, n)
        out[born] = draw_births(self.rng, births, int(born.sum()), self._p0, self._p1)
        self._born = float(born.sum()) / self.config.n_particles
        return out, born

    def _predict(self, ds: float) -> None:
        cfg, n = self.config, self.config.n_particles
        self._since_fix_m += abs(ds)
        self._since_inject_m += abs(ds)
        std = cfg.motion_noise_frac * abs(ds) + cfg.motion_noise_floor_m
        self._s += self._k * ds + std * self.rng.standard_normal(n)
        if cfg.odometry_scale_walk > 0 and cfg.odometry_scale_std > 0:
            self._k += cfg.odometry_scale_walk * math.sqrt(abs(ds)) * self.rng.standard_normal(n)
        np.clip(self._s, self._p0, self._p1, out=self._s)
        if cfg.mode == "2d":
            lat_std = cfg.lateral_noise_frac * abs(ds) + cfg.lateral_noise_floor_m
            self._u += lat_std * self.rng.standard_normal(n)
            np.clip(self._u, -cfg.max_lateral_m, cfg.max_lateral_m, out=self._u)

    # ------------------------------------------------------------------ measurement

    def _frame_coords(self, s: NDArray[np.float64]) -> tuple[NDArray[np.intp], NDArray]:
        """Map frame ``j`` left of each position and the fraction ``a`` towards ``j + 1``."""
        last = len(self.map_positions) - 2
        if self._uniform:
            f = (s - self._p0) / self._dp
            j = np.floor(f).astype(np.intp)
            np.clip(j, 0, last, out=j)
            a = f - j
        else:
            p = self.map_positions
            j = np.searchsorted(p, s, side="right") - 1
            np.clip(j, 0, last, out=j)
            a = (s - p[j]) / (p[j + 1] - p[j])
        np.clip(a, 0.0, 1.0, out=a)
        return j, a

    def _similarity(self) -> NDArray[np.float64]:
        """Similarity of every particle to the recent query scans, shape ``(N,)``."""
        matcher = self.matcher
        s = self._s[None, :] - matcher.back[: matcher.n_hist, None]  # (L, N) past positions
        j, a = self._frame_coords(s)
        if self.config.mode == "1d":
            return matcher.similarity(j, a)
        f = self._u / self.channel_spacing_m + self._max_shift
        k = np.clip(np.floor(f).astype(np.intp), 0, 2 * self._max_shift - 1)
        b = np.clip(f - k, 0.0, 1.0)
        return matcher.similarity(j, a, (k, b))

    def _background_similarity(self) -> NDArray:
        """Similarities of the recent query scans with the background map frames.

        Mean over the lags at each frame's own position (lags are compared
        ``back`` metres earlier, which for the background is simply another
        wrong place); shape ``(n_background * S,)``. In the space the particles'
        similarity was taken in: the PCA projection while they are spread (so
        the standardisation matches, and it costs ``k`` instead of ``D`` per
        frame), the exact descriptors otherwise.
        """
        m = self.matcher
        if m.rows_full:  # every background frame's row is in the table already
            return m.table[self._background, : m.n_hist].mean(axis=1).ravel()
        if m.last_projected and self._background_proj is not None:
            table = m.match(self._background_proj, m._projected_history())
        else:
            table = m.match(self._background_rows, m.hist_desc[: m.n_hist])  # (nb, L, S)
        return table.mean(axis=1).ravel()

    # ------------------------------------------------------------------ weights

    def _log_likelihood(self, sim: NDArray[np.float64], ds: float) -> tuple[NDArray, float]:
        """Per-particle log likelihood of one frame and the exponent it enters the weights with.

        Calibrated: the frame carries ``kappa = looks * |ds| / correlation_length_m``
        (clipped to ``[min_evidence_weight, 1]``) independent observations, with
        ``looks`` = ``looks_before_fix`` before the first fix and 1 after it.
        """
        cfg = self.config
        if cfg.likelihood == "temperature":
            self._z = np.zeros_like(sim)
            with np.errstate(over="ignore"):  # -inf (zero likelihood) is handled by the caller
                return (sim - 1.0) / cfg.temperature, 1.0
        z, _, _ = standardise_similarity(sim, self._background_similarity())
        self._z = z
        looks = 1.0 if self._fixed else cfg.looks_before_fix
        kappa = min(1.0, max(cfg.min_evidence_weight, looks * abs(ds) / self.correlation_length_m))
        m = self.snr_ref.value if cfg.reference_snr_weights else self.snr.value
        return log_likelihood(z, m, cfg.outlier_prob, cfg.max_log_lr), kappa

    def _reweight(self, sim: NDArray[np.float64], ds: float) -> bool:
        """Multiply in the likelihood (log domain); ``False`` if the weights degenerate."""
        cfg = self.config
        log_w_prev = self._log_w
        log_lik, kappa = self._log_likelihood(sim, ds)
        if np.isnan(log_lik).any() or np.isposinf(log_lik).any():
            return False
        if cfg.likelihood == "calibrated" and cfg.informative_switch > 0.0:
            # Each particle's "these scans are informative" state (pf_informative):
            # its weight takes p L^kappa + (1 - p).
            self._info, increment = informative_update(
                self._info, log_lik, kappa, cfg.informative_switch
            )
            log_w = log_w_prev + increment
        else:
            log_w = log_w_prev + kappa * log_lik
        log_norm = _logsumexp(log_w)
        if not math.isfinite(log_norm):  # every particle has zero likelihood
            return False
        self._log_w = log_w - log_norm
        if cfg.likelihood == "calibrated":
            # Lost detector: running log odds of "tracking" (z ~ N(m, 1) at the
            # estimate) against "lost" (z ~ N(0, 1)), per frame m z - m^2 / 2.
            m = self.snr_ref.value if cfg.snr_gate else self.snr.value
            z_pred = float(np.dot(np.exp(log_w_prev), self._z))  # predictive-weighted z
            self.lost_detector.update(z_pred, m, ds)
            # Untempered predictive likelihood for w_slow / w_fast: the surprise of
            # this frame, whatever its weight in the posterior.
            log_norm = _logsumexp(log_w_prev + log_lik)
        if cfg.likelihood == "calibrated" and self._tight:
            # The match SNR is the mean z at the true place: the predictive-weighted
            # z while one tight mode holds the weight (predictive weights do not yet
            # know this frame's noise). Not gated on w_fast / w_slow: a stretch of
            # weak signal lowers the ratio, and m must follow it down, or chance
            # differences between places would be amplified into strong evidence
            # (the weights use m). The lost detector's reference m learns only
            # while it favours tracking: after a kidnapping the tracked place must
            # keep looking wrong against it, not redefine what "right" looks like.
            self.snr.update(z_pred)
            if not self.lost_detector.lost:
                self.snr_ref.update(z_pred)
        # log sum_i w_prev_i p(z | x_i) is the predictive likelihood (the weights are
        # kept normalised): Thrun's w_avg when they are uniform.
        if cfg.likelihood == "temperature" and cfg.injection_temperature != cfg.temperature:
            log_norm = _logsumexp(log_w_prev + (sim - 1.0) / cfg.injection_temperature)
        # A persistent fall of the mean likelihood (Thrun) or a lost detector that
        # persistently favours "lost" arms injection (pf_injection).
        self.injection.observe(log_norm, lost=self._lost())
        return True

    def _lost(self) -> bool:
        return self.config.likelihood == "calibrated" and self.lost_detector.lost

    def injection_probability(self) -> float:
        """Augmented MCL: ``min(max_injection, max(0, 1 - w_fast / w_slow))`` once armed
        (0 otherwise); see :mod:`localizers.particle_filter.injection`."""
        return self.injection.probability(self._tracked_weight, self._lost())

    @property
    def born_fraction(self) -> float:
        """Fraction of the particles born from the proposal after the last update."""
        return self._born

    def weight_ratio(self) -> float:
        """``min(1, w_fast / w_slow)``, bias-corrected (1 before any measurement)."""
        return self.injection.ratio()

    def _resample_and_inject(self, births: Births | None = None) -> None:
        cfg, n = self.config, self.config.n_particles
        w = np.exp(self._log_w)
        ess = 1.0 / float(np.dot(w, w))
        p_uniform = self.injection_probability()
        # Each particle is replaced with probability p_inject; a replaced one is born
        # from the proposal with probability p_born / p_inject, uniformly otherwise.
        p_born = 0.0 if births is None else births.rate
        p_inject = max(p_uniform, p_born)
        if ess >= cfg.resample_threshold * n and p_inject <= 0.0:
            return
        keep = RESAMPLERS.get(cfg.resampler)(w, self.rng)
        self._s = self._s[keep]
        self._u = self._u[keep]
        self._k = self._k[keep]
        self._info = self._info[keep]
        kidnap_mass = min(0.5, cfg.kidnap_rate_per_m * self._since_inject_m)
        own_mass = births is not None and births.mass is not None
        if cfg.kidnap_rate_per_m > 0 and kidnap_mass <= 0.0:
            # No distance driven, no prior mass for a jump: only births that carry
            # their own mass are injected.
            p_inject = p_born if own_mass else 0.0
        if p_inject > 0.0:
            fresh = np.flatnonzero(self.rng.random(n) < p_inject)
            self._s[fresh], born = self._fresh_positions(len(fresh), births, p_born / p_inject)
            self._u[fresh] = self._uniform_lateral(len(fresh))
            self._k[fresh] = self._draw_scale(len(fresh))
            if cfg.informative_switch > 0.0:
                self._info[fresh] = INJECTED_START
                if born is not None and births is not None and births.informative is not None:
                    self._info[fresh[born]] = births.informative
            self._injected = len(fresh) / n
        self._log_w = np.full(n, -math.log(n))
        if p_inject > 0.0 and own_mass and born is not None and born.any() and len(fresh) < n:
            # The proposal's places carry the mass it gives them (Births.mass), the
            # uniformly injected particles their share of the jump prior.
            self._log_w = prior_log_weights(n, fresh, born, kidnap_mass, births.mass)
            if not born.all():
                self._since_inject_m = 0.0
        elif p_inject > 0.0 and cfg.kidnap_rate_per_m > 0 and 0 < len(fresh) < n:
            # Jump-Markov prior: the injected particles are importance samples of
            # "a kidnapping happened in the last d metres" (prior mass rate x d),
            # the others of "no jump" (the rest). Their number only sets how
            # densely the map is searched, not how much the hypothesis weighs.
            self._log_w[:] = math.log1p(-kidnap_mass) - math.log(n - len(fresh))
            self._log_w[fresh] = math.log(kidnap_mass) - math.log(len(fresh))
            self._since_inject_m = 0.0
        elif p_inject > 0.0 and cfg.injection_log_penalty > 0:
            # An injected particle is a kidnapping hypothesis: it starts this many nats
            # below a tracked one and must out-score the tracked mode over several
            # frames (each frame's evidence is capped) before it carries weight.
            self._log_w[fresh] -= cfg.injection_log_penalty
            self._log_w -= _logsumexp(self._log_w)

    # ------------------------------------------------------------------ the estimate

    def _estimate(
        self,
        sim: NDArray[np.float64],
        ds: float,
        reinitialised: bool,
        rejected: str | None = None,
    ) -> ParticleEstimate:
        cfg = self.config
        w = np.exp(self._log_w - self._log_w.max())
        w /= w.sum()
        s, u = self._s, self._u
        centres, masses = heaviest_bins(
            s, w, self._p0, cfg.mode_bin_m, self._n_bins, cfg.n_candidates
        )
        if cfg.estimator == "mean":
            position = float(np.dot(w, s))
            d = s - position
            mode = Mode(position, float(np.sqrt(np.dot(w, d * d))), 1.0)
        else:
            radius = (
                cfg.mode_window_m + cfg.drift_bound_frac * self._since_fix_m
                if self._fixed
                else math.inf
            )
            mode = self.tracker.update(s, w, ds, float(centres[0]), radius)
            position = mode.centre_m
        near = np.abs(s - position) <= cfg.mode_window_m
        if cfg.estimator == "mean" or not near.any():
            near = np.ones_like(near)
        ds_all = s - position
        if cfg.mode == "2d":
            w_near = w[near] / w[near].sum()
            lateral: float | None = float(np.dot(w_near, u[near]))
            du = u - lateral
            cov = np.array(
                [
                    [np.dot(w, ds_all * ds_all), np.dot(w, ds_all * du)],
                    [np.dot(w, ds_all * du), np.dot(w, du * du)],
                ]
            )
        else:
            lateral = None
            cov = np.array([[np.dot(w, ds_all * ds_all)]])
        if mode.weight >= MODE_INTERVAL_WEIGHT:
            lo, hi = weighted_quantiles(s[near], w[near], np.array([0.025, 0.975]))
        else:
            lo, hi = weighted_quantiles(s, w, np.array([0.025, 0.975]))
        ratio = self.weight_ratio()
        self._tracked_weight = mode.weight
        # Confident also needs the tracked mode to agree with the recent evidence
        # (pf_confidence): a kidnapped cloud is still tight for a few frames.
        informative = float(np.dot(w, self._info))
        self._tight, self._confident = confidence(
            cfg,
            mode,
            usable=not reinitialised and rejected is None,
            ratio=ratio,
            detector=self.lost_detector,
            confirm_m=cfg.confirm_lengths * self.correlation_length_m,
            challenged=self.tracker.challenged,
            informative=informative,
        )
        if self._confident:
            self._fixed, self._since_fix_m, self._since_inject_m = True, 0.0, 0.0
        if cfg.informative_switch > 0.0 and not self._fixed:
            # The two-state model protects a fix. Before the first one there is
            # nothing to protect, and wrong places that may call their scans
            # "uninformative" only slow the search down: every place is judged
            # at the full rate until then.
            self._info[:] = INFORMATIVE_START
        index = self._nearest_frame(np.array([position]))[0]
        candidates = np.concatenate([[index], self._nearest_frame(centres[1:])]).astype(np.int64)
        z_mean = float(np.dot(w, self._z)) if rejected is None else 0.0
        return ParticleEstimate(
            index=int(index),
            position=position,
            score=float(np.dot(w, sim)),
            candidates=candidates,
            candidate_scores=masses.astype(np.float64),
            lateral=lateral,
            covariance=cov,
            confident=self._confident,
            ess=1.0 / float(np.dot(w, w)),
            reinitialised=reinitialised,
            mode_weight=mode.weight,
            std_m=mode.std_m,
            interval_m=(float(lo), float(hi)),
            scan_rejected=rejected,
            diagnostics={
                "snr": self.snr.value,
                "snr_ref": self.snr_ref.value,
                "weight_ratio": ratio,
                "injected": self._injected,
                "z_mean": z_mean,
                "switched": float(self.tracker.switched),
                "track_llr": self.lost_detector.slow,
                "informative": informative,
            },
        )

    def _nearest_frame(self, positions: NDArray[np.float64]) -> NDArray[np.int64]:
        p = self.map_positions
        j = np.clip(np.searchsorted(p, positions), 1, len(p) - 1)
        return np.where(positions - p[j - 1] <= p[j] - positions, j - 1, j).astype(np.int64)


def _logsumexp(x: NDArray[np.float64]) -> float:
    top = float(x.max())
    if not math.isfinite(top):
        return top
    return top + math.log(float(np.exp(x - top).sum()))
