"""Drive-to-drive mechanisms: road salt, receiver-input noise, day-to-day sensor state."""

from __future__ import annotations

import numpy as np
import pytest

from lgpr_common import ConfigError
from lgpr_sim import RadarConfig, WorldConfig, generate_world, get_weather, straight_route
from lgpr_sim.column import build_column
from lgpr_sim.fields import Field2D
from lgpr_sim.forward import ScanSession, _NoiseBank, route_channel_points
from lgpr_sim.physics import archie_conductivity, attenuation_db_per_m
from lgpr_sim.weather import WeatherConfig

PATCH = Field2D(5, 10.0, 3.0)


@pytest.fixture(scope="module")
def world():
    return generate_world(WorldConfig(route=straight_route(80.0)), np.random.default_rng(3))


def _points(n: int = 40):
    s = np.linspace(5.0, 75.0, n)
    return s, np.zeros(n)


def test_salt_raises_conductivity_by_archie_above_its_depth_only(world) -> None:
    s, u = _points()
    plain = build_column(world, get_weather("rainy"), s, u, 0.32, PATCH)
    salty = build_column(
        world, get_weather("rainy", salt_conductivity=2.0, salt_depth=0.3), s, u, 0.32, PATCH
    )
    zc = (np.arange(plain.eps.shape[1]) + 0.5) * plain.dz
    top, deep = zc < 0.3, zc > 0.3
    assert np.array_equal(salty.eps, plain.eps)  # salt moves no water: same velocities
    assert np.array_equal(salty.sigma[:, deep], plain.sigma[:, deep])
    # Archie is linear in the pore-water conductivity: the difference in a bin of the
    # base is phi^m S^2 (2.0 - 0.1) with 0 < S <= 1.
    base = top[None, :] & (plain.layer == 1)
    i, b = (int(x[0]) for x in np.nonzero(base))
    phi = float(world.column_inputs(s[i : i + 1], u[i : i + 1])[1][0, 1])
    d = float(salty.sigma[i, b] - plain.sigma[i, b])
    assert 0 < d <= float(archie_conductivity(phi, phi, 1.0)) * (2.0 - 0.1) * 1.0001
    # Deep echoes lose the extra two-way loss of the salted band, bin by bin.
    loss = float(np.log(plain.att_top[:, -1] / salty.att_top[:, -1]).mean())
    extra = float((salty.loss_rate[:, top] - plain.loss_rate[:, top]).sum(axis=1).mean())
    assert loss == pytest.approx(extra * plain.dz, rel=0.02)
    assert loss > 0.1  # a few dB at least: 2 S/m is a brine, not a trace


def test_salt_attenuation_follows_the_low_loss_formula() -> None:
    # 1 S/m bulk in eps 9: 1636 / 3 = 545 dB/m; the forward model's loss rate is two-way Np/m.
    assert float(attenuation_db_per_m(1.0, 9.0)) == pytest.approx(545.33, rel=1e-3)


@pytest.mark.parametrize(
    ("cls", "field", "value", "message"),
    [
        (WeatherConfig, "salt_conductivity", 30.0, r"salt_conductivity \[S/m\] must lie in"),
        (WeatherConfig, "salt_depth", 0.0, r"salt_depth \[m\] must lie in \[0.01, 2.0\]"),
        (RadarConfig, "input_noise_std", 2.0, r"input_noise_std must lie in \[0.0, 1.0\]"),
        (RadarConfig, "run_time_zero_std_ns", 3.0, r"run_time_zero_std_ns \[ns\] must lie in"),
        (RadarConfig, "run_gain_std_db", -1.0, r"run_gain_std_db \[dB\] must lie in \[0.0, 6.0\]"),
    ],
)
def test_new_parameters_name_the_field_and_range(cls, field, value, message) -> None:
    with pytest.raises(ConfigError, match=message):
        cls(**{field: value})


def test_input_noise_rises_with_the_range_gain() -> None:
    radar = RadarConfig(noise_std=0.002, input_noise_std=0.001)
    t = radar.times_ns
    gain = (10.0 ** (radar.range_gain_db_per_ns * np.maximum(t, 0.0) / 20.0)).astype(np.float32)
    bank = _NoiseBank(np.random.default_rng(1), radar, gain)
    std = bank.bank[: bank.ROWS].std(axis=0)
    expected = np.hypot(0.002, 0.001 * gain)
    early, late = t < 5.0, t > 50.0
    assert std[early].mean() == pytest.approx(expected[early].mean(), rel=0.05)
    assert std[late].mean() == pytest.approx(expected[late].mean(), rel=0.05)
    assert std[late].mean() > 10 * std[early].mean()  # noise floor climbs through the window


def _sessions(world, **changes):
    plain = ScanSession(world, get_weather("sunny"), RadarConfig(noise_std=0.0), rng(7))
    other = ScanSession(world, get_weather("sunny"), RadarConfig(noise_std=0.0, **changes), rng(7))
    s = np.linspace(10.0, 20.0, 8)
    su, axis = route_channel_points(np.stack([s, np.zeros(8), np.zeros(8)], 1), plain.radar)
    return plain, other, plain.render(su, axis, rng(9)), other.render(su, axis, rng(9))


def rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(seed)


def test_run_gain_scales_a_whole_run_by_one_factor(world) -> None:
    _, _, a, b = _sessions(world, run_gain_std_db=2.0)
    ratio = b[np.abs(a) > 1e-3] / a[np.abs(a) > 1e-3]
    assert np.ptp(ratio) < 1e-4 * abs(ratio.mean())  # one factor for the whole run
    assert abs(20 * np.log10(ratio.mean())) > 1e-3  # and it is not 1


def test_run_time_zero_shifts_every_scan_by_the_same_delay(world) -> None:
    _, other, a, b = _sessions(world, run_time_zero_std_ns=0.5)
    dt = other.radar.dt_ns
    lag = np.arange(-20, 21)
    # Cross-correlation peak per trace, refined by a parabola: the same lag everywhere.
    x, y = a.reshape(-1, a.shape[-1]), b.reshape(-1, b.shape[-1])
    cc = np.stack([(x * np.roll(y, -k, axis=1)).sum(axis=1) for k in lag], axis=1)
    k = cc.argmax(axis=1)
    assert np.ptp(k) == 0
    i = int(k[0])
    c0, c1, c2 = cc[:, i - 1].sum(), cc[:, i].sum(), cc[:, i + 1].sum()
    shift = (lag[i] + 0.5 * (c0 - c2) / (c0 - 2 * c1 + c2)) * dt
    assert shift == pytest.approx(other._run_shift, abs=0.25 * dt)
    assert abs(other._run_shift) > 0.0


def test_salted_slush_reflects_more_and_passes_less_by_the_sheet_formulas(world) -> None:
    from lgpr_sim.events import Events, surface_events
    from lgpr_sim.physics import reflection_coefficient, sheet_two_way_transmission

    s, u = _points()
    radar = RadarConfig()
    dry = build_column(world, get_weather("sunny"), s, u, radar.height, PATCH)
    slushy = build_column(
        world,
        get_weather("sunny", slush_mm=3.0, slush_conductivity=2.0),
        s,
        u,
        radar.height,
        PATCH,
    )
    assert dry.sheet_conductance is None
    g = slushy.sheet_conductance
    assert g.min() > 0 and np.ptp(g) > 0  # thicker in ruts and low spots
    assert np.median(g) == pytest.approx(2.0 * 0.003, rel=0.5)
    ev0, ev1 = (Events(len(s), radar, np.zeros(len(s), np.float32)) for _ in range(2))
    c0, c1 = surface_events(ev0, dry, radar), surface_events(ev1, slushy, radar)
    ratio = sheet_two_way_transmission(1.0, dry.eps_surface, g) / (
        1 - reflection_coefficient(1.0, dry.eps_surface) ** 2
    )
    np.testing.assert_allclose(c1 / c0, ratio, rtol=1e-6)
    assert (c1 < 0.6 * c0).all()  # 3 mm of brine-soaked slush costs more than 4 dB two-way
    # The surface echo itself is stronger (more negative).
    assert ev1.impulses().min(axis=1).mean() < ev0.impulses().min(axis=1).mean()


def test_spray_adds_one_fixed_ringing_per_channel_that_rises_with_the_gain(world) -> None:
    from lgpr_sim.mechanisms import AntennaSpray

    assert AntennaSpray.ringing_std(WeatherConfig(spray_ringing=0.04), 0.03) == pytest.approx(0.05)
    radar = RadarConfig(noise_std=0.0)
    plain = ScanSession(world, get_weather("snowy", spray_ringing=0.0), radar, rng(2))
    spray = ScanSession(world, get_weather("snowy", spray_ringing=0.04), radar, rng(2))
    s = np.linspace(10.0, 30.0, 6)
    su, axis = route_channel_points(np.stack([s, np.zeros(6), np.zeros(6)], 1), radar)
    diff = spray.render(su, axis, rng(4)) - plain.render(su, axis, rng(4))
    assert np.abs(diff).max() > 1e-3
    np.testing.assert_allclose(diff, np.broadcast_to(diff[:1], diff.shape), atol=1e-6)
    t = radar.times_ns
    early = np.abs(diff[0][:, (t > 1) & (t < 10)]).mean()
    assert np.abs(diff[0][:, t > 40]).max() > 0.05 * early  # the gain keeps the tail visible
