"""Configuration of the particle-filter localizer: :class:`ParticleFilterConfig`, :class:`Prior`.

Plain frozen dataclasses validated on construction; see
:mod:`localizers.particle_filter.filter` for the model the parameters belong to.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Literal

from lgpr_common import ConfigError, FromDictMixin, UnknownNameError, suggestion
from lgpr_common.limits import check_bytes
from localizers.particle_filter.resampling import RESAMPLERS

Mode = Literal["1d", "2d"]


@dataclass(frozen=True)
class ParticleFilterConfig(FromDictMixin):
    """Parameters of :class:`ParticleFilterLocalizer`.

    Attributes
    ----------
    n_particles : int
        Number of particles ``N``.
    mode : {"1d", "2d"}
        Along-track only, or along-track plus lateral offset.
    descriptor : str
        Registered descriptor name (see :func:`localizers.descriptors.catalog.get_descriptor`);
        a descriptor instance passed to the localizer overrides it.
    history : int
        Number of most recent query scans in the measurement (1 = current only).
    likelihood : {"calibrated", "temperature"}
        ``"calibrated"`` (default): the robust likelihood ratio of
        :mod:`localizers.particle_filter.likelihood` (background-standardised similarity,
        online match SNR, random-measurement mixture, capped evidence);
        ``"temperature"``: the old ``exp((ncc - 1) / temperature)``.
    temperature : float
        ``T`` of the ``"temperature"`` likelihood ``exp((ncc - 1) / T)``; smaller is sharper.
    centre_rate : float
        Descriptors are centred before the NCC: the map's by its mean
        descriptor, the query's by a running mean of its own descriptors
        (started at the map mean) with this rate per scan, in [0, 1); the
        common part (direct wave, layer echoes, what the weather shifts) then
        no longer dominates the NCC. 0 centres the query by the map mean only.
    n_background : int
        Map frames (evenly spaced) against which each query scan's
        wrong-place similarity is measured (calibrated likelihood).
    snr_init, snr_min, snr_max : float
        Start and range of the match signal-to-noise ratio ``m`` (mean of the
        standardised similarity at the true place).
    snr_rate : float
        Running-mean rate of ``m`` per update in which one tight mode holds the weight, in (0, 1].
    outlier_prob : float
        Probability ``eps`` that a scan is a random measurement, in (0, 1).
        0.5: these scans are often uninformative (rain, another lane), and a
        place that does not look right is then no evidence against it; what
        moves the weights is a place that looks right (``log LR > 0``). A
        small ``eps`` lets the least-wrong of many uninformative places win
        by chance (the lane change on 3 of 10 worlds with 0.05).
    max_log_lr : float
        Cap on one frame's log likelihood ratio [nats].
    correlation_length_m : float
        Along-track correlation length of the similarity [m]: a frame that
        moved ``ds`` enters the weights with exponent ``ds / length``. 0
        (default) measures it on the map
        (:func:`localizers.particle_filter.likelihood.correlation_length_m`).
    looks_before_fix : float
        Independent looks at the ground one correlation length of driving
        gives before the filter's first fix (no start prior and nothing
        confident yet), > 0: a frame then enters the weights with exponent
        ``looks_before_fix * ds / length``, at most 1; after the fix always
        ``ds / length``. 1 (default) counts the scans within a correlation
        length as one observation throughout, the conservative reading. The
        scans' noise is independent from scan to scan, and before a fix there
        is no track to protect (as ``informative_switch`` reads it), so the
        hybrid counts two (:func:`localizers.hybrid.config.hybrid_filter`).
        Two looks throughout made the hybrid lose the lane change's track on
        two of two worlds (``benchmarks/eval_hybrid.py``, seeds 400 and 405).
    min_evidence_weight : float
        Least exponent of a frame (standstill), in (0, 1].
    lost_rate : float
        Rate of the running log odds "tracking vs lost" per update, in (0, 1];
        an estimate is confident only while they are >= 0 ...
    lost_fast_rate : float
        ... and so is a faster running mean of the same log odds (this rate
        per update, in (0, 1]), which turns within a frame or two of a
        kidnapping ...
    confirm_lengths : float
        ... and both have said "tracking" over at least this many correlation
        lengths of driving (``correlation_length_m``; >= 0, 0: off; about 8 m
        per length on the simulated 4-lane worlds), and no other mode is
        challenging the tracked one.
    reference_snr_weights : bool
        The weights use the reference SNR (``snr_ref``, learnt only while the
        lost detector favours tracking) instead of the SNR learnt at every
        tight update. With a kidnapped but tight cloud the latter learns that
        the true place looks like a wrong one and flattens the evidence that
        would recover it; a stretch of uninformative scans (lane change) is
        left to ``outlier_prob`` and the odometry-consistency prior.
    informative_switch : float
        Probability per correlation length that the scans switch between
        informative and uninformative (the per-particle two-state model of
        :mod:`localizers.particle_filter.informative`), in [0, 0.5]; 0: always informative
        (off). 0.1 (the default): a spell of rain or another lane lasts about
        ten lengths (70-80 m) on average. It acts from the first fix on (it
        protects a fix; before one, every place is judged at the full rate).
        While on, an estimate is confident only while "informative" holds at
        least half the (weighted) probability. The trade-off, measured on the
        evaluation worlds (600 m, 2,000 particles, frames every 5th scan;
        issue 16): started at the truth, 220 of 220 runs stayed within the
        bound of 2 m + 2 % of the distance (35 world seeds of 0-39, 20-39 in
        two generator draws; off: 213, lane changes up to 17.9 x the bound on worlds 11,
        22, 35 and 37), but kidnappings were recovered later (held-out
        worlds, two draws, medians: sunny 87 m against 70, rainy 182 against
        113, snowy 212 against 146) and about as often (152 of 160 against
        155, including the lane changes): a kidnapped place can explain its
        scans as "uninformative" instead of losing weight at the full rate.
    motion_noise_frac : float
        Along-track noise standard deviation per metre driven [m/m].
    motion_noise_floor_m : float
        Along-track noise standard deviation per scan added regardless of motion [m].
    odometry_scale_std : float
        Each particle carries its own odometry scale factor ``k`` and moves
        ``k ds``; ``k`` starts at ``1 + N(0, std^2)`` (>= 0; 0 disables the
        scale state). A wheel odometer's scale error of ~1 % is systematic:
        without this state the cloud drifts with it and the weak (tempered)
        evidence of each frame pulls it back only with a lag (0.5 m at a 0.7 %
        bias), which biases the estimate and its interval alike.
    odometry_scale_walk : float
        Random walk of ``k`` per square-root metre driven [1/sqrt(m)] (>= 0),
        so that resampling cannot exhaust the scale hypotheses.
    lateral_noise_frac : float
        2D: lateral random-walk standard deviation per metre driven [m/m].
    lateral_noise_floor_m : float
        2D: lateral random-walk standard deviation per scan [m].
    max_lateral_m : float
        2D: particles' lateral offsets are kept within ``+-max_lateral_m`` [m].
    array_width_m : float
        Width of the antenna array [m]; channel spacing is ``array_width_m / channels``.
    resample_threshold : float
        Resample when ESS < ``resample_threshold * n_particles`` (in (0, 1]).
    resampler : str
        One of :data:`localizers.particle_filter.resampling.RESAMPLERS`.
    alpha_slow, alpha_fast : float
        Augmented-MCL averaging rates, ``0 < alpha_slow < alpha_fast <= 1``.
    injection_temperature : float
        ``"temperature"`` likelihood only: temperature of the likelihood whose
        slow/fast averages drive injection.
    max_injection : float
        Cap on the fraction of particles replaced by random ones per update (in [0, 1]).
    injection_ratio : float
        Injection is armed only while ``w_fast / w_slow`` is below this, in (0, 1] ...
    injection_persist : int
        ... for at least this many consecutive updates (a persistent drop of
        the mean likelihood, not one bad frame). 1 is Thrun's scheme.
    injection_log_penalty : float
        Only with ``kidnap_rate_per_m = 0``: injected particles start this many
        nats below a tracked particle's weight [nats] (>= 0; 0 is Thrun's
        equal weights).
    kidnap_rate_per_m : float
        Prior rate of a kidnapping (a jump the odometry did not see) per metre
        driven [1/m] (>= 0), the jump probability of a jump-Markov motion
        model (Probabilistic Robotics ch. 8.3.5 treats injection as this
        model's sampling). Injected particles are importance samples of the
        kidnap hypothesis: together they carry the prior mass ``min(0.5,
        rate x d)`` of a jump within the ``d`` metres driven since the last
        confident fix (or the last injection), whatever their number, so a
        far-away place must earn ``log(1 / (rate d))`` nats of evidence
        before it holds the weight. 0.01 (one kidnapping per 100 m, far more
        often than a real vehicle) keeps recovery within reach in snow (1e-3
        left 4 of 16 kidnaps unrecovered on the tuning worlds). 0: the fixed
        ``injection_log_penalty``.
    drift_bound_frac : float
        Odometry-consistency bound per metre driven since the last confident
        fix [m/m] (>= 0): a mode within ``mode_window_m + drift_bound_frac x
        d`` of the tracked one is odometry drift (3 sigma of a 1 % odometer:
        0.03) and may take over by the ordinary switch rule; a mode further
        away is a kidnap hypothesis and must outweigh the whole drift region
        (see ``switch_log_odds``) for at least one correlation length of
        driving as well as ``switch_frames`` updates.
    injection_mode_weight : float
        Inject only while the tracked mode holds at least this fraction of the
        weight, in [0, 1] (0: always). Once the cloud already carries this much
        weight elsewhere it holds alternative hypotheses; injecting more while
        the scans are merely uninformative (the tracked place unremarkable,
        not contradicted) would only add prior mass at chance places until one
        of them outweighs the truth.
    snr_gate : bool
        The lost detector (``track_llr``) compares with a reference SNR learnt
        only while it favours tracking (``track_llr >= 0``); the weights keep
        the SNR learnt at every tight update. ``False``: both use the latter,
        so a kidnapped filter can learn that the true place looks like a wrong
        one and never notice the kidnapping.
    estimator : {"mode", "mean"}
        ``"mode"``: the tracked mode (:class:`localizers.particle_filter.modes.ModeTracker`:
        weighted mean of the particles within ``mode_window_m`` of it);
        ``"mean"``: the weighted mean of all particles.
    mode_bin_m, mode_window_m : float
        Histogram bin width and mode half-width [m].
    switch_frames : int
        Updates another mode must outweigh the tracked one before the estimate moves ...
    switch_log_odds : float
        ... by at least this log posterior odds [nats] (>= 0; 0 is "outweighs";
        3 is about 20:1). The mode weights are the prior odds times the
        accumulated, decorrelation-tempered likelihood ratio of the two places,
        so this is a sequential likelihood-ratio test: frames that say nothing
        (both places standardised near 0) cannot reach it.
    switch_persist_lengths : float
        A far mode (a kidnap hypothesis, see ``drift_bound_frac``) must keep
        those odds over this many correlation lengths of driving before the
        estimate moves there (>= 0; 1: one stretch of look-alike ground cannot
        do it alone).
    confident_std_m : float
        The estimate is flagged confident when the tracked mode's standard
        deviation is at most this [m] ...
    confident_mode_weight : float
        ... it holds at least this fraction of the weight, in (0, 1] ...
    confident_min_ratio : float
        ... and the augmented-MCL ratio ``w_fast / w_slow`` is at least this (a
        sudden fall of the mean likelihood, as after a kidnapping, is a warning
        even while the particles are still tightly clustered).
    n_candidates : int
        Number of candidate map frames reported (heaviest histogram bins).
    dense_fraction : float
        Compare against the whole map with one matmul once more than this
        fraction of map frames is touched (1D only; a speed knob, results unchanged).
    projection_dim : int
        Dimension ``k`` of the PCA projection of the map descriptors (top
        right singular vectors, fitted on the map; see
        :func:`localizers.particle_filter.measurement.fit_projection`) used while the
        particles are spread; capped by the numerical rank of the map. In 2D
        each channel's descriptor is projected to ``ceil(projection_dim /
        channels)`` dimensions. ``0`` disables it (exact NCC always). Default 128.
    exact_max_frames : int
        Exact NCC while the particles touch at most this many distinct map
        frames, the projected one beyond (global start, after a kidnapping).
        ``0`` uses the projection whenever it is enabled. Default 256.
    """

    n_particles: int = 2000
    mode: Mode = "1d"
    descriptor: str = "raw"
    history: int = 1
    likelihood: Literal["calibrated", "temperature"] = "calibrated"
    temperature: float = 0.05
    centre_rate: float = 0.02
    n_background: int = 128
    snr_init: float = 1.0
    snr_min: float = 0.5
    snr_max: float = 4.0
    snr_rate: float = 0.02
    outlier_prob: float = 0.5
    max_log_lr: float = 2.0
    correlation_length_m: float = 0.0
    looks_before_fix: float = 1.0
    min_evidence_weight: float = 0.02
    lost_rate: float = 0.2
    lost_fast_rate: float = 0.5
    confirm_lengths: float = 1.0
    reference_snr_weights: bool = True
    informative_switch: float = 0.1
    motion_noise_frac: float = 0.05
    motion_noise_floor_m: float = 0.01
    odometry_scale_std: float = 0.01
    odometry_scale_walk: float = 0.0005
    lateral_noise_frac: float = 0.02
    lateral_noise_floor_m: float = 0.002
    max_lateral_m: float = 0.5
    array_width_m: float = 1.52
    resample_threshold: float = 0.5
    resampler: str = "systematic"
    alpha_slow: float = 0.001
    alpha_fast: float = 0.1
    injection_temperature: float = 0.5
    max_injection: float = 0.25
    injection_ratio: float = 0.3
    injection_persist: int = 5
    injection_log_penalty: float = 3.0
    kidnap_rate_per_m: float = 0.01
    drift_bound_frac: float = 0.03
    injection_mode_weight: float = 0.9
    snr_gate: bool = True
    estimator: Literal["mode", "mean"] = "mode"
    mode_bin_m: float = 1.0
    mode_window_m: float = 2.0
    switch_frames: int = 5
    switch_log_odds: float = 3.0
    switch_persist_lengths: float = 1.0
    confident_std_m: float = 1.0
    confident_mode_weight: float = 0.9
    confident_min_ratio: float = 0.75
    n_candidates: int = 5
    dense_fraction: float = 0.3
    projection_dim: int = 128
    exact_max_frames: int = 256

    def __post_init__(self) -> None:
        for name, low in _INTS.items():
            value = getattr(self, name)
            _require(_is_int(value) and value >= low, name, value, f"an int >= {low}")
        check_bytes(
            f"particle state ({self.n_particles:.3g} particles x ~64 bytes)",
            64.0 * self.n_particles,
            hint="lower n_particles",
        )
        _require(self.mode in ("1d", "2d"), "mode", self.mode, "'1d' or '2d'")
        if isinstance(self.descriptor, str):  # an instance passed to the localizer overrides it
            from localizers.descriptors.catalog import available_descriptors

            known = available_descriptors()
            if self.descriptor not in known:
                raise UnknownNameError(
                    f"unknown descriptor {self.descriptor!r}{suggestion(self.descriptor, known)} "
                    f"(available: {known})"
                )
        _require(
            self.likelihood in ("calibrated", "temperature"),
            "likelihood",
            self.likelihood,
            "'calibrated' or 'temperature'",
        )
        for name in _POSITIVE:
            _require(_positive(getattr(self, name)), name, getattr(self, name), "finite, > 0")
        for name in _NON_NEGATIVE:
            value = getattr(self, name)
            _require(_finite(value) and value >= 0, name, value, "finite, >= 0")
        for name, interval in _UNIT_RANGES.items():
            value = getattr(self, name)
            _require(_in_unit(value, interval), name, value, f"in {interval}")
        _require(
            self.snr_min <= self.snr_init <= self.snr_max,
            "snr_init",
            self.snr_init,
            f"within [snr_min, snr_max] = [{self.snr_min}, {self.snr_max}]",
        )
        _require(
            self.resampler in RESAMPLERS,
            "resampler",
            self.resampler,
            f"one of {RESAMPLERS.names()}",
        )
        _require(
            0 < self.alpha_slow < self.alpha_fast <= 1,
            "alpha_slow/alpha_fast",
            (self.alpha_slow, self.alpha_fast),
            "0 < alpha_slow < alpha_fast <= 1",
        )
        _require(self.estimator in ("mode", "mean"), "estimator", self.estimator, "mode or mean")
        _require(
            _finite(self.informative_switch) and 0 <= self.informative_switch <= 0.5,
            "informative_switch",
            self.informative_switch,
            "finite, in [0, 0.5]",
        )
        for name in ("snr_gate", "reference_snr_weights"):
            _require(
                isinstance(getattr(self, name), bool), name, getattr(self, name), "True or False"
            )


@dataclass(frozen=True)
class Prior:
    """A Gaussian prior on the start pose.

    Attributes
    ----------
    position_m : float
        Mean along-track position [m].
    std_m : float
        Its standard deviation [m], > 0.
    lateral_m : float
        Mean lateral offset [m] (2D mode).
    lateral_std_m : float
        Its standard deviation [m], > 0 (2D mode).
    """

    position_m: float
    std_m: float
    lateral_m: float = 0.0
    lateral_std_m: float = 0.1

    def __post_init__(self) -> None:
        _require(_finite(self.position_m), "position_m", self.position_m, "finite [m]")
        _require(_positive(self.std_m), "std_m", self.std_m, "finite, > 0 [m]")
        _require(_finite(self.lateral_m), "lateral_m", self.lateral_m, "finite [m]")
        _require(
            _positive(self.lateral_std_m),
            "lateral_std_m",
            self.lateral_std_m,
            "finite, > 0 [m]",
        )


#: Integer fields and their least value.
_INTS = {
    "n_particles": 2,
    "history": 1,
    "n_background": 8,
    "injection_persist": 1,
    "switch_frames": 1,
    "n_candidates": 1,
    "projection_dim": 0,
    "exact_max_frames": 0,
}
#: Float fields that must be finite and > 0.
_POSITIVE = (
    "temperature",
    "snr_min",
    "snr_max",
    "max_log_lr",
    "max_lateral_m",
    "array_width_m",
    "injection_temperature",
    "mode_bin_m",
    "mode_window_m",
    "confident_std_m",
    "looks_before_fix",
)
#: Float fields that must be finite and >= 0.
_NON_NEGATIVE = (
    "motion_noise_frac",
    "motion_noise_floor_m",
    "odometry_scale_std",
    "odometry_scale_walk",
    "lateral_noise_frac",
    "lateral_noise_floor_m",
    "injection_log_penalty",
    "kidnap_rate_per_m",
    "drift_bound_frac",
    "confirm_lengths",
    "switch_log_odds",
    "switch_persist_lengths",
    "correlation_length_m",
)
#: Float fields confined to an interval of [0, 1], written as the message states it.
_UNIT_RANGES = {
    "centre_rate": "[0, 1)",
    "snr_rate": "(0, 1]",
    "outlier_prob": "(0, 1)",
    "resample_threshold": "(0, 1]",
    "max_injection": "[0, 1]",
    "injection_mode_weight": "[0, 1]",
    "injection_ratio": "(0, 1]",
    "confident_mode_weight": "(0, 1]",
    "confident_min_ratio": "[0, 1]",
    "dense_fraction": "(0, 1]",
    "min_evidence_weight": "(0, 1]",
    "lost_rate": "(0, 1]",
    "lost_fast_rate": "(0, 1]",
}


def _is_int(value: object) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _finite(value: object) -> bool:
    """A real number (not a bool), finite."""
    return (
        isinstance(value, numbers.Real)
        and not isinstance(value, bool)
        and math.isfinite(float(value))
    )


def _positive(value: object) -> bool:
    return _finite(value) and float(value) > 0  # type: ignore[arg-type]


def _in_unit(value: object, interval: str) -> bool:
    """``value`` in the sub-interval of [0, 1] written as ``"[0, 1)"``, ``"(0, 1]"``, ..."""
    if not _finite(value):
        return False
    x = float(value)  # type: ignore[arg-type]
    low_ok = x > 0 if interval[0] == "(" else x >= 0
    high_ok = x < 1 if interval[-1] == ")" else x <= 1
    return low_ok and high_ok


def _require(ok: bool, name: str, value: object, expected: str) -> None:
    if not ok:
        raise ConfigError(f"{name} must be {expected}, got {value!r}")
