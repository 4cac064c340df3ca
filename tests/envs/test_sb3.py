"""stable-baselines3: its env checker and a few hundred PPO steps on the Dict observation."""

import warnings

import gymnasium as gym
import pytest

import envs  # noqa: F401  (registers the ids)

sb3 = pytest.importorskip("stable_baselines3")

SMALL = {
    "world": {"route": {"segments": [{"kind": "straight", "length": 150.0}]}, "lanes": 3},
    "radar": {"samples": 48, "time_window_ns": 16.0},
}


def test_sb3_check_env_and_short_ppo_run(tmp_path, monkeypatch):
    monkeypatch.setenv("SB3_LOGDIR", str(tmp_path))  # its logger's folder, not /tmp
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(
        "lgpr_sim/LGPRLocalization-v0",
        localizer="particle_filter",
        particle_filter={"n_particles": 200},
        **SMALL,
    )
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*unconventional shape.*")
        warnings.filterwarnings("ignore", message=".*Box observation space m.*infinity.*")
        check_env(env.unwrapped)
        model = PPO(
            "MultiInputPolicy",
            env,
            n_steps=64,
            batch_size=32,
            n_epochs=1,
            device="cpu",
            seed=0,
            verbose=0,
        )
        model.learn(total_timesteps=256)
    assert model.num_timesteps >= 256
    obs, _ = env.reset(seed=1)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(int(action))
