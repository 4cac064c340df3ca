"""The particle filter's estimate: an :class:`~localizers.base.Estimate` with its uncertainty."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from localizers.base import Estimate

__all__ = ["ParticleEstimate"]


@dataclass(frozen=True)
class ParticleEstimate(Estimate):
    """An :class:`~localizers.base.Estimate` with the particle filter's uncertainty.

    Attributes
    ----------
    mode_weight : float
        Fraction of the particle weight in the tracked mode (the estimate).
    std_m : float
        Along-track standard deviation of the tracked mode [m].
    interval_m : tuple[float, float]
        95 % interval of the along-track position [m]: of the tracked mode when
        it holds at least 95 % of the weight, of the whole cloud otherwise.
        The hybrid rescales the tracked mode's ``std_m`` and interval about the
        estimate (``HybridConfig.interval_scale``).
    scan_rejected : str | None
        Why the scan was not used (``"non-finite"``, ``"constant"``), else ``None``.
        A rejected scan does not change the belief beyond the odometry motion.
    diagnostics : dict[str, float]
        ``snr`` (match SNR ``m``), ``weight_ratio`` (``w_fast / w_slow``),
        ``injected`` (fraction of particles replaced), ``z_mean`` (weighted
        mean standardised similarity), ``switched`` (1.0 if the estimate moved
        to another mode at this update), ``track_llr`` (running log odds that
        the filter is tracking rather than lost; confident needs it >= 0).
    """

    mode_weight: float = 1.0
    std_m: float = 0.0
    interval_m: tuple[float, float] = (math.nan, math.nan)
    scan_rejected: str | None = None
    diagnostics: dict[str, float] = field(default_factory=dict)
