"""Active localization: the agent's driving decides whether the LGPR localizer stays locked."""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from lgpr_common import ConfigError, ConfigTypeError
from lgpr_sim.forward import ScanSession
from lgpr_sim.weather import get_weather
from localizers.base import Estimate, Localizer
from localizers.registry import LocalizerSettings, build_localizer

from .active_config import ActiveLocalizationConfig
from .active_drive import META_ACTIONS, CarState, Dynamics, command, simulate_ahead
from .active_map import MapSpec, PartialMap, channel_points, get_partial_map
from .config import check_reset_options, resolve_config

RESET_OPTIONS = ("world_seed", "weather", "lane", "start_s", "lateral_offset")
#: Most worlds (map and localizer, about 100 MB each at full size) an env keeps; it keeps
#: ``min(max(4, n_worlds), WORLDS_KEPT_MAX)``, so a training env never rebuilds one.
WORLDS_KEPT_MAX = 64
INTERVAL_SCALE_M = 100.0  # [m] interval widths are reported as width / this, clipped to 1
SCAN_STREAM = 0x7363616E  # "scan": SeedSequence entropy of the per-batch scan generators


class ActiveLocalizationEnv(gym.Env[NDArray[np.float32], np.int64]):
    """Drive a multi-lane road whose LGPR map covers one lane per stretch, and stay localized.

    Description
    -----------
    Localization is usually passive: the localizer takes whatever scans the
    driving gives it. Active localization lets the controller choose actions
    that keep or regain the fix (Burgard, Fox and Thrun, "Active mobile robot
    localization", IJCAI 1997; Fox, Burgard and Thrun, "Active Markov
    localization for mobile robots", Robotics and Autonomous Systems 25, 1998),
    and trades that against getting somewhere: coastal navigation plans paths
    that keep the robot where its sensors localize it (Roy and Thrun, "Coastal
    navigation with mobile robots", NIPS 1999), and later work learns such
    policies by reinforcement learning on top of a Bayes filter's belief
    (Chaplot, Parisotto and Salakhutdinov, "Active Neural Localization", ICLR
    2018; Gottipati et al., "Deep Active Localization", IEEE RA-L 2019). Here
    the sensor is an LGPR and the choice is the one a driver has: the lane and
    the speed.

    The road has several lanes; its prior map (:mod:`envs.active_map`) is one
    survey drive that kept one lane along each stretch (150-250 m by default)
    and changed to a neighbouring lane between stretches, so each lane is mapped on some
    stretches only. Away from the mapped lane the scans no longer match the map
    (the array is 1.4 m wide, a lane 4 m) and the localizer dead-reckons on
    odometry until it reports that it is no longer ``confident``. The attached
    localizer (``config.localizer``, built with
    :func:`localizers.registry.build_localizer`; the particle filter by default)
    is updated with one radar sweep and the odometry every step. Each episode
    draws the world (of ``n_worlds``), the weather (of ``weathers``; the map is
    sunny), the driver's lateral offset in the lane, the start lane and the start
    position from the env's ``np_random``.

    Action Space
    ------------
    ``Discrete(5)``, highway-env's meta-actions ``0 LANE_LEFT, 1 IDLE,
    2 LANE_RIGHT, 3 FASTER, 4 SLOWER``. A lane action starts a
    ``lane_change_duration`` minimum-jerk change to the neighbouring lane unless
    one is in progress or there is no lane there (then it does nothing);
    ``FASTER``/``SLOWER`` change the commanded speed by ``speed_step`` within
    ``speed_range``; the driver ramps to it at ``accel``/``decel``.

    Observation Space
    -----------------
    ``Box(-1, 1, (n_obs,), float32)`` with, in order (``L`` route length, ``K``
    lanes, ``W`` weathers, ``A`` lookahead distances):

    * ``0`` the localizer's estimate as a fraction of the route, ``est / L``;
    * ``1`` the width of its 95 % interval / 100 m, clipped to 1 (from
      ``Estimate.interval_m`` where the localizer reports it, else 4 standard
      deviations from ``covariance``);
    * ``2`` its ``confident`` flag (0/1);
    * ``3`` time since it was last confident / ``lost_time_s``, clipped to 1;
    * ``4`` the odometry speed / ``speed_range[1]``, ``5`` the commanded speed / the same;
    * ``6`` a lane change in progress (0/1), ``7`` its progress ``[0, 1]``;
    * ``8 .. 8+K`` the lane the car is in (one-hot), ``8+K .. 8+2K`` the target lane;
    * the weather (one-hot over ``weathers``: a rain or snow sensor; all zero for an
      ``options["weather"]`` outside ``weathers``);
    * ``A`` entries: where the mapped lane is at ``est + lookahead[j]`` relative to the
      target lane, ``(mapped - target) / (K - 1)`` (0 off the map);
    * ``K x A`` flags, lane-major: lane ``i`` is mapped at ``est + lookahead[j]``.

    The last two are the navigation map read at the localizer's estimate, never at the
    truth.

    No entry holds the true position or the error: those are in ``info``
    (``route_position``, ``localization_error``, ``localized``). The lane
    entries are what a lane-keeping camera gives.

    Rewards
    -------
    Per step (weights in :class:`~envs.active_config.RewardWeights`, defaults in brackets)::

        r = progress * ds                       [0.05 per m]
          - error * min(|e|, max_error)         [0.02 per m of error, clipped at 10 m]
          - lane_change * (a lane change started)       [0.2]
          - speed_change * (the commanded speed changed) [0.02]
          - lost * (the episode ends lost)              [5]

    ``ds`` is the true distance driven this step and ``e`` the along-track error of
    the localizer's estimate [m]. At 20 m/s a step (0.1 s) earns 0.1 for progress;
    an error of 5 m costs as much.

    Starting State
    --------------
    The array centre starts at a route distance uniform in ``start_range`` [m], in a
    uniformly drawn lane, at ``start_speed``, with a lateral offset uniform in
    ``+-lateral_offset_max``; the localizer starts from a prior
    ``N(true start, start_prior_std^2)`` (a GNSS fix before the drive).
    ``reset(options=...)`` accepts ``world_seed``, ``weather``, ``lane``,
    ``start_s`` [m] and ``lateral_offset`` [m].

    Episode End
    -----------
    Terminated when the array centre comes within ``end_margin`` of the route end
    (``info["end"] == "route_end"``) or when the localizer has been lost for
    ``lost_time_s`` without a break (``"lost"``; a step is lost when the localizer
    is not ``confident`` or its error exceeds ``lost_error_m``). Truncation comes
    from ``max_episode_steps`` of the registered id, not from the env.

    Arguments
    ---------
    ``render_mode``: None or ``"rgb_array"`` (the road around the car with the
    mapped lanes, the true and estimated positions and the interval, and the
    whole route's map layout). ``config``: an
    :class:`~envs.active_config.ActiveLocalizationConfig` or a dict for its
    ``from_dict``; keyword overrides replace its fields (``localizer="hybrid"``,
    ``weathers=("rainy",)``, ...), unknown names raise ``ValueError``.

    Notes
    -----
    Scans are rendered ahead: the dynamics are deterministic given the commands,
    so the env simulates the next ``min_batch`` steps (doubling up to
    ``buffer_size`` while the commands stay the same) and renders their scans in
    one forward-model call; a command change discards the rest of the batch. The
    served scan is always the scan at the true pose of its step. A batch's radar
    noise comes from a generator keyed by the episode, its first step and its
    length, so observations are a deterministic function of the seed and the
    actions (same seed, same bytes).

    The localizer runs at ``1 / step_s`` (10 Hz), one sweep of the 126 Hz radar
    per update: an onboard localizer with a compute budget, and what makes 1,000
    env steps per second possible with the localizer in the loop
    (``benchmarks/bench_env.py``).

    Version History
    ---------------
    * v0: initial version.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        render_mode: str | None = None,
        config: ActiveLocalizationConfig | dict[str, Any] | None = None,
        **overrides: Any,
    ) -> None:
        self.config = cfg = resolve_config(ActiveLocalizationConfig, config, overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.observation_space = spaces.Box(-1.0, 1.0, (cfg.n_obs,), np.float32)
        self.action_space = spaces.Discrete(len(META_ACTIONS))
        lo, hi = cfg.speed_range
        self._dyn = Dynamics(
            cfg.step_s,
            cfg.accel,
            cfg.decel,
            cfg.lane_change_duration,
            cfg.world.lanes,
            cfg.speed_step,
            lo,
            hi,
        )
        self._lookahead = np.asarray(cfg.lookahead, dtype=np.float64)
        self._worlds: OrderedDict[int, tuple[PartialMap, Localizer]] = OrderedDict()
        self._worlds_kept = min(max(4, cfg.n_worlds), WORLDS_KEPT_MAX)
        self.map: PartialMap | None = None
        self.localizer: Localizer | None = None
        self._state: CarState | None = None
        self._done = True
        self.scan_renders = 0  # forward-model calls since the env was made

    # -- Gymnasium API ---------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        opts = _check_options(options)
        cfg, rng = self.config, self.np_random
        world_seed = _opt_int(opts, "world_seed", cfg.world_seed + int(rng.integers(cfg.n_worlds)))
        w_index = int(rng.integers(len(cfg.weathers)))
        self.weather_name = str(opts.get("weather", cfg.weathers[w_index]))
        weather = get_weather(self.weather_name)
        self._weather_index = (
            cfg.weathers.index(self.weather_name) if self.weather_name in cfg.weathers else -1
        )
        lane = _opt_int(opts, "lane", int(rng.integers(cfg.world.lanes)))
        if lane >= cfg.world.lanes:
            raise ConfigError(f"options['lane'] must be in [0, {cfg.world.lanes - 1}], got {lane}")
        start_s = _opt_float(
            opts,
            "start_s",
            float(rng.uniform(*cfg.start_range)),
            5.0,
            cfg.world.route.length - cfg.end_margin - 5.0,
        )
        lim = cfg.lateral_offset_max
        offset = float(rng.uniform(-lim, lim)) if lim > 0 else 0.0
        self.lateral_offset = _opt_float(opts, "lateral_offset", offset, -1.0, 1.0)
        scan_rng, odo_rng, loc_rng = rng.spawn(3)
        self.world_seed = world_seed
        self.map, self.localizer = self._world(world_seed)
        self.localizer.set_start(loc_rng, start_s, cfg.start_prior_std)
        self.localizer.reset()
        self._session = ScanSession(self.map.world, weather, cfg.radar, scan_rng)
        self._scan_key = int(scan_rng.integers(0, 2**63 - 1))
        self._odo_rng = odo_rng
        self._odo_scale = 1.0 + cfg.recording.odometry.scale_std * float(odo_rng.standard_normal())
        self._state = CarState(start_s, lane, lane, None, cfg.start_speed, cfg.start_speed)
        self._ahead: list[CarState] = []
        self._ahead_ds: list[float] = []
        self._ahead_scans: NDArray | None = None
        self._ahead_i = 0
        self._batch = cfg.min_batch
        self._k = 0
        self._lost_s = 0.0
        self._since_confident_s = 0.0
        self._done = False
        self._trace: list[tuple[float, float, float, float]] = []
        scan = self._render_now()
        estimate = self.localizer.update(scan, np.zeros(2))
        obs, info = self._observe(estimate, 0.0, None)
        return obs, info

    def step(self, action: Any) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        if self._state is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        if self._done:
            raise gym.error.ResetNeeded("the episode has terminated; call reset() before step()")
        if not self.action_space.contains(action):
            raise ConfigError(
                f"invalid action {action!r}: expected an int in [0, 4] "
                f"({', '.join(f'{i} {n}' for i, n in enumerate(META_ACTIONS))})"
            )
        cfg, w = self.config, self.config.reward
        old = self._state
        new = command(old, META_ACTIONS[int(action)], self._dyn)
        lane_started = new.tau == 0.0 and old.tau is None
        speed_changed = new.v_cmd != old.v_cmd
        if new is not old:
            self._state = new
            self._drop_ahead()
        scan, ds = self._next()
        ds_odo = ds * self._odo_scale + cfg.recording.odometry.distance_noise * math.sqrt(
            ds
        ) * float(self._odo_rng.standard_normal())
        estimate = self.localizer.update(scan, np.array([ds_odo, 0.0]))
        self._k += 1
        end = None
        if self._state.s >= self.map.world.length - cfg.end_margin:
            end = "route_end"
        error = float(estimate.position) - self._state.s
        lost = not estimate.confident or abs(error) > cfg.lost_error_m
        self._lost_s = self._lost_s + cfg.step_s if lost else 0.0
        if end is None and self._lost_s >= cfg.lost_time_s - 1e-9:
            end = "lost"
        obs, info = self._observe(estimate, ds_odo, end)
        reward = (
            w.progress * ds
            - w.error * min(abs(error), w.max_error)
            - w.lane_change * lane_started
            - w.speed_change * speed_changed
            - w.lost * (end == "lost")
        )
        info["manoeuvre"] = bool(lane_started or speed_changed)
        self._done = end is not None
        return obs, float(reward), self._done, False, info

    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self._state is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        from .active_render import draw_frame

        return draw_frame(self)

    # -- internals -------------------------------------------------------------------
    def _world(self, world_seed: int) -> tuple[PartialMap, Localizer]:
        """The map and localizer of a world, built on first use (kept per env, LRU)."""
        if world_seed in self._worlds:
            self._worlds.move_to_end(world_seed)
            return self._worlds[world_seed]
        cfg = self.config
        m = get_partial_map(
            MapSpec(
                cfg.world,
                world_seed,
                cfg.stretch_range,
                cfg.transition_m,
                cfg.map_spacing,
                cfg.map_weather,
                cfg.radar,
            )
        )
        settings = LocalizerSettings(
            configs={"particle_filter": cfg.particle_filter, **cfg.localizer_configs}
        )
        rng = np.random.default_rng(world_seed)  # replaced by set_start at every reset
        loc = build_localizer(cfg.localizer, m.scans, m.positions, rng=rng, settings=settings)
        self._worlds[world_seed] = (m, loc)
        while len(self._worlds) > self._worlds_kept:
            self._worlds.popitem(last=False)
        return m, loc

    def _u(self, state: CarState) -> float:
        return state.lane_u(self.config.world.lane_width) + self.lateral_offset

    def _render_states(self, states: list[CarState], first_step: int) -> NDArray:
        s = np.fromiter((st.s for st in states), np.float64, len(states))
        u = np.fromiter((self._u(st) for st in states), np.float64, len(states))
        seed = np.random.SeedSequence([self._scan_key, SCAN_STREAM, first_step, len(states)])
        su, axis = channel_points(s, u, self.config.radar)
        self.scan_renders += 1
        return self._session.render_checked(su, axis, np.random.default_rng(seed))

    def _render_now(self) -> NDArray:
        return self._render_states([self._state], 0)[0]

    def _drop_ahead(self) -> None:
        self._ahead, self._ahead_ds, self._ahead_scans = [], [], None
        self._ahead_i = 0
        self._batch = self.config.min_batch

    def _next(self) -> tuple[NDArray, float]:
        """Advance to the next step's state; its scan and the distance driven [m]."""
        if self._ahead_i >= len(self._ahead):
            if self._ahead:  # the last batch was served to its end: the next may be longer
                self._batch = min(2 * self._batch, self.config.buffer_size)
            limit = self.map.world.length - self.config.end_margin
            self._ahead, self._ahead_ds = simulate_ahead(self._state, self._batch, self._dyn, limit)
            self._ahead_scans = self._render_states(self._ahead, self._k + 1)
            self._ahead_i = 0
        i = self._ahead_i
        self._ahead_i += 1
        self._state = self._ahead[i]
        return self._ahead_scans[i], self._ahead_ds[i]

    def _observe(
        self, estimate: Estimate, ds_odo: float, end: str | None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        cfg, st, m = self.config, self._state, self.map
        length, lanes, hi = m.world.length, cfg.world.lanes, cfg.speed_range[1]
        est = float(estimate.position)
        width = interval_width(estimate)
        confident = bool(estimate.confident)
        self._since_confident_s = 0.0 if confident else self._since_confident_s + cfg.step_s
        obs = np.zeros(cfg.n_obs, np.float32)
        obs[0] = min(max(est / length, 0.0), 1.0)
        obs[1] = min(width / INTERVAL_SCALE_M, 1.0)
        obs[2] = confident
        obs[3] = min(self._since_confident_s / cfg.lost_time_s, 1.0)
        obs[4] = min(max(ds_odo / cfg.step_s / hi, 0.0), 1.0)
        obs[5] = st.v_cmd / hi
        obs[6] = st.tau is not None
        obs[7] = 0.0 if st.tau is None else st.tau
        here = st.current_lane()
        obs[8 + here] = 1.0
        obs[8 + lanes + st.target] = 1.0
        j = 8 + 2 * lanes
        if self._weather_index >= 0:
            obs[j + self._weather_index] = 1.0
        j += len(cfg.weathers)
        ahead = m.mapped_lane(est + self._lookahead)
        n_look = len(self._lookahead)
        obs[j : j + n_look] = np.where(ahead >= 0, (ahead - st.target) / (lanes - 1), 0.0)
        obs[j + n_look :] = (ahead[None, :] == np.arange(lanes)[:, None]).ravel()
        error = est - st.s
        true_lane = int(m.mapped_lane(np.array([st.s]))[0])
        info: dict[str, Any] = {
            "route_position": st.s,
            "estimate_position": est,
            "localization_error": error,
            "localized": abs(error) <= cfg.localized_m,
            "estimate_confident": confident,
            "interval_width_m": width,
            "lane": here,
            "target_lane": st.target,
            "mapped_lane": true_lane,
            "in_mapped_lane": here == true_lane,
            "speed": st.v,
            "commanded_speed": st.v_cmd,
            "lateral_offset": self.lateral_offset,
            "weather": self.weather_name,
            "world_seed": self.world_seed,
            "step": self._k,
            "lost_s": self._lost_s,
            "end": end,
        }
        self._trace.append((st.s, est, width, float(st.lane_u(cfg.world.lane_width))))
        if len(self._trace) > 4096:  # the renderer reads only the last entry
            del self._trace[:2048]
        return obs, info


def interval_width(estimate: Estimate) -> float:
    """Width [m] of the localizer's own 95 % interval: ``interval_m`` where it reports one,
    else 4 standard deviations of the position from ``covariance``, else infinity."""
    interval = getattr(estimate, "interval_m", None)
    if interval is not None:
        return float(interval[1] - interval[0])
    if estimate.covariance is not None:
        return 4.0 * math.sqrt(max(float(estimate.covariance[0, 0]), 0.0))
    return math.inf


def _check_options(options: dict[str, Any] | None) -> dict[str, Any]:
    options = check_reset_options(options, RESET_OPTIONS)
    if "weather" in options and not isinstance(options["weather"], str):
        raise ConfigTypeError(f"options['weather'] must be a str, got {options['weather']!r}")
    return options


def _opt_int(opts: dict[str, Any], name: str, default: int) -> int:
    if name not in opts:
        return default
    value = opts[name]
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise ConfigTypeError(f"options[{name!r}] must be an int >= 0, got {value!r}")
    return int(value)


def _opt_float(opts: dict[str, Any], name: str, default: float, lo: float, hi: float) -> float:
    if name not in opts:
        return default
    value = opts[name]
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ConfigTypeError(f"options[{name!r}] must be a number, got {value!r}")
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ConfigError(f"options[{name!r}] must lie in [{lo}, {hi:.1f}], got {value!r}")
    return float(value)
