"""The forward model: shapes, determinism, nuisances, targets and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from lgpr_sim import RadarConfig, WorldConfig, generate_world, get_weather, straight_route
from lgpr_sim.forward import iter_scan_chunks, route_channel_points, simulate_scans
from lgpr_sim.objects import PipeSpec


@pytest.fixture(scope="module")
def world():
    return generate_world(WorldConfig(route=straight_route(150.0)), np.random.default_rng(7))


def _poses(n: int = 120, s0: float = 20.0, s1: float = 60.0, u: float = -4.0) -> np.ndarray:
    return np.stack([np.linspace(s0, s1, n), np.full(n, u), np.zeros(n)], axis=1)


def test_default_radar_is_like_the_real_array() -> None:
    r = RadarConfig()
    assert (r.channels, r.samples, r.sweep_rate_hz) == (11, 369, 126.0)
    assert r.array_width == pytest.approx(1.52) and r.height == pytest.approx(0.32)
    assert r.band_mhz == (100.0, 400.0)


def test_shape_dtype_and_same_seed_same_bytes(world) -> None:
    radar = RadarConfig()
    a = simulate_scans(world, get_weather("sunny"), _poses(), radar, np.random.default_rng(1))
    b = simulate_scans(world, get_weather("sunny"), _poses(), radar, np.random.default_rng(1))
    c = simulate_scans(world, get_weather("sunny"), _poses(), radar, np.random.default_rng(2))
    assert a.shape == (120, 11, 369) and a.dtype == np.float32
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()
    assert np.all(np.isfinite(a))


def test_output_does_not_depend_on_threads(world) -> None:
    radar = RadarConfig()
    su, axis = route_channel_points(_poses(300), radar)
    args = (world, get_weather("rainy"), su, axis, radar)
    one = np.concatenate(
        [c for _, c in iter_scan_chunks(*args, np.random.default_rng(3), chunk=64, workers=1)]
    )
    two = np.concatenate(
        [c for _, c in iter_scan_chunks(*args, np.random.default_rng(3), chunk=64, workers=2)]
    )
    assert one.tobytes() == two.tobytes()


def test_run_nuisances_differ_but_the_world_persists(world) -> None:
    radar = RadarConfig()
    a = simulate_scans(world, get_weather("sunny"), _poses(), radar, np.random.default_rng(1))
    b = simulate_scans(world, get_weather("sunny"), _poses(), radar, np.random.default_rng(2))
    other = simulate_scans(
        world, get_weather("sunny"), _poses(s0=80, s1=120), radar, np.random.default_rng(1)
    )

    def ncc(x, y):
        return float(np.corrcoef(x.ravel(), y.ravel())[0, 1])

    late = radar.times_ns > 10
    assert ncc(a[..., late], b[..., late]) > 0.95  # same place, another day
    assert ncc(a[..., late], other[..., late]) < 0.5  # another place


def test_uint8_output(world) -> None:
    radar = RadarConfig(output_dtype="uint8")
    x = simulate_scans(world, get_weather("sunny"), _poses(20), radar, np.random.default_rng(1))
    assert x.dtype == np.uint8 and x.shape == (20, 11, 369)
    assert 50 < float(x.mean()) < 200 and x.std() > 5


def test_off_nadir_pipe_draws_a_hyperbola() -> None:
    pipe = PipeSpec(s=20.0, u=0.0, depth=1.0, radius=0.1, angle_deg=0.0, length=30.0)
    base = dict(
        route=straight_route(40.0),
        lanes=1,
        pipes_per_100m=0.0,
        scatterers_per_m2=0.0,
        repairs_per_km=0.0,
    )
    radar = RadarConfig(noise_std=0.0, gain_jitter=0.0, time_zero_jitter_ns=0.0)
    poses = _poses(81, 18.0, 22.0, 0.0)
    scans = [
        simulate_scans(
            generate_world(WorldConfig(**base, pipes=p), np.random.default_rng(0)),
            get_weather("sunny"),
            poses,
            radar,
            np.random.default_rng(0),
        )[:, 5]
        for p in ((pipe,), ())
    ]
    echo = np.abs(scans[0] - scans[1])
    t_peak = radar.times_ns[np.argmax(echo, axis=1)]
    apex = int(np.argmin(t_peak))
    assert abs(poses[apex, 0] - 20.0) < 0.2
    assert t_peak[0] > t_peak[apex] + 3 and t_peak[-1] > t_peak[apex] + 3
    assert echo[:, :].max(axis=1)[0] > 0  # still inside the footprint at 2 m


@pytest.mark.parametrize(
    ("poses", "match"),
    [
        (np.array([[10.0, 0.0, np.nan]]), "NaN"),
        (np.array([[10.0, 0.0]]), r"shape \(n, 3\)"),
        (np.array([[10.0, 30.0, 0.0]]), "leave the corridor"),
        (np.array([[-5.0, 0.0, 0.0]]), "leave the route"),
        (np.zeros((0, 3)), "at least one scan"),
    ],
)
def test_bad_poses(world, poses: np.ndarray, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        simulate_scans(world, get_weather("sunny"), poses, RadarConfig(), np.random.default_rng(0))


def test_mismatched_channel_shapes_and_bad_rng(world) -> None:
    from lgpr_sim.forward import simulate_channel_scans

    su = np.broadcast_to(np.array([10.0, 0.0]), (3, 5, 2))
    with pytest.raises(ValueError, match=r"channel_su must have shape \(n, 11, 2\)"):
        simulate_channel_scans(
            world,
            get_weather("sunny"),
            su,
            np.tile([0.0, 1.0], (3, 1)),
            RadarConfig(),
            np.random.default_rng(0),
        )
    with pytest.raises(TypeError, match=r"numpy\.random\.Generator"):
        simulate_scans(world, get_weather("sunny"), _poses(3), RadarConfig(), 42)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"elements": 1}, "elements must be an int >= 2"),
        ({"elements": 0}, "elements must be an int >= 2"),
        ({"array_width": 0.0}, "array_width"),
        ({"samples": 4}, "samples must be an int >= 8"),
        ({"output_dtype": "int16"}, "output_dtype"),
        ({"band_mhz": (400.0, 100.0)}, "band_mhz"),
        ({"samples": 40}, "too coarse"),
    ],
)
def test_bad_radar_config(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        RadarConfig(**kwargs)
    with pytest.raises(ValueError, match="unknown key 'chanels'"):
        RadarConfig.from_dict({"chanels": 11})


def _simulate_in_daemon(queue) -> None:
    world = generate_world(WorldConfig(route=straight_route(60.0)), np.random.default_rng(1))
    scans = simulate_scans(
        world,
        get_weather("sunny"),
        _poses(600, 5.0, 55.0),
        RadarConfig(),
        np.random.default_rng(2),
        chunk=64,
        workers=2,
    )
    queue.put(scans.shape)


def test_simulation_works_inside_a_daemonic_process() -> None:
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    proc = ctx.Process(target=_simulate_in_daemon, args=(queue,), daemon=True)
    proc.start()
    shape = queue.get(timeout=60)
    proc.join(timeout=30)
    assert shape == (600, 11, 369) and proc.exitcode == 0
