"""The active-localization env: API, determinism, no truth in the observation, ends, rewards."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs
from envs.active import ActiveLocalizationEnv
from envs.active_config import ActiveLocalizationConfig
from lgpr_common import ConfigError

ID = "lgpr_sim/LGPRActiveLocalization-v0"
SMALL = {
    "world": {"route": {"segments": [{"kind": "straight", "length": 200.0}]}, "lanes": 3},
    "stretch_range": (60.0, 90.0),
    "radar": {"samples": 48, "time_window_ns": 16.0},
    "particle_filter": {"n_particles": 100},
    "n_worlds": 2,
}


def small_env(**kw) -> ActiveLocalizationEnv:
    return ActiveLocalizationEnv(**{**SMALL, **kw})


def test_check_env_passes_and_spaces_are_fixed_in_init():
    env = small_env()
    obs_space, act_space = env.observation_space, env.action_space
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # check_env warns on anything unusual
        check_env(env, skip_render_check=True)
    assert env.observation_space is obs_space and env.action_space is act_space
    assert env.action_space.n == 5
    assert env.observation_space.shape == (env.config.n_obs,)


def test_registered_ids_have_their_weathers_and_time_limit():
    for name, weathers in (
        ("", ("sunny", "rainy", "snowy")),
        ("Rain", ("rainy",)),
        ("Snow", ("snowy",)),
    ):
        env_id = f"lgpr_sim/LGPRActiveLocalization{name}-v0"
        spec = gym.spec(env_id)
        assert spec.max_episode_steps == envs.ACTIVE_MAX_EPISODE_STEPS
        env = gym.make(env_id, **SMALL)
        assert env.unwrapped.config.weathers == weathers
        _, info = env.reset(seed=3)
        assert info["weather"] in weathers


def test_make_vec_steps_two_envs():
    vec = gym.make_vec(ID, num_envs=2, vectorization_mode="sync", **SMALL)
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (2, vec.single_observation_space.shape[0])
    for _ in range(3):
        obs, rew, _term, _trunc, _infos = vec.step(np.array([1, 3]))
    assert obs.dtype == np.float32 and rew.shape == (2,)
    assert vec.single_observation_space.contains(obs[0])
    vec.close()


def _rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out, rewards = [obs.tobytes()], []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append(obs.tobytes())
        rewards.append(r)
        if term or trunc:
            break
    return out, rewards


def test_same_seed_same_bytes_and_other_seed_differs():
    actions = [1, 0, 1, 3, 1, 2, 4] + [1] * 20
    a = _rollout(small_env(), 5, actions)
    env = small_env()
    _rollout(env, 9, actions)  # another episode (maybe another world) first
    b = _rollout(env, 5, actions)
    c = _rollout(env, 5, actions)  # the same world's cached localizer, reused
    assert a == b == c
    assert _rollout(small_env(), 6, actions) != a


def test_observation_holds_the_estimate_never_the_truth():
    env = small_env()
    obs, info = env.reset(seed=1)
    length = env.map.world.length
    differed = False
    for _ in range(30):
        obs, _, term, _, info = env.step(1)
        assert obs[0] == pytest.approx(info["estimate_position"] / length, abs=1e-6)
        if abs(info["localization_error"]) > 0.05:
            differed = True
            assert obs[0] != pytest.approx(info["route_position"] / length, abs=1e-4)
        # The mapped-lane flags are the navigation map read at the estimate.
        expected = env.map.mapped(info["estimate_position"] + np.array(env.config.lookahead))
        assert np.array_equal(obs[-expected.size :], expected.T.ravel().astype(np.float32))
        n_look, lanes = len(env.config.lookahead), env.config.world.lanes
        relative = obs[-expected.size - n_look : -expected.size]
        ahead = expected.argmax(axis=1)
        assert np.allclose(relative, (ahead - info["target_lane"]) / (lanes - 1))
        assert obs[2] == float(info["estimate_confident"])
        if term:
            break
    assert differed, "the localizer's error never exceeded 5 cm: the test checked nothing"


def test_episode_ends_at_the_route_end():
    env = small_env()
    length = 200.0
    env.reset(seed=0, options={"start_s": length - 15.0})
    for _steps in range(1, 50):
        _, _, term, _trunc, info = env.step(3)
        if term:
            break
    assert term and info["end"] == "route_end"
    assert info["route_position"] >= length - env.config.end_margin
    with pytest.raises(gym.error.ResetNeeded):
        env.step(1)


def test_episode_ends_lost_after_lost_time_with_the_penalty():
    # A step is lost when the error exceeds lost_error_m: at 1 um every step is.
    env = small_env(lost_error_m=1e-6, lost_time_s=1.0)
    env.reset(seed=0)
    rewards = []
    for _ in range(20):
        _, r, term, _, info = env.step(1)
        rewards.append(r)
        if term:
            break
    assert term and info["end"] == "lost"
    assert len(rewards) == 10  # 1 s at 0.1 s per step
    w = env.config.reward
    ds = info["speed"] * env.config.step_s
    error = min(abs(info["localization_error"]), w.max_error)
    expected = w.progress * ds - w.error * error - w.lost
    assert rewards[-1] == pytest.approx(expected, rel=1e-6)


def test_time_limit_truncates():
    env = gym.make(ID, max_episode_steps=4, **SMALL)
    env.reset(seed=0)
    ends = [env.step(1)[3] for _ in range(4)]
    assert ends == [False, False, False, True]


def test_reward_signs_progress_positive_manoeuvres_cost():
    weights = {
        "error": 0.0,
        "lost": 0.0,
        "progress": 0.05,
        "lane_change": 0.2,
        "speed_change": 0.02,
        "max_error": 10.0,
    }
    idle, left, faster = (small_env(reward=weights) for _ in range(3))
    for env in (idle, left, faster):
        env.reset(seed=2, options={"lane": 1})
    r_idle = idle.step(1)[1]
    r_left = left.step(0)[1]
    r_faster = faster.step(3)[1]
    assert r_idle > 0  # progress only
    assert r_left == pytest.approx(r_idle - 0.2)  # the same distance, one lane change
    # FASTER: a little more distance, one speed change.
    assert r_faster < r_idle and r_faster > r_idle - 0.02
    # A second LANE_LEFT during the change is ignored: no second penalty.
    assert left.step(0)[1] == pytest.approx(idle.step(1)[1])
    # A larger error costs more: the error term is negative.
    env = small_env()
    env.reset(seed=2)
    _, r, _, _, info = env.step(1)
    w = env.config.reward
    assert r == pytest.approx(
        info["speed"] * 0.1 * w.progress - w.error * abs(info["localization_error"]), rel=1e-3
    )


def test_lane_change_reaches_the_next_lane():
    env = small_env()
    env.reset(seed=4, options={"lane": 1})
    env.step(2)  # LANE_RIGHT
    for _ in range(25):
        _, _, _term, _, info = env.step(1)
    assert info["lane"] == 2 and info["target_lane"] == 2


def test_render_shows_the_mapped_lanes():
    env = small_env(render_mode="rgb_array")
    env.reset(seed=0)
    env.step(1)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    from envs.active_render import MAPPED, UNMAPPED

    road = frame[12 : 12 + 3 * 36]
    assert (road == MAPPED).all(axis=-1).any() and (road == UNMAPPED).all(axis=-1).any()


def test_bad_config_and_options_are_refused():
    with pytest.raises(ConfigError, match="wethers"):
        ActiveLocalizationConfig.from_dict({"wethers": ["rainy"]})
    with pytest.raises(ValueError, match="sunnyy"):
        small_env(weathers=("sunnyy",))
    with pytest.raises(ConfigError, match="localizer"):
        small_env(localizer="nope")
    with pytest.raises(ConfigError, match="2 lanes"):
        small_env(world={**SMALL["world"], "lanes": 1})
    env = small_env()
    with pytest.raises(ConfigError, match="unknown reset option"):
        env.reset(seed=0, options={"lan": 1})
    with pytest.raises(ConfigError, match="lane"):
        env.reset(seed=0, options={"lane": 7})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="invalid action"):
        env.step(5)
