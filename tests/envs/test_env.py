"""The Gymnasium env: registration, API conformance, determinism, ground truth, bad input."""

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs
from envs.config import LGPREnvConfig
from envs.lgpr_env import LGPRLocalizationEnv
from lgpr_common import config_to_dict
from lgpr_sim.forward import ScanSession, iter_scan_chunks, route_channel_points
from lgpr_sim.radar import RadarConfig
from lgpr_sim.route import curved_route, straight_route
from lgpr_sim.weather import get_weather
from lgpr_sim.world import WorldConfig, generate_world

SMALL_WORLD = {"route": {"segments": [{"kind": "straight", "length": 150.0}]}, "lanes": 3}
SMALL_RADAR = {"samples": 96, "time_window_ns": 16.0}
SMALL = {"world": SMALL_WORLD, "radar": SMALL_RADAR}


def make(env_id="lgpr_sim/LGPRLocalization-v0", **kwargs):
    return gym.make(env_id, **{**SMALL, **kwargs})


def rollout(env, seed, actions, options=None):
    obs, info = env.reset(seed=seed, options=options)
    out = [(obs, info)]
    for a in actions:
        obs, _, term, trunc, info = env.step(a)
        out.append((obs, info))
        if term or trunc:
            break
    return out


@pytest.fixture(autouse=True)
def _quiet_inf_bounds():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*Box observation space m.*infinity.*")
        yield


@pytest.mark.parametrize("env_id", sorted(envs.ENV_IDS))
def test_registered_ids_pass_check_env(env_id):
    env = gym.make(env_id, world=SMALL_WORLD)  # full-size radar
    assert env.spec.max_episode_steps == envs.MAX_EPISODE_STEPS
    check_env(env.unwrapped, skip_render_check=True)


def test_make_with_module_prefix_needs_no_import():
    code = (
        "import gymnasium as gym\n"
        f"env = gym.make('envs:lgpr_sim/LGPRLocalization-v0', world={SMALL_WORLD!r}, "
        f"radar={SMALL_RADAR!r})\n"
        "obs, info = env.reset(seed=0)\n"
        "print(sorted(obs), obs['scan'].shape)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "['odometry', 'scan'] (11, 96)" in out.stdout


def test_spaces_and_ground_truth_only_in_info():
    env = make()
    obs, info = env.reset(seed=3)
    assert set(obs) == {"scan", "odometry"}
    assert obs["scan"].dtype == np.float32 and obs["scan"].shape == (11, 96)
    assert obs["odometry"].dtype == np.float32 and obs["odometry"].tolist() == [0.0, 0.0]
    assert env.observation_space.contains(obs)
    assert env.action_space == gym.spaces.Discrete(5)
    for key in ("pose", "route_position", "map_index", "lateral_offset", "weather", "lane"):
        assert key in info
    assert 10.0 <= info["route_position"] <= 100.0
    assert info["lane"] == 1 and abs(info["lateral_offset"]) < 0.5
    obs, reward, term, trunc, info = env.step(1)
    assert reward == 0.0 and not term and not trunc
    assert 0.1 < obs["odometry"][0] < 0.25  # about 20 m/s / 126 Hz
    m = env.unwrapped.map_run
    assert abs(m.positions[info["map_index"]] - info["route_position"]) < 0.2


def test_same_seed_same_observations_and_different_seed_differs():
    actions = [1] * 20 + [3] + [1] * 10 + [0] + [1] * 30 + [4, 2, 1, 1]
    a = rollout(make(), 7, actions)
    b = rollout(make(), 7, actions)
    assert len(a) == len(b)
    for (oa, ia), (ob, ib) in zip(a, b, strict=True):
        assert oa["scan"].tobytes() == ob["scan"].tobytes()
        assert oa["odometry"].tobytes() == ob["odometry"].tobytes()
        assert ia["route_position"] == ib["route_position"]
    c = rollout(make(), 8, actions)
    assert a[5][0]["scan"].tobytes() != c[5][0]["scan"].tobytes()


def test_speculation_does_not_change_the_drive():
    """Batch sizes change only the radar noise, never the path or the odometry."""
    actions = [1] * 15 + [0] + [1] * 40 + [3, 3] + [1] * 20 + [2] + [1] * 180
    a = rollout(make(), 5, actions, {"start_s": 20.0})
    b = rollout(make(buffer_size=1, min_batch=1), 5, actions, {"start_s": 20.0})
    assert len(a) == len(actions) + 1
    for (oa, ia), (ob, ib) in zip(a, b, strict=True):
        np.testing.assert_array_equal(ia["pose"], ib["pose"])
        np.testing.assert_array_equal(oa["odometry"], ob["odometry"])
    lanes = [i["lane"] for _, i in a]
    assert lanes[0] == 1 and lanes[-1] == 0  # the lane change happened
    scans_a = np.stack([o["scan"] for o, _ in a])
    scans_b = np.stack([o["scan"] for o, _ in b])
    # Same places, different noise: highly correlated, not equal.
    corr = np.corrcoef(scans_a.ravel(), scans_b.ravel())[0, 1]
    assert corr > 0.95 and not np.array_equal(scans_a, scans_b)


def test_truncation_comes_from_registration_and_termination_from_route_end():
    env = make(max_episode_steps=4)
    env.reset(seed=0)
    results = [env.step(1) for _ in range(4)]
    assert [r[3] for r in results] == [False, False, False, True]
    env = make()
    env.reset(seed=0, options={"start_s": 136.0})
    steps, terminated = 0, False
    while not terminated:
        _, _, terminated, truncated, info = env.step(1)
        steps += 1
        assert not truncated
    assert info["route_position"] >= 150.0 - 10.0 and steps < 40
    with pytest.raises(gym.error.ResetNeeded, match="terminated"):
        env.unwrapped.step(1)


def test_reset_options_weather_lane_start():
    env = make()
    _, info = env.reset(seed=1, options={"weather": "snowy", "lane": 2, "start_s": 42.0})
    assert info["weather"] == "snowy" and info["lane"] == 2
    assert info["route_position"] == pytest.approx(42.0, abs=0.05)
    assert info["lateral_offset"] == pytest.approx(-4.0, abs=0.5)
    multi = make("lgpr_sim/LGPRMultiLane-v0")
    lanes = {multi.reset(seed=s)[1]["lane"] for s in range(6)}
    assert lanes <= {0, 2} and lanes


@pytest.mark.parametrize("localizer", ["sequence", "particle_filter"])
def test_attached_localizer_reward_is_negative_clipped_error(localizer):
    env = make(localizer=localizer, max_error=5.0)
    env.reset(seed=2)
    for _ in range(60):
        _, reward, _, _, info = env.step(1)
        assert reward == pytest.approx(-min(abs(info["localization_error"]), 5.0))
        assert info["localization_error"] == pytest.approx(
            info["estimate_position"] - info["route_position"]
        )
    assert abs(info["localization_error"]) < 2.0


def test_kidnapping_moves_the_car_but_not_the_odometry():
    env = make(localizer="particle_filter")
    env.reset(seed=4, options={"kidnap_at": 10, "start_s": 20.0})
    trace = [env.step(1) for _ in range(12)]
    s = [t[4]["route_position"] for t in trace]
    flags = [t[4]["kidnapped"] for t in trace]
    assert flags.index(True) == 9  # the 10th step
    assert abs(s[9] - s[8]) >= 29.0
    assert all(0.1 < t[0]["odometry"][0] < 0.25 for t in trace)


def test_action_mode_none_follows_the_plan():
    plan = {"speed": {"speeds": [15.0], "at": [0.0]}, "lane_changes": [{"at": 5.0, "to_lane": 0}]}
    env = make(action_mode="none", drive=plan)
    assert env.action_space == gym.spaces.Discrete(1)
    _, info = env.reset(seed=0, options={"start_s": 20.0})
    for _ in range(500):
        _, _, term, _, info = env.step(0)
        if term:
            break
    assert info["lane"] == 0
    with pytest.raises(ValueError, match="invalid action 1"):
        env.step(1)


def test_several_sweeps_per_step_and_uint8_scans():
    env = make(sweeps_per_step=3, radar={**SMALL_RADAR, "output_dtype": "uint8"})
    obs, _ = env.reset(seed=0)
    assert obs["scan"].shape == (3, 11, 96) and obs["scan"].dtype == np.uint8
    assert obs["odometry"].shape == (3, 2)
    obs, *_ = env.step(1)
    assert env.observation_space.contains(obs)
    assert 3 * 0.1 < float(obs["odometry"][:, 0].sum()) < 3 * 0.25


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec(mode):
    vec = gym.make_vec("lgpr_sim/LGPRLocalization-v0", num_envs=2, vectorization_mode=mode, **SMALL)
    try:
        obs, _ = vec.reset(seed=[0, 1])
        assert obs["scan"].shape == (2, 11, 96)
        for _ in range(3):
            obs, reward, *_ = vec.step(np.array([1, 3]))
        assert obs["odometry"].shape == (2, 2) and reward.shape == (2,)
        assert not np.array_equal(obs["scan"][0], obs["scan"][1])
    finally:
        vec.close()


def test_bad_input_gives_clear_errors():
    env = LGPRLocalizationEnv(**SMALL)
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        env.step(1)
    env.reset(seed=0)
    for bad in (5, -1, 1.5, "IDLE", None):
        with pytest.raises(ValueError, match="invalid action"):
            env.step(bad)
    with pytest.raises(ValueError, match="unknown reset option 'wheather'"):
        env.reset(options={"wheather": "rainy"})
    with pytest.raises(ValueError, match="did you mean 'rainy'"):
        env.reset(options={"weather": "rainny"})
    with pytest.raises(ValueError, match="did you mean 'snowy'"):
        LGPRLocalizationEnv(weather="snowwy", **SMALL)
    with pytest.raises(ValueError, match="unknown key 'localiser'"):
        LGPRLocalizationEnv(localiser="sequence", **SMALL)
    with pytest.raises(ValueError, match="localizer must be one of"):
        LGPRLocalizationEnv(localizer="kalman", **SMALL)
    with pytest.raises(ValueError, match="lane"):
        env.reset(options={"lane": 7})
    with pytest.raises(ValueError, match="start_s"):
        env.reset(options={"start_s": 1000.0})
    with pytest.raises(TypeError, match="kidnap_at"):
        env.reset(options={"kidnap_at": 2.5})
    with pytest.raises(ValueError, match="render_mode"):
        LGPRLocalizationEnv(render_mode="human", **SMALL)


def test_config_from_dict_rejects_unknown_keys_and_validates():
    with pytest.raises(ValueError, match="unknown key 'spead'"):
        LGPREnvConfig.from_dict({"drive": {"spead": {}}})
    with pytest.raises(ValueError, match="start_range"):
        LGPREnvConfig(world=WorldConfig(route=straight_route(60.0)))
    with pytest.raises(ValueError, match="map_lane"):
        LGPREnvConfig(world=WorldConfig(route=straight_route(200.0), lanes=1))


def test_scan_session_matches_iter_scan_chunks():
    radar = RadarConfig(samples=64, time_window_ns=16.0)
    world = generate_world(
        WorldConfig(route=straight_route(60.0), lanes=2), np.random.default_rng(1)
    )
    n = 12
    poses = np.stack([np.linspace(10, 12, n), np.full(n, -2.0), np.zeros(n)], axis=1)
    su, axis = route_channel_points(poses, radar)
    weather = get_weather("rainy")
    ((_, expected),) = list(
        iter_scan_chunks(
            world, weather, su, axis, radar, np.random.default_rng(9), chunk=n, workers=1
        )
    )
    rng = np.random.default_rng(9)
    session = ScanSession(world, weather, radar, rng)
    chunk_rng = np.random.default_rng(int(rng.integers(0, 2**63 - 1, size=1)[0]))
    np.testing.assert_array_equal(session.render(su, axis, chunk_rng), expected)


def test_traffic_on_a_curved_road_replays_exactly():
    world = {**SMALL_WORLD, "route": config_to_dict(curved_route(250.0))}
    actions = [1] * 20 + [2] + [1] * 60 + [3] + [1] * 40
    kwargs = {"world": world, "drive": {"traffic": 2}}
    a = rollout(make(**kwargs), 1, actions, {"start_s": 20.0, "kidnap_at": 100})
    b = rollout(
        make(buffer_size=1, min_batch=1, **kwargs), 1, actions, {"start_s": 20.0, "kidnap_at": 100}
    )
    assert len(a) == len(b) == len(actions) + 1
    for (_, ia), (_, ib) in zip(a, b, strict=True):
        np.testing.assert_array_equal(ia["pose"], ib["pose"])
    assert a[-1][1]["kidnapped"] and not a[98][1]["kidnapped"]


def test_overrides_update_the_nested_config_they_name() -> None:
    from lgpr_sim.route import straight_route
    from lgpr_sim.world import WorldConfig

    base = LGPREnvConfig(world=WorldConfig(route=straight_route(300.0), lanes=3))
    changed = base.with_overrides({"world": {"lanes": 2}})
    assert changed.world == WorldConfig(route=straight_route(300.0), lanes=2)  # the route kept
    assert (
        LGPREnvConfig.from_dict({"world": {"lanes": 2}}).world.route == LGPREnvConfig().world.route
    )
