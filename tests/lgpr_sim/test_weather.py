"""Weather presets, validation, and the direction of its effects on the radar."""

from __future__ import annotations

import numpy as np
import pytest

from lgpr_sim import RadarConfig, WorldConfig, generate_world, get_weather, straight_route
from lgpr_sim.column import build_column
from lgpr_sim.fields import Field2D
from lgpr_sim.forward import simulate_scans
from lgpr_sim.objects import PipeSpec
from lgpr_sim.weather import WeatherConfig


def test_presets_and_typo_suggestion() -> None:
    assert get_weather("sunny").rain_mm == 0
    assert get_weather("snowy").snow_depth > 0
    with pytest.raises(ValueError, match="did you mean 'rainy'"):
        get_weather("rainny")


def test_unknown_keys_and_bad_values_are_rejected() -> None:
    with pytest.raises(ValueError, match="unknown key 'rain'"):
        WeatherConfig.from_dict({"rain": 3.0})
    with pytest.raises(ValueError, match="rain_mm"):
        WeatherConfig(rain_mm=-1.0)
    with pytest.raises(ValueError, match="frozen_depth"):
        WeatherConfig(frozen_depth=0.3, temperature_c=5.0)
    assert WeatherConfig.from_dict({"rain_mm": 3.0}).rain_mm == 3.0


@pytest.fixture(scope="module")
def world():
    return generate_world(WorldConfig(route=straight_route(120.0)), np.random.default_rng(4))


def _column(world, weather_name: str):
    s = np.linspace(10.0, 110.0, 200)
    u = np.zeros_like(s)
    return build_column(world, get_weather(weather_name), s, u, 0.32, Field2D(1, 10.0, 3.0))


def test_rain_slows_waves_and_raises_loss(world) -> None:
    sunny, rainy = _column(world, "sunny"), _column(world, "rainy")
    assert np.all(rainy.eps >= sunny.eps - 1e-6)
    assert np.all(rainy.t_top[:, -1] > sunny.t_top[:, -1])
    # Loss rises where the water went (wet asphalt alone, with little conduction, can
    # lower sigma / sqrt(eps) slightly, so not at every place).
    assert rainy.att_top[:, -1].mean() < sunny.att_top[:, -1].mean()
    wettest = np.argsort(rainy.t_top[:, -1] - sunny.t_top[:, -1])[-20:]
    assert np.all(rainy.att_top[wettest, -1] < sunny.att_top[wettest, -1])
    assert np.all(rainy.eps_surface > sunny.eps_surface)


def test_rain_delays_differ_from_place_to_place(world) -> None:
    """Water enters through openings, so the delay is not one uniform shift."""
    sunny, rainy = _column(world, "sunny"), _column(world, "rainy")
    delay = rainy.t_top[:, 12] - sunny.t_top[:, 12]  # at 0.6 m [ns]
    assert np.all(delay >= -1e-4)
    assert delay.max() > 0.5  # several samples of 0.17 ns under open cracks
    assert delay.std() > 0.5 * delay.mean()


def test_frozen_ground_is_faster_than_the_same_water_liquid(world) -> None:
    thawed = _column(world, "sunny")
    frozen = build_column(
        world,
        get_weather("sunny", frozen_depth=1.0, temperature_c=-5.0, frost_variability=0.0),
        np.linspace(10.0, 110.0, 200),
        np.zeros(200),
        0.32,
        Field2D(1, 10.0, 3.0),
    )
    top = slice(0, 20)  # the top 0.8 m
    assert np.all(frozen.eps[:, top] < thawed.eps[:, top])


def test_weather_does_not_move_the_buried_geometry(world) -> None:
    assert np.array_equal(_column(world, "sunny").interfaces, _column(world, "rainy").interfaces)


@pytest.fixture(scope="module")
def scans(world):
    radar = RadarConfig(noise_std=0.0, gain_jitter=0.0, time_zero_jitter_ns=0.0)
    n = 300
    poses = np.stack([np.linspace(15.0, 105.0, n), np.full(n, -4.0), np.zeros(n)], axis=1)
    return radar, {
        name: simulate_scans(world, get_weather(name), poses, radar, np.random.default_rng(5))
        for name in ("sunny", "rainy", "snowy")
    }


def _lag_ns(a: np.ndarray, b: np.ndarray, window: np.ndarray, dt: float) -> float:
    """Shift of b against a [ns] that maximises their correlation in the window."""
    sa, sb = a[..., window].reshape(-1, window.sum()), b[..., window].reshape(-1, window.sum())
    lags = np.arange(-30, 31)
    score = [np.sum(sa * np.roll(sb, -k, axis=1)) for k in lags]
    return float(lags[int(np.argmax(score))] * dt)


def test_rain_gives_later_arrivals(scans) -> None:
    radar, out = scans
    window = (radar.times_ns > 8) & (radar.times_ns < 30)
    assert _lag_ns(out["sunny"], out["rainy"], window, radar.dt_ns) > 0.1


def _deep_pipe_echo(weather: str, **changes: float) -> tuple[float, float]:
    """Peak amplitude and time [ns] of a metal pipe 1.8 m deep, background removed."""
    radar = RadarConfig(noise_std=0.0, gain_jitter=0.0, time_zero_jitter_ns=0.0)
    base = dict(
        route=straight_route(40.0),
        lanes=1,
        pipes_per_100m=0.0,
        scatterers_per_m2=0.0,
        repairs_per_km=0.0,
    )
    pipe = PipeSpec(s=20.0, u=0.0, depth=1.8, radius=0.15, angle_deg=0.0, length=30.0)
    poses = np.array([[20.0, 0.0, 0.0]])
    with_pipe, without = (
        simulate_scans(
            generate_world(WorldConfig(**base, pipes=p), np.random.default_rng(0)),
            get_weather(weather, **changes),
            poses,
            radar,
            np.random.default_rng(0),
        )[0, 5]
        for p in ((pipe,), ())
    )
    echo = np.abs(with_pipe - without)
    return float(echo.max()), float(radar.times_ns[np.argmax(echo)])


def test_rain_weakens_and_delays_deep_returns_and_strengthens_the_surface(scans) -> None:
    radar, out = scans
    surface = (radar.times_ns > 0) & (radar.times_ns < 5)
    peak = {k: float(np.abs(v[..., surface]).max(axis=2).mean()) for k, v in out.items()}
    assert peak["rainy"] > peak["sunny"]
    # Soaked through (water entering everywhere, as under an open or porous surface).
    sunny = _deep_pipe_echo("sunny")
    rainy = _deep_pipe_echo("rainy", intact_infiltration=0.2, infiltration_depth=1.0)
    assert rainy[0] < 0.97 * sunny[0]  # weaker
    assert rainy[1] > sunny[1] + 0.5  # later [ns]
    frozen = _deep_pipe_echo("snowy")
    assert frozen[0] > sunny[0]  # frozen water is ice: less loss


def test_same_place_still_correlates_across_weather_but_less(scans) -> None:
    _, out = scans

    def ncc(a, b):
        return float(np.corrcoef(a.ravel(), b.ravel())[0, 1])

    assert 0.5 < ncc(out["sunny"], out["rainy"]) < 0.999
    assert 0.5 < ncc(out["sunny"], out["snowy"]) < 0.999


def test_presets_carry_the_drive_to_drive_mechanisms_where_the_field_needs_them() -> None:
    # Sunny drives stay as they were (no spray, salt or slush); the slushy snowy day
    # sprays the housing more than the rainy one (docs/drive_to_drive.md).
    sunny, rainy, snowy = (get_weather(w) for w in ("sunny", "rainy", "snowy"))
    assert (sunny.spray_ringing, sunny.salt_conductivity, sunny.slush_mm) == (0.0, 0.0, 0.0)
    assert 0.0 < rainy.spray_ringing < snowy.spray_ringing <= 0.1
