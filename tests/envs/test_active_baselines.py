"""Baselines of the active-localization task, its evaluation protocol and a few PPO steps."""

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers the ids)
from envs.active_baselines import (
    FASTER,
    IDLE,
    LANE_LEFT,
    LANE_RIGHT,
    SLOWER,
    LostTimerShaping,
    ObsLayout,
    evaluate,
    heuristic_policy,
    keep_lane_policy,
    random_policy,
    summarise,
)
from envs.active_config import ActiveLocalizationConfig

ID = "lgpr_sim/LGPRActiveLocalization-v0"
SMALL = {
    "world": {"route": {"segments": [{"kind": "straight", "length": 200.0}]}, "lanes": 3},
    "stretch_range": (60.0, 90.0),
    "radar": {"samples": 48, "time_window_ns": 16.0},
    "particle_filter": {"n_particles": 100},
}


def _obs(config, target, mapped_lane, confident, v_cmd, changing=False):
    lay = ObsLayout.of(config)
    obs = np.zeros(config.n_obs, np.float32)
    obs[2] = confident
    obs[5] = v_cmd / config.speed_range[1]
    obs[6] = changing
    obs[8 + lay.lanes + target] = 1.0
    flags = np.zeros((lay.lanes, lay.n_lookahead), np.float32)
    flags[mapped_lane] = 1.0
    obs[8 + 2 * lay.lanes + lay.n_weathers + lay.n_lookahead :] = flags.ravel()
    return obs


def test_heuristic_returns_to_the_mapped_lane_and_slows_when_not_confident():
    cfg = ActiveLocalizationConfig()
    h = heuristic_policy(cfg)
    assert h(_obs(cfg, target=2, mapped_lane=0, confident=1, v_cmd=20)) == LANE_LEFT
    assert h(_obs(cfg, target=0, mapped_lane=1, confident=1, v_cmd=20)) == LANE_RIGHT
    assert h(_obs(cfg, target=1, mapped_lane=1, confident=0, v_cmd=20)) == SLOWER
    assert h(_obs(cfg, target=1, mapped_lane=1, confident=0, v_cmd=10)) == IDLE
    assert h(_obs(cfg, target=1, mapped_lane=1, confident=1, v_cmd=10)) == FASTER
    assert h(_obs(cfg, target=1, mapped_lane=1, confident=1, v_cmd=20)) == IDLE
    # During a lane change it does not ask for another one.
    assert h(_obs(cfg, target=2, mapped_lane=0, confident=1, v_cmd=20, changing=True)) == IDLE


def test_baselines_run_and_the_summary_spans_the_worlds():
    env = gym.make(ID, **SMALL)
    cfg = env.unwrapped.config
    rows = {}
    policies = {
        "random": random_policy(np.random.default_rng(0)),
        "keep lane": keep_lane_policy(),
        "heuristic": heuristic_policy(cfg),
    }
    for name, pol in policies.items():
        results = evaluate(env, pol, [1000, 1001], episodes=1)
        assert len(results) == 2 and {r.world_seed for r in results} == {1000, 1001}
        for r in results:
            assert r.end in ("route_end", "lost", "time_limit")
            assert 0.0 <= r.localized_fraction <= 1.0 and r.metres > 0
        rows[name] = summarise(results)
        assert rows[name]["worlds"] == 2
    # The same reset seeds for every policy: keep lane is deterministic.
    again = summarise(evaluate(env, keep_lane_policy(), [1000, 1001], episodes=1))
    assert again == rows["keep lane"]


def test_a_few_ppo_steps_on_the_task(tmp_path, monkeypatch):
    pytest.importorskip("stable_baselines3")
    monkeypatch.setenv("SB3_LOGDIR", str(tmp_path))
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(ID, **SMALL)
    check_env(env.unwrapped)
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=1, device="cpu", seed=0)
    model.learn(total_timesteps=128)
    assert model.num_timesteps >= 128
    obs, _ = env.reset(seed=1)
    assert env.action_space.contains(int(model.predict(obs, deterministic=True)[0]))


class _LostTimerEnv(gym.Env):
    """Entry 3 of the observation follows a script; the reward is 1 per step."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
    action_space = gym.spaces.Discrete(1)

    def __init__(self, fractions, terminal_at):
        self.fractions, self.terminal_at = fractions, terminal_at

    def _obs(self):
        obs = np.zeros(4, np.float32)
        obs[3] = self.fractions[self.k]
        return obs

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.k = 0
        return self._obs(), {}

    def step(self, action):
        self.k += 1
        return self._obs(), 1.0, self.k == self.terminal_at, False, {}


def test_lost_timer_shaping_is_potential_based_and_refunded_at_termination():
    fractions = [0.0, 0.1, 0.2, 0.3, 0.0, 0.1, 0.5]
    gamma, weight = 0.9, 5.0
    env = LostTimerShaping(_LostTimerEnv(fractions, terminal_at=6), gamma, weight)
    env.reset()
    shaped = [env.step(0)[1] for _ in range(6)]
    phi = [-weight * f for f in fractions[:6]] + [0.0]  # Phi is 0 at the terminal state
    expected = [1.0 + gamma * phi[k + 1] - phi[k] for k in range(6)]
    np.testing.assert_allclose(shaped, expected, rtol=1e-6)
    # Each step spent not confident costs; relocking (the fraction back to 0) pays it back.
    assert max(shaped[:3]) < 1.0 < shaped[3]
    # Discounted, the shaping terms telescope to gamma^T Phi(s_T) - Phi(s_0) = 0 here.
    discounted = sum(gamma**k * (r - 1.0) for k, r in enumerate(shaped))
    assert abs(discounted - (gamma**6 * phi[6] - phi[0])) < 1e-6


@pytest.mark.parametrize(("gamma", "weight"), [(0.0, 1.0), (1.5, 1.0), (0.99, -1.0)])
def test_lost_timer_shaping_refuses_bad_settings(gamma, weight):
    with pytest.raises(ValueError, match=r"gamma|weight"):
        LostTimerShaping(_LostTimerEnv([0.0, 0.0], 1), gamma, weight)
