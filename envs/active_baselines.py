"""Baseline policies of the active-localization task and the evaluation protocol.

A policy maps an observation of :class:`~envs.active.ActiveLocalizationEnv` to
a meta-action index. :func:`random_policy`, :func:`keep_lane_policy` and
:func:`heuristic_policy` read nothing but the observation (the layout is in the
env's docstring). :func:`evaluate` runs a policy for a number of episodes on
each of the given world seeds and returns one :class:`EpisodeResult` per
episode; :func:`summarise` turns them into the table's mean and spread over
world seeds. :class:`LostTimerShaping` is a learner's training reward (potential-based
shaping of the lost timer).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from lgpr_common import ConfigError, check_positive, check_range

from .active_config import ActiveLocalizationConfig

Policy = Callable[[NDArray[np.float32]], int]
LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER = range(5)


@dataclass(frozen=True)
class ObsLayout:
    """Where each part of the observation vector sits (see the env's docstring)."""

    lanes: int
    n_weathers: int
    n_lookahead: int

    @classmethod
    def of(cls, config: ActiveLocalizationConfig) -> ObsLayout:
        return cls(config.world.lanes, len(config.weathers), len(config.lookahead))

    def target_lane(self, obs: NDArray) -> int:
        k = self.lanes
        return int(np.argmax(obs[8 + k : 8 + 2 * k]))

    def mapped(self, obs: NDArray) -> NDArray[np.bool_]:
        """``(lanes, n_lookahead)`` flags: lane mapped at each lookahead distance."""
        start = 8 + 2 * self.lanes + self.n_weathers + self.n_lookahead
        return obs[start:].reshape(self.lanes, self.n_lookahead) > 0.5


def random_policy(rng: np.random.Generator) -> Policy:
    """Uniformly random meta-actions from ``rng``."""
    return lambda obs: int(rng.integers(5))


def keep_lane_policy() -> Policy:
    """``IDLE`` always: keep the start lane and speed (the passive driver)."""
    return lambda obs: IDLE


def heuristic_policy(
    config: ActiveLocalizationConfig, look_index: int = 1, cruise_speed: float | None = None
) -> Policy:
    """Return to the mapped lane and slow down while the localizer is not confident.

    Reads the mapped-lane flags at ``lookahead[look_index]`` ahead of the estimate
    (20 m by default): if another lane is mapped there, change towards it; else,
    when the localizer is not confident, slow down (``SLOWER`` to the lowest
    speed), and when it is, return to ``cruise_speed`` (default: the start speed).
    """
    layout = ObsLayout.of(config)
    hi = config.speed_range[1]
    cruise = config.start_speed if cruise_speed is None else cruise_speed

    def policy(obs: NDArray[np.float32]) -> int:
        target = layout.target_lane(obs)
        lanes = np.flatnonzero(layout.mapped(obs)[:, look_index])
        changing = obs[6] > 0.5
        if len(lanes) and not changing:
            want = int(lanes[0])
            if want < target:
                return LANE_LEFT
            if want > target:
                return LANE_RIGHT
        v_cmd = float(obs[5]) * hi
        if obs[2] < 0.5 and v_cmd > config.speed_range[0] + 1e-6:
            return SLOWER
        if obs[2] > 0.5 and v_cmd < cruise - 1e-6:
            return FASTER
        return IDLE

    return policy


@dataclass(frozen=True)
class EpisodeResult:
    """One evaluated episode.

    Attributes
    ----------
    world_seed, episode : int, int
    ret : float
        Sum of rewards.
    localized_fraction : float
        Fraction of steps with ``|error| <= localized_m`` (2 m by default).
    metres : float
        True route distance driven [m].
    end : str
        ``"route_end"``, ``"lost"`` or ``"time_limit"``.
    steps : int
    trace : dict of arrays
        Per step: ``s`` (true route position [m]), ``lane_u`` (lane-centre path [m],
        without the driver's offset), ``speed`` [m/s], ``error`` [m], ``confident``,
        ``mapped_lane`` (at the truth), ``action``; only where ``keep_trace``.
    """

    world_seed: int
    episode: int
    ret: float
    localized_fraction: float
    metres: float
    end: str
    steps: int
    trace: dict[str, NDArray] = field(default_factory=dict)


def episode_seed(world_seed: int, episode: int) -> int:
    """The reset seed of an evaluated episode (the same for every policy)."""
    return int(np.random.SeedSequence([world_seed, episode, 0x6576616C]).generate_state(1)[0])


def run_episode(
    env: gym.Env, policy: Policy, world_seed: int, episode: int, keep_trace: bool = False
) -> EpisodeResult:
    """One episode of ``policy`` on world ``world_seed`` (a registered id's env, TimeLimit on)."""
    obs, info = env.reset(
        seed=episode_seed(world_seed, episode), options={"world_seed": world_seed}
    )
    start = info["route_position"]
    ret, localized, steps = 0.0, 0, 0
    rows: list[tuple[float, ...]] = []
    while True:
        action = policy(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        ret += reward
        localized += info["localized"]
        steps += 1
        if keep_trace:
            u = env.unwrapped._state.lane_u(env.unwrapped.config.world.lane_width)
            rows.append(
                (
                    info["route_position"],
                    u,
                    info["speed"],
                    info["localization_error"],
                    info["estimate_confident"],
                    info["mapped_lane"],
                    action,
                )
            )
        if terminated or truncated:
            break
    end = info["end"] if terminated else "time_limit"
    trace = {}
    if keep_trace:
        a = np.array(rows, dtype=np.float64)
        names = ("s", "lane_u", "speed", "error", "confident", "mapped_lane", "action")
        trace = {n: a[:, i] for i, n in enumerate(names)}
    return EpisodeResult(
        world_seed,
        episode,
        ret,
        localized / steps,
        info["route_position"] - start,
        end,
        steps,
        trace,
    )


def evaluate(
    env: gym.Env, policy: Policy, world_seeds: Sequence[int], episodes: int
) -> list[EpisodeResult]:
    """``episodes`` episodes of ``policy`` on each world seed."""
    return [run_episode(env, policy, w, e) for w in world_seeds for e in range(episodes)]


def summarise(results: Sequence[EpisodeResult]) -> dict[str, float]:
    """Mean and standard deviation over world seeds of the per-world means of the metrics."""
    worlds = sorted({r.world_seed for r in results})
    out: dict[str, float] = {"worlds": len(worlds), "episodes": len(results)}
    for name in ("ret", "localized_fraction", "metres"):
        per_world = [
            np.mean([getattr(r, name) for r in results if r.world_seed == w]) for w in worlds
        ]
        out[f"{name}_mean"] = float(np.mean(per_world))
        out[f"{name}_std"] = float(np.std(per_world, ddof=1)) if len(worlds) > 1 else 0.0
    out["lost_fraction"] = float(np.mean([r.end == "lost" for r in results]))
    out["finished_fraction"] = float(np.mean([r.end == "route_end" for r in results]))
    return out


class LostTimerShaping(gym.Wrapper):
    """Potential-based shaping of a learner's training reward (Ng, Harada and Russell, ICML 1999).

    ``r + gamma Phi(s') - Phi(s)`` with ``Phi(s) = -lost * f``, ``f`` the observation's
    time since the localizer was last confident as a fraction of ``lost_time_s``
    (entry 3), and ``Phi = 0`` at termination: the cost of the lost limit is felt
    step by step while the localizer is not confident, and refunded when it relocks,
    instead of arriving once, up to ``lost_time_s`` later (100 steps by default, the
    horizon of a 0.99 discount). Shaping of this form leaves the optimal policy
    unchanged (the terms telescope). For training only: evaluation scores every
    policy on the env's own reward (``examples/active_localization.py --shaping``).

    Parameters
    ----------
    env : gymnasium.Env
        An :class:`~envs.active.ActiveLocalizationEnv`, possibly wrapped.
    gamma : float
        The learner's discount, in (0, 1].
    weight : float
        ``Phi``'s scale, >= 0 (the env's ``reward.lost``: the lost penalty spread over
        the lost timer).
    """

    def __init__(self, env: gym.Env, gamma: float, weight: float) -> None:
        super().__init__(env)
        check_range("gamma", gamma, 0.0, 1.0)
        if gamma <= 0.0:
            raise ConfigError(f"gamma must lie in (0, 1], got {gamma!r}")
        check_positive("weight", weight, allow_zero=True)
        self.gamma, self.weight, self._phi = float(gamma), float(weight), 0.0

    def reset(self, **kwargs: Any) -> tuple[NDArray[np.float32], dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._phi = -self.weight * float(obs[3])
        return obs, info

    def step(self, action: Any) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        phi = 0.0 if terminated else -self.weight * float(obs[3])
        shaped = float(reward) + self.gamma * phi - self._phi
        self._phi = phi
        return obs, shaped, terminated, truncated, info
