"""Configuration of the LGPR localization environment: one frozen dataclass.

:class:`LGPREnvConfig` gathers the world, the map run, the query drive, the
action and observation layout, the speculative rendering buffer and the
optional localizer. It is validated in ``__post_init__``, built from plain data
with :meth:`LGPREnvConfig.from_dict` (unknown keys rejected by name) and
changed with :func:`dataclasses.replace` or :meth:`LGPREnvConfig.with_overrides`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from lgpr_common import (
    ConfigError,
    ConfigTypeError,
    FromDictMixin,
    check_choice,
    check_int,
    check_positive,
    check_range,
    config_from_dict,
)
from lgpr_common.limits import check_bytes
from lgpr_sim.driving.drive import check_drive_work
from lgpr_sim.driving.plan import DrivePlan, constant_speed
from lgpr_sim.driving.sweeps import RecordingConfig
from lgpr_sim.radar import RadarConfig
from lgpr_sim.route import straight_route
from lgpr_sim.weather import get_weather
from lgpr_sim.world import WorldConfig
from localizers.particle_filter.filter import ParticleFilterConfig
from localizers.registry import available_localizers, localizer_config_type
from localizers.sequence.matching import SequenceMatchConfig
from localizers.sequence.rerank import RerankConfig

ACTION_MODES = ("meta", "none")
QUERY_LANES = ("map", "other", "random")
MAX_SWEEPS_PER_STEP = 32
MAX_POSE_TOLERANCE = 0.05  # [m] a quarter of the texture lattice (0.2 m); see pose_tolerance


def _default_world() -> WorldConfig:
    return WorldConfig(route=straight_route(400.0), lanes=4)


def _default_drive() -> DrivePlan:
    return DrivePlan(speed=constant_speed(20.0), wander_std=0.1)


@dataclass(frozen=True)
class LGPREnvConfig(FromDictMixin):
    """Everything that defines an :class:`~envs.lgpr_env.LGPRLocalizationEnv`.

    Attributes
    ----------
    world : WorldConfig
        The road and its subsurface (default: a 400 m straight road with 4 lanes,
        small so that building the map run at the first reset takes about a second).
    world_seed : int
        Seed of the world (and of its map run).
    n_worlds : int
        Each reset picks world ``world_seed + j`` with ``j`` uniform in ``[0, n_worlds)``;
        map runs are cached per world, so keep this small.
    map_lane : int
        Lane of the map run (0 = leftmost).
    map_speed : float
        Steady speed of the map run [m/s].
    map_weather : str
        Weather preset of the map run.
    weather : str
        Weather preset of the query drive (``"sunny"``, ``"rainy"``, ``"snowy"``).
    query_lane : int | str
        Start lane of the query: a lane index, ``"map"`` (the map's lane), ``"other"``
        (a random lane other than the map's) or ``"random"``.
    start_range : tuple[float, float]
        The query starts with its array centre uniformly in this range of route
        distance [m] unless ``options["start_s"]`` is given.
    drive : DrivePlan
        The driver: ``speed.speeds[0]`` is the initial (and, in ``"meta"`` mode, the
        initially commanded) speed, ``speed.accel``/``decel``/``variation`` shape how
        the driver follows the commanded speed, ``wander_*`` and ``lane_offset`` the
        lateral wander, ``traffic`` the number of IDM vehicles. In ``"none"`` mode
        the whole speed profile and the lane changes (scheduled and random) are
        driven. ``start_lane``, ``start_s``, ``distance``, ``end_margin`` and
        ``sim_rate_hz`` are not used (the env steps at the radar's sweep rate).
    action_mode : str
        ``"meta"``: ``Discrete(5)`` highway-env meta-actions; ``"none"``: ``Discrete(1)``,
        the car follows ``drive``.
    speed_step : float
        Change of the commanded speed per ``FASTER``/``SLOWER`` [m/s].
    speed_range : tuple[float, float]
        Commanded speeds are clipped to this range [m/s].
    lane_change_duration : float
        Duration of a lane change started by an action [s].
    sweeps_per_step : int
        Radar sweeps per env step; with more than one the scan observation is
        ``(sweeps_per_step, channels, samples)``.
    buffer_size : int
        Most env steps rendered ahead at once (see the env's notes on speculative
        rendering); observations depend on it, so it is part of the config.
    min_batch : int
        Steps rendered ahead after a reset or a command change; doubles up to
        ``buffer_size`` while the commands stay the same.
    pose_tolerance : float
        Largest distance [m] between a served scan's channel ground points and the
        true ones of the same sweep (see the env's notes on speculative rendering):
        after a command change, scans rendered for the old commands are served while
        every channel lies within this distance of where it truly is; 0 re-renders
        at every change that moves the radar at all. At most ``MAX_POSE_TOLERANCE``.
    localizer : str
        ``"none"`` or any registered localizer name
        (:func:`localizers.registry.available_localizers`): a localizer run on every
        sweep, its estimate and error reported in ``info`` and the reward.
    sequence, rerank : SequenceMatchConfig, RerankConfig | None
        Settings of the sequence localizer (``sequence.causal`` must be True); ``rerank``
        also reaches every other localizer that reranks matcher candidates.
    particle_filter : ParticleFilterConfig
        Settings of the particle filter (the env's default has 1,000 particles).
    localizer_configs : Mapping[str, config]
        The config of any registered localizer by its name, as
        :class:`localizers.registry.LocalizerSettings` takes it (plain data is built into the
        type the localizer was registered with); an entry here overrides ``sequence`` or
        ``particle_filter``. A new localizer needs no new field.
    start_prior_std : float
        Standard deviation of the particle filter's start prior around the true start [m]
        (not used with ``options["unknown_start"]``).
    max_error : float
        Localization error at which the reward is clipped [m].
    end_margin : float
        The episode terminates when the array centre comes within this distance of the
        route end [m].
    radar : RadarConfig
    recording : RecordingConfig
        Array mounting (``array_offset``) and odometry error model (``trigger`` must be
        ``"time"``).
    """

    world: WorldConfig = field(default_factory=_default_world)
    world_seed: int = 0
    n_worlds: int = 1
    map_lane: int = 1
    map_speed: float = 20.0
    map_weather: str = "sunny"
    weather: str = "sunny"
    query_lane: int | str = "map"
    start_range: tuple[float, float] = (10.0, 100.0)
    drive: DrivePlan = field(default_factory=_default_drive)
    action_mode: str = "meta"
    speed_step: float = 5.0
    speed_range: tuple[float, float] = (10.0, 30.0)
    lane_change_duration: float = 3.0
    sweeps_per_step: int = 1
    buffer_size: int = 256
    min_batch: int = 16
    pose_tolerance: float = 0.005
    localizer: str = "none"
    sequence: SequenceMatchConfig = field(default_factory=SequenceMatchConfig)
    rerank: RerankConfig | None = field(default_factory=RerankConfig)
    particle_filter: ParticleFilterConfig = field(
        default_factory=lambda: ParticleFilterConfig(n_particles=1000)
    )
    localizer_configs: Mapping[str, Any] = field(default_factory=dict)
    start_prior_std: float = 2.0
    max_error: float = 10.0
    end_margin: float = 10.0
    radar: RadarConfig = field(default_factory=RadarConfig)
    recording: RecordingConfig = field(default_factory=RecordingConfig)

    def all_localizer_configs(self) -> dict[str, Any]:
        """Every localizer's config by name: ``sequence``, ``particle_filter``, then
        :attr:`localizer_configs` over them."""
        return {
            "sequence": self.sequence,
            "particle_filter": self.particle_filter,
            **self.localizer_configs,
        }

    def __post_init__(self) -> None:
        _check_type("world", self.world, WorldConfig)
        _check_type("drive", self.drive, DrivePlan)
        _check_type("radar", self.radar, RadarConfig)
        _check_type("recording", self.recording, RecordingConfig)
        _check_type("sequence", self.sequence, SequenceMatchConfig)
        _check_type("particle_filter", self.particle_filter, ParticleFilterConfig)
        if self.rerank is not None:
            _check_type("rerank", self.rerank, RerankConfig)
        check_int("world_seed", self.world_seed, 0)
        check_int("n_worlds", self.n_worlds, 1)
        lanes = self.world.lanes
        check_int("map_lane", self.map_lane, 0)
        if self.map_lane >= lanes:
            raise ConfigError(f"map_lane must be in [0, {lanes - 1}], got {self.map_lane}")
        check_range("map_speed [m/s]", self.map_speed, 2.0, 45.0)
        get_weather(self.map_weather)  # raises with a suggestion on a typo
        get_weather(self.weather)
        if isinstance(self.query_lane, str):
            if self.query_lane not in QUERY_LANES:
                raise ConfigError(
                    f"query_lane must be a lane index or one of {QUERY_LANES}, "
                    f"got {self.query_lane!r}"
                )
            if self.query_lane == "other" and lanes < 2:
                raise ConfigError("query_lane='other' needs a world with at least 2 lanes")
        else:
            check_int("query_lane", self.query_lane, 0)
            if self.query_lane >= lanes:
                raise ConfigError(f"query_lane must be in [0, {lanes - 1}], got {self.query_lane}")
        _check_pair("start_range [m]", self.start_range)
        length = self.world.route.length
        if not 0.0 <= self.start_range[0] <= self.start_range[1] <= length - self.end_margin - 1.0:
            raise ConfigError(
                f"start_range {self.start_range} m must lie inside "
                f"[0, {length - self.end_margin - 1.0}] "
                f"(route length {length} m minus end_margin {self.end_margin} m minus 1 m)"
            )
        check_choice("action_mode", self.action_mode, ACTION_MODES)
        check_positive("speed_step [m/s]", self.speed_step)
        _check_pair("speed_range [m/s]", self.speed_range)
        if not 1.0 <= self.speed_range[0] <= self.speed_range[1] <= 45.0:
            raise ConfigError(
                f"speed_range must satisfy 1 <= low <= high <= 45, got {self.speed_range}"
            )
        check_range("lane_change_duration [s]", self.lane_change_duration, 1.0, 10.0)
        check_int("sweeps_per_step", self.sweeps_per_step, 1)
        if self.sweeps_per_step > MAX_SWEEPS_PER_STEP:
            raise ConfigError(
                f"sweeps_per_step must be <= {MAX_SWEEPS_PER_STEP}, got {self.sweeps_per_step}"
            )
        check_int("buffer_size", self.buffer_size, 1)
        check_int("min_batch", self.min_batch, 1)
        if self.min_batch > self.buffer_size:
            raise ConfigError(
                f"min_batch ({self.min_batch}) must not exceed buffer_size ({self.buffer_size})"
            )
        check_range("pose_tolerance [m]", self.pose_tolerance, 0.0, MAX_POSE_TOLERANCE)
        check_choice("localizer", self.localizer, ("none", *available_localizers()))
        object.__setattr__(
            self, "localizer_configs", check_localizer_configs(self.localizer_configs)
        )
        if not self.sequence.causal:
            raise ConfigError(
                "the env runs the sequence localizer online: sequence.causal must be True"
            )
        check_positive("start_prior_std [m]", self.start_prior_std)
        check_positive("max_error [m]", self.max_error)
        check_positive("end_margin [m]", self.end_margin)
        reach = self.recording.array_offset + 45.0 * self.sweeps_per_step / self.radar.sweep_rate_hz
        if self.end_margin < reach + 1.0:
            raise ConfigError(
                f"end_margin {self.end_margin} m must exceed {reach + 1.0:.2f} m (array offset "
                "plus one step at 45 m/s plus 1 m) so that no channel leaves the route"
            )
        check_drive_work(self.drive, self.world.route.length)  # traffic, slowest speed
        n_particles = self.particle_filter.n_particles
        check_bytes(
            f"particle_filter state ({n_particles:.3g} particles x ~64 bytes)",
            64.0 * n_particles,
            hint="lower particle_filter.n_particles",
        )
        if self.recording.trigger != "time":
            raise ConfigError(
                f"the env sweeps in time (one sweep per 1/sweep_rate_hz); recording.trigger must "
                f"be 'time', got {self.recording.trigger!r}"
            )

    def with_overrides(self, overrides: dict[str, Any]) -> LGPREnvConfig:
        """A copy with fields replaced; a plain dict updates the nested config it names.

        Unknown keys raise ``ValueError`` naming the key (as :meth:`from_dict`).
        """
        if not overrides:
            return self
        return config_from_dict(type(self), overrides, base=self)


def _check_type(name: str, value: object, cls: type) -> None:
    if not isinstance(value, cls):
        raise ConfigTypeError(f"{name} must be a {cls.__name__}, got {type(value).__name__}")


def _check_pair(name: str, value: object) -> None:
    if not (isinstance(value, tuple) and len(value) == 2):
        raise ConfigError(f"{name} must be a (low, high) tuple, got {value!r}")
    for v in value:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ConfigTypeError(f"{name} must hold numbers, got {value!r}")
    if not value[0] <= value[1]:
        raise ConfigError(f"{name} must satisfy low <= high, got {value!r}")


def check_localizer_configs(configs: object) -> dict[str, Any]:
    """``localizer_configs`` checked: registered names, each value its localizer's config type
    (plain data built into it, unknown keys refused by name)."""
    if not isinstance(configs, Mapping):
        raise ConfigTypeError(
            f"localizer_configs must map localizer names to configs, got {type(configs).__name__}"
        )
    out = {}
    for name, value in configs.items():
        kind = localizer_config_type(name)  # UnknownNameError with a suggestion
        if kind is None:
            raise ConfigError(f"localizer_configs[{name!r}]: localizer {name!r} takes no config")
        if isinstance(value, Mapping):
            value = config_from_dict(kind, value)
        _check_type(f"localizer_configs[{name!r}]", value, kind)
        out[name] = value
    return out  # a plain dict: the config pickles (vector envs, a pickled env mid-episode)


def resolve_config(cls: type, config: object, overrides: dict[str, Any]) -> Any:
    """An env's config from what its constructor got: None (defaults), an instance of
    ``cls`` or plain data, then the keyword ``overrides`` over it (unknown keys refused)."""
    if config is None:
        config = cls()
    elif isinstance(config, dict):
        config = cls.from_dict(config)
    elif not isinstance(config, cls):
        article = "an" if cls.__name__[0] in "AEIOU" else "a"
        raise ConfigTypeError(
            f"config must be {article} {cls.__name__} or a dict, got {type(config).__name__}"
        )
    return config.with_overrides(overrides)


def check_reset_options(options: object, allowed: tuple[str, ...]) -> dict[str, Any]:
    """``reset``'s ``options`` as a fresh dict: None or a dict whose keys are ``allowed``."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise ConfigTypeError(f"options must be a dict or None, got {type(options).__name__}")
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ConfigError(f"unknown reset option {unknown[0]!r}; allowed: {', '.join(allowed)}")
    return dict(options)
