"""The hybrid localizer: Monte Carlo localisation whose proposal includes the matcher's lines.

One probabilistic localizer with the particle filter's tracking and the
sequence matcher's fast global fixes (issue 23). It is the particle filter
(:class:`~localizers.particle_filter.filter.ParticleFilterLocalizer`, 1D)
with the streaming sequence matcher
(:class:`~localizers.sequence.matching.StreamingSequenceMatcher`) as a
second source of injected particles, the design of sensor-resetting
localisation (Lenser and Veloso 2000, "Sensor resetting localization for
poorly modelled mobile robots", ICRA) and Mixture-MCL (Thrun, Fox, Burgard
and Dellaert 2001, "Robust Monte Carlo localization for mobile robots",
Artificial Intelligence 128; Probabilistic Robotics, Thrun, Burgard, Fox
2005, ch. 8.3): a few particles are drawn from where the sensor says the
robot is, the rest from the motion model, and the filter's own weights
decide between them. ROS amcl keeps augmented MCL's ``recovery_alpha_slow``
/ ``recovery_alpha_fast`` averages and draws its recovery particles
uniformly over the free map; here the matcher supplies the places instead.

Per frame
    1. The filter predicts with the odometry and measures the scan: the NCC
       of its centred descriptor with the map frames its particles touch, as
       the plain filter does, but with a sharper likelihood and a shorter
       switch rule (:func:`~localizers.hybrid.config.hybrid_filter`: the
       matcher finds a lost place again, so its filter can afford them).
    2. The scan's similarity with the whole map, one row, goes into the
       streaming matcher: its top-K lines (where each ends now, its score and
       its speed) and the distinctness of the best one, the matcher's
       *trust*. The row is the NCC in the map's top ``row_dim`` principal
       directions (``config.row_dim``, fitted on the map: about 16 times fewer
       multiply-adds than the exact row for raw scans, which made the
       3 km benchmark's hybrid rows quadratic in cost); with ``row_dim`` 0
       it is the exact row, computed once and shared with the filter
       (``full_rows``), which then reads every particle's similarity from it.
    3. The filter weighs, estimates and reports (its tracked mode, interval,
       ``confident``), exactly as the plain filter; the hybrid then rescales
       the tracked mode's ``std_m`` and interval (``config.interval_scale``).
    4. Proposal (:mod:`localizers.hybrid.proposals`): if the window is full,
       the trust at least ``min_trust``, and the best line ends more than
       ``agree_m`` from the estimate at a speed the odometry confirms, the
       distinct lines far from the estimate become the components of a
       :class:`~localizers.particle_filter.births.Births` (their end frames
       now, weighted by their score), and each particle is replaced by a
       born one with probability ``trust (base_rate + (lost_rate -
       base_rate) (1 - w_fast / w_slow))`` (``lost_rate`` while the filter's
       lost detector says "lost").

No teleport
    Born particles join after this frame's estimate and carry together the
    prior mass ``trust x birth_mass x min(kappa, 1 / dl)`` (the frame's share
    of one independent vote: a line re-proposed frame after frame renews its
    evidence once per correlation length of driving, ``kappa`` = ``|ds| /
    correlation_length_m`` per frame, and once per window of ``dl`` frames,
    since successive windows share ``dl - 1`` frames; whichever is longer),
    never the majority, and start "informative"
    (:mod:`localizers.particle_filter.informative`: judged at the full rate,
    so a wrong line cannot explain its mismatch away); the filter's uniformly
    injected particles keep their share of the kidnap hypothesis
    (``kidnap_rate_per_m`` times the distance since the last injection; the
    jump-Markov prior of :mod:`localizers.particle_filter.filter`). A line
    that persists but is wrong then holds a bounded share (the scans take
    away more each correlation length than the births add). One frame's evidence is capped
    (``max_log_lr`` times the frame's share of a correlation length), and the
    tracked mode moves to a far mode only after it outweighed the whole drift
    region by ``switch_log_odds`` for ``switch_frames`` frames and one
    correlation length (:class:`~localizers.particle_filter.modes.ModeTracker`).
    So a candidate wins only by evidence accumulated over several frames;
    one wrong distinct line never moves the estimate. A distinct disagreeing
    line with trust at least ``veto_trust`` does withdraw ``confident``
    meanwhile: the filter's estimate is then challenged.

Faces
    ``update(scan, odometry)`` streams; ``localize`` is the base class's reset
    and the same updates, so batch and streaming agree exactly. Odometry is
    required (the filter's motion model). A NaN/Inf or constant scan is
    flagged by the filter and not used; the matcher then sees an empty row
    and makes no proposal until its window holds live rows only.
"""

from __future__ import annotations

import collections
import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from lgpr_common import ConfigTypeError
from localizers.base import Localizer, check_scan
from localizers.descriptors.catalog import Descriptor, get_descriptor
from localizers.hybrid.config import HybridConfig
from localizers.hybrid.proposals import birth_rate, distinct_lines, line_weights, plausible_speed
from localizers.particle_filter.births import Births
from localizers.particle_filter.config import Prior
from localizers.particle_filter.estimate import ParticleEstimate
from localizers.particle_filter.filter import MODE_INTERVAL_WEIGHT, ParticleFilterLocalizer
from localizers.particle_filter.informative import INFORMATIVE_START
from localizers.particle_filter.inputs import require_odometry, unusable
from localizers.sequence.matching import StreamingSequenceMatcher, check_geometry

__all__ = ["HybridLocalizer"]


class HybridLocalizer(Localizer):
    """Particle filter whose injected particles are born at the sequence matcher's lines.

    Parameters
    ----------
    map_scans : NDArray, shape ``(n_map, channels, samples)``
        The prior map's scans.
    map_positions : NDArray, shape ``(n_map,)``
        Their along-track positions [m], strictly increasing.
    config : HybridConfig, optional
        Parameters (defaults if omitted).
    rng : numpy.random.Generator
        The only source of randomness (the filter's).
    descriptor : Descriptor, optional
        Overrides ``config.particle_filter.descriptor``.
    prior : Prior, optional
        Start prior of the filter (``None``: unknown start, uniform over the map).

    Notes
    -----
    :meth:`update` returns the filter's
    :class:`~localizers.particle_filter.estimate.ParticleEstimate` with
    ``confident`` withdrawn while a trusted line disagrees, and diagnostics
    ``trust`` (the matcher's distinctness), ``proposal_m`` (the best line's
    end [m], NaN before the window is full), ``birth_rate`` and ``born``
    (fraction of particles born after this frame) besides the filter's.
    ``filter`` and ``matcher`` are the two parts.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> map_scans = rng.normal(size=(400, 2, 16)).astype(np.float32)
    >>> hyb = HybridLocalizer(map_scans, np.arange(400) * 0.5, rng=np.random.default_rng(1))
    >>> query = map_scans[100:140] + 0.3 * rng.normal(size=(40, 2, 16)).astype(np.float32)
    >>> est = hyb.localize(query, np.tile([0.5, 0.0], (40, 1)))
    >>> abs(est[-1].position - 69.5) < 1.0
    True
    """

    def __init__(
        self,
        map_scans: NDArray,
        map_positions: NDArray,
        config: HybridConfig | None = None,
        *,
        rng: np.random.Generator,
        descriptor: Descriptor | None = None,
        prior: Prior | None = None,
    ) -> None:
        self.config = config if config is not None else HybridConfig()
        if not isinstance(self.config, HybridConfig):
            raise ConfigTypeError(f"config must be a HybridConfig, got {type(config).__name__}")
        if descriptor is None:  # resolved once, for the row's dimension and the filter
            descriptor = get_descriptor(self.config.particle_filter.descriptor)
        self.filter = ParticleFilterLocalizer(
            map_scans,
            map_positions,
            self.config.particle_filter,
            rng=rng,
            descriptor=descriptor,
            prior=prior,
            full_rows=not self._projected_rows(map_scans, descriptor),
        )
        self._row_basis_t: NDArray[np.float32] | None = None
        self._row_map: NDArray[np.float32] | None = None
        if not self.filter.full_rows:
            projection = self.filter.map_projection(self.config.row_dim)
            if projection.basis is not None:
                self._row_basis_t = np.ascontiguousarray(projection.basis.T)  # (k, D)
                self._row_map = projection.flat  # (n_map, k)
        self.scan_shape = self.filter.scan_shape
        self.map_positions = self.filter.map_positions
        n_map = len(self.map_positions)
        check_geometry(n_map, self.config.sequence)
        self.matcher = StreamingSequenceMatcher(n_map, self.config.sequence)
        self._spacing_m = float(np.diff(self.map_positions).mean())
        self._empty_row = np.zeros(n_map, np.float32)
        dl = self.config.sequence.dl
        self._window_ds: collections.deque[float] = collections.deque(maxlen=dl)
        self._window_live: collections.deque[bool] = collections.deque(maxlen=dl)
        self._reset()

    def _projected_rows(self, map_scans: NDArray, descriptor: Descriptor) -> bool:
        """Whether ``row_dim`` asks for a projection (fewer dimensions than the descriptor's);
        a bad descriptor or map is left to the filter to refuse by name."""
        dim, shape = self.config.row_dim, np.shape(map_scans)
        if dim == 0 or not isinstance(descriptor, Descriptor) or len(shape) != 3:
            return False
        return dim < descriptor.dim((int(shape[1]), int(shape[2])))

    def _row(self) -> NDArray[np.float32]:
        """This frame's similarity row ``(n_map,)`` for the matcher: the filter's exact row,
        or the projected NCC ``(P^T m) . (P^T q)`` of the centred, standardised descriptors."""
        if self._row_map is None or self._row_basis_t is None:
            return self.filter.last_row
        # einsum, not BLAS gemv: single-threaded and steady (as the filter's rows)
        q = np.einsum("kd,d->k", self._row_basis_t, self.filter.matcher.newest.reshape(-1))
        return np.einsum("nk,k->n", self._row_map, q)

    def set_start(
        self, rng: np.random.Generator, position_m: float | None, std_m: float | None
    ) -> None:
        """The next query's generator and start prior (the filter's; unknown if ``None``)."""
        self.filter.set_start(rng, position_m, std_m)

    def _reset(self) -> None:
        self.filter.reset()
        self.matcher.reset()
        self._window_ds.clear()
        self._window_live.clear()
        self._ds = 0.0
        self._diag: dict[str, float] = {}
        self._veto = False

    # ------------------------------------------------------------------ the update

    def update(self, scan: NDArray, odometry: NDArray | None = None) -> ParticleEstimate:
        """One query scan and its odometry; a NaN/Inf or constant scan is flagged, not used."""
        arr = np.asarray(scan)
        if arr.shape == self.scan_shape and unusable(arr) is not None:
            return self._update(arr, odometry)
        return super().update(scan, odometry)  # type: ignore[return-value]

    def _update(self, scan: NDArray, odometry: NDArray | None) -> ParticleEstimate:
        self._ds = require_odometry(odometry)
        self._diag = {"trust": 0.0, "proposal_m": math.nan, "birth_rate": 0.0}
        self._veto = False
        if unusable(scan) is not None:
            est = self.filter.update(scan, odometry)  # flagged: motion only
        else:  # (a constant descriptor is flagged by update_descriptor)
            desc = self.filter.describe(check_scan(scan, self.scan_shape))
            est = self.filter.update_descriptor(desc, odometry, proposal=self._propose)
        born = self.filter.born_fraction
        if est.scan_rejected is not None:  # the matcher still keeps time: an empty row
            self._push(self._empty_row, live=False)
            born = 0.0
        diagnostics = est.diagnostics | self._diag | {"born": born}
        return dataclasses.replace(
            est,
            confident=est.confident and not self._veto,
            diagnostics=diagnostics,
            **self._recalibrated(est),
        )

    def _recalibrated(self, est: ParticleEstimate) -> dict[str, object]:
        """The tracked mode's std, and its 95 % interval, scaled by ``interval_scale`` about
        the estimate (:class:`~localizers.hybrid.config.HybridConfig`). A whole-cloud
        interval (the mode holds less than 95 % of the weight) is left as it is, and so is
        everything with the ``"mean"`` estimator (its "mode" is the whole cloud)."""
        scale = self.config.interval_scale
        if scale == 1.0 or self.config.particle_filter.estimator != "mode":
            return {}  # (1.0: the filter's own bits, not p + 1.0 (lo - p))
        out: dict[str, object] = {"std_m": scale * est.std_m}
        if est.mode_weight >= MODE_INTERVAL_WEIGHT:
            lo, hi = est.interval_m
            p = est.position
            out["interval_m"] = (p + scale * (lo - p), p + scale * (hi - p))
        return out

    def _vote_share(self) -> float:
        """This frame's share of one independent proposal: ``min(kappa, 1 / dl)``, with
        ``kappa = |ds| / correlation_length_m`` (at most 1)."""
        kappa = min(1.0, abs(self._ds) / self.filter.correlation_length_m)
        return min(kappa, 1.0 / self.config.sequence.dl)

    def _push(self, row: NDArray, live: bool) -> tuple[NDArray, NDArray, NDArray, float]:
        self._window_ds.append(abs(self._ds))
        self._window_live.append(live)
        return self.matcher.push(row)

    def _propose(self, estimate: ParticleEstimate) -> Births | None:
        """The matcher's step on the filter's row, and the births it proposes (module docstring)."""
        cfg = self.config
        idx, scores, speeds, trust = self._push(self._row(), live=True)
        full = self.matcher.count >= cfg.sequence.dl and all(self._window_live)
        if not full:
            return None
        best = int(np.argmax(scores))
        self._diag |= {"trust": trust, "proposal_m": float(self.map_positions[idx[best]])}
        if trust < cfg.min_trust:
            return None
        lines = distinct_lines(idx, scores, cfg.sequence.exclusion, cfg.n_proposals)
        centres = self.map_positions[idx[lines]]
        per_frame = float(np.mean(self._window_ds))
        tol, dp = cfg.speed_tolerance, self._spacing_m
        plausible = [plausible_speed(float(speeds[k]), dp, per_frame, tol) for k in lines]
        keep = np.array(plausible) & (np.abs(centres - estimate.position) > cfg.agree_m)
        if not keep[0]:  # the best line agrees with the filter, or the odometry rejects it
            return None
        self._veto = trust >= cfg.veto_trust
        lost = self.filter.lost_detector.lost
        evidence = 1.0 if lost else 1.0 - self.filter.weight_ratio()
        rate = birth_rate(trust, evidence, cfg.base_rate, cfg.lost_rate)
        self._diag["birth_rate"] = rate
        if rate <= 0.0:
            return None
        weights = line_weights(scores[lines[keep]], float(scores.min()))
        std = math.hypot(cfg.proposal_std_m, 0.5 * self._spacing_m)
        # A line re-proposed frame after frame is not that many independent votes:
        # successive windows share dl - 1 of their dl frames, and the scans renew
        # once per correlation length. So one vote per window or per correlation
        # length, whichever is longer: the frame's share is min(kappa, 1 / dl).
        mass = max(trust * cfg.birth_mass * self._vote_share(), 1e-12)
        # Proposed because its scans matched distinctly: judged at the full rate
        # (a wrong line cannot explain its mismatch away as "uninformative").
        return Births(
            centres[keep], weights, std_m=std, rate=rate, mass=mass, informative=INFORMATIVE_START
        )
