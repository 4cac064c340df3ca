"""Configuration of the active-localization task: one frozen dataclass.

:class:`ActiveLocalizationConfig` gathers the road and its partial map, the
episode draws (weather, lateral offset, start lane), the car's commands, the
localizer and the reward weights of
:class:`~envs.active.ActiveLocalizationEnv`. It is validated in
``__post_init__``, built from plain data with
:meth:`ActiveLocalizationConfig.from_dict` (unknown keys rejected by name) and
changed with :func:`dataclasses.replace` or
:meth:`ActiveLocalizationConfig.with_overrides`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from lgpr_common import (
    ConfigError,
    ConfigTypeError,
    check_int,
    check_positive,
    check_range,
    config_from_dict,
)
from lgpr_sim.driving.sweeps import RecordingConfig
from lgpr_sim.radar import RadarConfig
from lgpr_sim.route import straight_route
from lgpr_sim.weather import get_weather
from lgpr_sim.world import WorldConfig
from localizers import ParticleFilterConfig
from localizers.registry import available_localizers

from .config import check_localizer_configs

#: Route distances ahead of the estimate [m] at which the observation gives the mapped lanes.
DEFAULT_LOOKAHEAD = (0.0, 20.0, 40.0, 80.0, 120.0)


def _default_world() -> WorldConfig:
    return WorldConfig(route=straight_route(600.0), lanes=3)


def _default_filter() -> ParticleFilterConfig:
    return ParticleFilterConfig(n_particles=300)


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the per-step reward of the active-localization env.

    ``r = progress * ds - error * min(|e|, max_error) - lane_change * [lane change
    started] - speed_change * [commanded speed changed] - lost * [episode ended lost]``

    Attributes
    ----------
    progress : float
        Reward per metre of true progress along the route [1/m].
    error : float
        Penalty per metre of along-track localization error, per step [1/m].
    max_error : float
        The error is clipped here [m].
    lane_change : float
        Penalty per lane change started (a manoeuvre).
    speed_change : float
        Penalty per change of the commanded speed.
    lost : float
        Penalty when the episode ends because the localizer was lost too long.
    """

    progress: float = 0.05
    error: float = 0.02
    max_error: float = 10.0
    lane_change: float = 0.2
    speed_change: float = 0.02
    lost: float = 5.0

    def __post_init__(self) -> None:
        for name in ("progress", "error", "lane_change", "speed_change", "lost"):
            check_positive(f"reward.{name}", getattr(self, name), allow_zero=True)
        check_positive("reward.max_error [m]", self.max_error)


@dataclass(frozen=True)
class ActiveLocalizationConfig:
    """Everything that defines an :class:`~envs.active.ActiveLocalizationEnv`.

    Attributes
    ----------
    world : WorldConfig
        The road and its subsurface (default: a 600 m straight road with 3 lanes).
    world_seed, n_worlds : int, int
        Each reset picks world ``world_seed + j``, ``j`` uniform in ``[0, n_worlds)``
        (``options["world_seed"]`` sets it). Maps and localizers are cached per world.
    stretch_range : tuple[float, float]
        Lengths [m] of the map's stretches: the survey drive that made the map kept
        one lane along each stretch, a different lane from one stretch to the next.
    transition_m : float
        Length [m] of the survey drive's lane change between two stretches.
    map_spacing : float
        Along-track spacing of the map scans [m].
    map_weather : str
        Weather of the survey drive.
    weathers : tuple[str, ...]
        The episode's weather is drawn uniformly from these presets.
    lateral_offset_max : float
        The driver's offset from the lane centre is drawn uniformly in
        ``[-lateral_offset_max, lateral_offset_max]`` per episode [m]
        (the radar's channels are 0.14 m apart).
    start_range : tuple[float, float]
        Route distance of the start [m], drawn uniformly.
    start_speed : float
        Initial and initially commanded speed [m/s].
    speed_step, speed_range : float, tuple[float, float]
        ``FASTER``/``SLOWER`` change the commanded speed by ``speed_step`` within
        ``speed_range`` [m/s].
    accel, decel : float, float
        The driver's acceleration and braking towards the commanded speed [m/s^2].
    lane_change_duration : float
        Duration of a minimum-jerk lane change [s].
    step_s : float
        Time per env step [s]; the localizer takes one radar sweep per step (the
        radar sweeps at 126 Hz, the onboard localizer runs at ``1 / step_s``).
    lookahead : tuple[float, ...]
        Distances ahead of the localizer's estimate [m] at which the observation
        gives which lanes are mapped, as a navigation map would.
    localizer : str
        Registered localizer name (:func:`localizers.registry.available_localizers`):
        ``"particle_filter"``, or ``"hybrid"`` where it is registered.
    particle_filter : ParticleFilterConfig
        The particle filter's settings.
    localizer_configs : Mapping[str, config]
        The config of any registered localizer by name (``{"hybrid": HybridConfig(...)}``),
        as :class:`envs.config.LGPREnvConfig` takes it; overrides ``particle_filter``.
    start_prior_std : float
        Standard deviation of the localizer's start prior around the true start [m].
    lost_error_m : float
        A step counts as lost when the localizer is not ``confident`` or its error
        exceeds this [m].
    lost_time_s : float
        The episode terminates after this long lost without a break [s].
    end_margin : float
        The episode terminates this far before the route end [m].
    localized_m : float
        Error [m] within which a step counts as localized in ``info`` (the metric).
    reward : RewardWeights
    min_batch, buffer_size : int, int
        Steps rendered ahead after a command change, doubling up to ``buffer_size``
        while the commands stay the same.
    radar : RadarConfig
    recording : RecordingConfig
        Its ``odometry`` is the odometry error model (scale error per episode, noise).
    """

    world: WorldConfig = field(default_factory=_default_world)
    world_seed: int = 0
    n_worlds: int = 4
    stretch_range: tuple[float, float] = (150.0, 250.0)
    transition_m: float = 30.0
    map_spacing: float = 0.25
    map_weather: str = "sunny"
    weathers: tuple[str, ...] = ("sunny", "rainy", "snowy")
    lateral_offset_max: float = 0.2
    start_range: tuple[float, float] = (10.0, 30.0)
    start_speed: float = 20.0
    speed_step: float = 5.0
    speed_range: tuple[float, float] = (10.0, 30.0)
    accel: float = 1.5
    decel: float = 3.0
    lane_change_duration: float = 2.0
    step_s: float = 0.1
    lookahead: tuple[float, ...] = DEFAULT_LOOKAHEAD
    localizer: str = "particle_filter"
    particle_filter: ParticleFilterConfig = field(default_factory=_default_filter)
    localizer_configs: Mapping[str, Any] = field(default_factory=dict)
    start_prior_std: float = 2.0
    lost_error_m: float = 5.0
    lost_time_s: float = 10.0
    end_margin: float = 10.0
    localized_m: float = 2.0
    reward: RewardWeights = field(default_factory=RewardWeights)
    min_batch: int = 8
    buffer_size: int = 64
    radar: RadarConfig = field(default_factory=RadarConfig)
    recording: RecordingConfig = field(default_factory=RecordingConfig)

    def __post_init__(self) -> None:
        for name, cls in (
            ("world", WorldConfig),
            ("radar", RadarConfig),
            ("recording", RecordingConfig),
            ("reward", RewardWeights),
            ("particle_filter", ParticleFilterConfig),
        ):
            if not isinstance(getattr(self, name), cls):
                raise ConfigTypeError(
                    f"{name} must be a {cls.__name__}, got {type(getattr(self, name)).__name__}"
                )
        object.__setattr__(
            self, "localizer_configs", check_localizer_configs(self.localizer_configs)
        )
        check_int("world_seed", self.world_seed, 0)
        check_int("n_worlds", self.n_worlds, 1)
        if self.world.lanes < 2:
            raise ConfigError(
                f"the task needs at least 2 lanes, got world.lanes={self.world.lanes}"
            )
        length = self.world.route.length
        _check_pair("stretch_range [m]", self.stretch_range, 10.0, length)
        check_range("transition_m [m]", self.transition_m, 1.0, self.stretch_range[0])
        check_range("map_spacing [m]", self.map_spacing, 0.05, 2.0)
        get_weather(self.map_weather)
        if not isinstance(self.weathers, tuple) or not self.weathers:
            raise ConfigError(f"weathers must be a non-empty tuple of names, got {self.weathers!r}")
        for name in self.weathers:
            get_weather(name)  # raises with a suggestion on a typo
        check_range("lateral_offset_max [m]", self.lateral_offset_max, 0.0, 1.0)
        _check_pair("start_range [m]", self.start_range, 5.0, length - self.end_margin - 20.0)
        _check_pair("speed_range [m/s]", self.speed_range, 1.0, 45.0)
        check_range("start_speed [m/s]", self.start_speed, *self.speed_range)
        check_positive("speed_step [m/s]", self.speed_step)
        check_positive("accel [m/s^2]", self.accel)
        check_positive("decel [m/s^2]", self.decel)
        check_range("lane_change_duration [s]", self.lane_change_duration, 0.5, 10.0)
        check_range("step_s [s]", self.step_s, 1.0 / self.radar.sweep_rate_hz, 1.0)
        if not isinstance(self.lookahead, tuple) or not self.lookahead:
            raise ConfigError(f"lookahead must be a non-empty tuple [m], got {self.lookahead!r}")
        for d in self.lookahead:
            check_range("lookahead distance [m]", d, 0.0, length)
        names = available_localizers()
        if self.localizer not in names:
            raise ConfigError(f"localizer must be one of {names}, got {self.localizer!r}")
        check_positive("start_prior_std [m]", self.start_prior_std)
        check_positive("lost_error_m [m]", self.lost_error_m)
        check_positive("lost_time_s [s]", self.lost_time_s)
        check_range("end_margin [m]", self.end_margin, 2.0, length / 4)
        check_positive("localized_m [m]", self.localized_m)
        check_int("min_batch", self.min_batch, 1)
        check_int("buffer_size", self.buffer_size, 1)
        if self.min_batch > self.buffer_size:
            raise ConfigError(
                f"min_batch ({self.min_batch}) must not exceed buffer_size ({self.buffer_size})"
            )

    @property
    def n_obs(self) -> int:
        """Length of the observation vector (see the env's docstring)."""
        lanes = self.world.lanes
        return 8 + 2 * lanes + len(self.weathers) + (lanes + 1) * len(self.lookahead)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ActiveLocalizationConfig:
        """Build from plain data (JSON, CLI), rejecting unknown keys at every level.

        Examples
        --------
        >>> ActiveLocalizationConfig.from_dict({"weathers": ["rainy"]}).weathers
        ('rainy',)
        >>> ActiveLocalizationConfig.from_dict({"wethers": ["rainy"]})
        Traceback (most recent call last):
        ...
        lgpr_common.errors.ConfigError: unknown key 'wethers' for ActiveLocalizationConfig ...
        """
        return config_from_dict(cls, data)

    def with_overrides(self, overrides: dict[str, Any]) -> ActiveLocalizationConfig:
        """A copy with fields replaced; a plain dict updates the nested config it names."""
        if not overrides:
            return self
        return config_from_dict(type(self), overrides, base=self)


def _check_pair(name: str, value: object, lo: float, hi: float) -> None:
    if not (isinstance(value, tuple) and len(value) == 2):
        raise ConfigError(f"{name} must be a (low, high) tuple, got {value!r}")
    for v in value:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ConfigTypeError(f"{name} must hold numbers, got {value!r}")
    if not lo <= value[0] <= value[1] <= hi:
        raise ConfigError(f"{name} must satisfy {lo} <= low <= high <= {hi:g}, got {value!r}")
