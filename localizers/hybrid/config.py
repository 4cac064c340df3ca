"""Configuration of the hybrid localizer: :class:`HybridConfig`.

A frozen dataclass validated on construction, composed of the particle
filter's and the sequence matcher's own configs; see
:mod:`localizers.hybrid.localizer` for the model the parameters belong to.

The filter inside the hybrid (:func:`hybrid_filter`) differs from the plain
filter's defaults in four fields. The plain filter must stay right on its
own, and it finds a lost place again only by uniform injection. So it is
built for robustness: half of all scans may be random measurements
(``outlier_prob`` 0.5, so a wrong place loses at most ``log 2`` nats per
correlation length), one frame's evidence is capped at 2 nats, and a far mode
must hold its odds for a whole correlation length. In the hybrid, the matcher
proposes the place again after any loss, so its filter can weigh the scans
more sharply: ``outlier_prob`` 0.1, ``max_log_lr`` 3 and
``switch_persist_lengths`` 0.5. On ten worlds no tuning used (seeds 400-409,
1.5 km; ``benchmarks/eval_hybrid.py``) this made recovery from a kidnapping
15-40 % faster (25 % typical) and the first fix from an unknown start 25-35 %
faster, with no false fix. The lane change's p95 error rose from 2.8 to 3.3 m.
With ``birth_mass`` 0.5 it recovered 3-10 % faster still, but lost the lane
change's track on a 3 km world (412: p95 1.5 km), so ``birth_mass`` stays 0.3.

Until its first fix (an unknown start) the hybrid's filter counts two
independent looks per correlation length of driving (``looks_before_fix`` 2):
the scans' noise is independent from scan to scan and before a fix there is
no track to protect. From a start prior, and after the first fix, nothing
changes. On the same ten worlds the first fix came 25-37 % sooner (mean
frames: sun 52 against 83, rain 74 against 116, snow 102 against 136, lane
change 34 against 48), with no false fix. Two looks throughout (also while
tracking) lost the lane change's track on two of two worlds (400, 405: p95
505 and 625 m).

A line the matcher re-proposes frame after frame is one independent vote per
correlation length of driving or per window of ``sequence.dl`` frames,
whichever is longer (successive windows share ``dl - 1`` frames), so the
births' prior mass per frame is ``trust x birth_mass x min(kappa, 1 / dl)``.
Where frames are short (``kappa`` below ``1 / dl``: 0.25-0.6 m frames against
a 6-9 m correlation length, every test world of ``benchmarks/eval_hybrid.py``)
this is ``kappa`` as before, bit for bit. At the paper protocol's 3.2 m frames
(``kappa`` 0.37) a ten-frame window spans 32 m, nearly four correlation
lengths, and the old rule gave a persistent wrong line 3.7 times its mass. On
eight 3 km worlds no tuning used (104-106, 108, 110-113; three generator seeds
each; the lane change from an unknown start, as in the benchmark) Recall@1 (+-5 frames) rose from
0.932 to 0.948 (worst 0.80 to 0.83), with 5 confident frames more than 5 m off
in all 24 runs against 7; the plain filter, same runs: 0.948 (worst 0.85).
It still loses the lane change's track on some worlds where the plain filter
does not (benchmark seeds 0-2, three runs each: 0.852 against 0.988): its
sharper evidence, as well as its births, lets a wrong place win while the
vehicle drives in an unmapped lane.

``interval_scale`` (0.29) recalibrates the reported interval. Fitted on
worlds 100 and 101 (1.5 km, the four queries, four protocols; 41,820
confident frames, the 95th percentile of ``|error|`` over the distance from
the estimate to the interval's end on the truth's side: 0.285;
``benchmarks/fit_interval_scale.py --seeds 100 101 --length 1500``).
On the ten validation worlds 400-409 the interval covered the truth in 93.6 %
of the confident frames on average over the 200 runs (cell means, query by
protocol, 0.90-0.97), against 99.8-100 % unscaled. Run by run it spread from
0.66 to 1.00 (23 % of the runs under 0.90, 16 % over 0.99): some runs carry an
along-track bias the cloud cannot know about (world 406's lane-change run
leads the truth by 0.18 m over its first 300 m, and every miss there is on
that side), which one factor cannot absorb.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from lgpr_common import ConfigError, FromDictMixin
from lgpr_common.checks import check_int, check_positive, check_range
from localizers.particle_filter.config import ParticleFilterConfig
from localizers.sequence.matching import SequenceMatchConfig

__all__ = ["HYBRID_FILTER", "INTERVAL_SCALE", "HybridConfig", "hybrid_filter"]

#: Where the hybrid's filter departs from the plain filter's defaults (module docstring).
HYBRID_FILTER: dict[str, Any] = {
    "outlier_prob": 0.1,
    "max_log_lr": 3.0,
    "switch_persist_lengths": 0.5,
    "looks_before_fix": 2.0,
}


#: The tracked mode's interval recalibration (module docstring; ``HybridConfig.interval_scale``).
INTERVAL_SCALE = 0.29


def hybrid_filter(**changes: Any) -> ParticleFilterConfig:
    """The particle filter's config inside the hybrid: :data:`HYBRID_FILTER`, then ``changes``.

    Examples
    --------
    >>> cfg = hybrid_filter(n_particles=500)
    >>> cfg.n_particles, cfg.outlier_prob, ParticleFilterConfig().outlier_prob
    (500, 0.1, 0.5)
    """
    return ParticleFilterConfig(**(HYBRID_FILTER | changes))


@dataclass(frozen=True)
class HybridConfig(FromDictMixin):
    """Parameters of :class:`~localizers.hybrid.localizer.HybridLocalizer`.

    Attributes
    ----------
    particle_filter : ParticleFilterConfig
        The filter that tracks and decides (1D: one position per particle, as
        the matcher's lines; with ``row_dim`` 0 it shares its exact row per scan).
        Default :func:`hybrid_filter`; a partial dict in :meth:`from_dict`
        updates that default. Build one in Python with :func:`hybrid_filter`
        (a bare ``ParticleFilterConfig(...)`` has the plain filter's evidence model).
    sequence : SequenceMatchConfig
        The streaming trajectory search whose candidates become proposals (causal).
    min_trust : float
        Least distinctness of the matcher's best trajectory (its trust, in
        [0, 1]) for its candidates to be proposed at all.
    n_proposals : int
        Most distinct trajectories (ending more than ``sequence.exclusion``
        map frames apart) proposed per frame, best first; at most ``sequence.top_k``.
    proposal_std_m : float
        Spread of the particles born at a candidate [m] (combined with half
        a map frame, the resolution of a line's end), > 0.
    base_rate : float
        Probability per frame that a particle is replaced by one born at the
        candidates while the filter sees nothing wrong, at full trust (the
        fixed mixing ratio of Mixture-MCL), in [0, 1] ...
    lost_rate : float
        ... and while the filter's own evidence says it is lost (``w_fast /
        w_slow`` at 0 or the lost detector says "lost"), in [base_rate, 1].
        Between the two it follows ``1 - w_fast / w_slow``; both scale with the trust.
    birth_mass : float
        Prior mass the particles born from one independent vote of the
        matcher carry together at full trust, in (0, 0.5]: per frame times the
        trust and the frame's share of a vote, ``min(kappa, 1 / dl)`` (a vote
        per correlation length of driving or per window of ``sequence.dl``
        frames, whichever is longer). How much the matcher's distinct
        line is believed before the scans that follow confirm it. Never the
        majority: the tracked mode keeps the rest, and the estimate moves
        only after the born place has outweighed it over several frames.
    agree_m : float
        A candidate within this distance of the filter's estimate agrees with it
        and is not proposed [m], > 0.
    speed_tolerance : float
        A trajectory is proposed only if its speed (map frames per query frame
        times the map spacing) is within this fraction of the odometry's mean
        distance per frame over the window, > 0: the odometry's check of a line.
    veto_trust : float
        A disagreeing candidate with at least this trust makes the estimate
        not confident, in [0, 1] (1: only a candidate without any rival).
    row_dim : int
        Dimension of the PCA projection of the map (top principal directions,
        :func:`~localizers.particle_filter.measurement.project_map`) in which the
        matcher's similarity row is computed: ``n_map x row_dim`` multiply-adds
        per frame instead of ``n_map x D`` (D = 4,059 for raw scans of the
        default radar; 256 dimensions keep about 97 % of the map's energy). The
        filter then measures its particles exactly, as the plain filter does.
        ``0``, or not fewer than the descriptor's length: the exact row, shared
        with the filter (``full_rows``). >= 0.
    interval_scale : float
        Recalibration of the tracked mode's reported ``std_m`` and 95 %
        interval (``interval_m``, each end's distance from the estimate), > 0
        (1: the cloud's own spread and quantiles). The filter's cloud is a tempered posterior: each
        frame's likelihood enters to the power ``kappa`` (its share of a
        correlation length, about 0.05), the right weight for evidence about
        *which* place, but it leaves the cloud several times wider than the
        estimate's error about the true place. Fitted as the 95th percentile
        of ``|error|`` over the distance from the estimate to the interval's end
        on the truth's side, over confident frames of calibration worlds
        (module docstring), the isotonic recalibration of Kuleshov, Fenner and
        Ermon 2018 ("Accurate uncertainties for deep learning using calibrated
        regression", ICML) reduced to one factor
        (``benchmarks/fit_interval_scale.py``). An interval of the whole cloud
        (the mode holds less than 95 % of the weight), ``covariance`` (the
        cloud's second moment about the estimate, every mode included),
        ``confident`` and the ``"mean"`` estimator's figures are not changed.
    """

    particle_filter: ParticleFilterConfig = field(default_factory=hybrid_filter)
    sequence: SequenceMatchConfig = SequenceMatchConfig()  # noqa: RUF009 (frozen)
    min_trust: float = 0.1
    n_proposals: int = 2
    proposal_std_m: float = 0.5
    base_rate: float = 0.02
    lost_rate: float = 0.25
    birth_mass: float = 0.3
    agree_m: float = 2.0
    speed_tolerance: float = 1.0
    veto_trust: float = 0.6
    row_dim: int = 256
    interval_scale: float = INTERVAL_SCALE

    def __post_init__(self) -> None:
        if not isinstance(self.particle_filter, ParticleFilterConfig):
            raise ConfigError(
                f"particle_filter must be a ParticleFilterConfig, "
                f"got {type(self.particle_filter).__name__}"
            )
        if not isinstance(self.sequence, SequenceMatchConfig):
            raise ConfigError(
                f"sequence must be a SequenceMatchConfig, got {type(self.sequence).__name__}"
            )
        if self.particle_filter.mode != "1d":
            raise ConfigError(
                f"particle_filter.mode must be '1d' for the hybrid (the filter and the "
                f"matcher both place the vehicle along the map), got {self.particle_filter.mode!r}"
            )
        if not self.sequence.causal:
            raise ConfigError("sequence.causal must be True: the hybrid streams (causal window)")
        check_range("min_trust", self.min_trust, 0.0, 1.0)
        check_int("n_proposals", self.n_proposals, lo=1, hi=self.sequence.top_k)
        check_positive("proposal_std_m", self.proposal_std_m, unit="m")
        check_range("base_rate", self.base_rate, 0.0, 1.0)
        check_range("lost_rate", self.lost_rate, float(self.base_rate), 1.0)
        check_range("birth_mass", self.birth_mass, 0.0, 0.5)
        if self.birth_mass <= 0.0:
            raise ConfigError(f"birth_mass must lie in (0, 0.5], got {self.birth_mass!r}")
        check_positive("agree_m", self.agree_m, unit="m")
        check_positive("speed_tolerance", self.speed_tolerance)
        check_range("veto_trust", self.veto_trust, 0.0, 1.0)
        check_int("row_dim", self.row_dim, lo=0)
        check_positive("interval_scale", self.interval_scale)
