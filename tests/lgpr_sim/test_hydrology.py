"""Pavement hydrology: each mechanism's direction and magnitude, validation, determinism."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from lgpr_sim import WorldConfig, generate_world, get_weather, hydrology, straight_route
from lgpr_sim.column import build_column
from lgpr_sim.fields import Field2D
from lgpr_sim.physics import reflection_coefficient
from lgpr_sim.weather import WeatherConfig

PATCH = Field2D(1, 10.0, 3.0)


@pytest.fixture(scope="module")
def world():
    cfg = WorldConfig(route=straight_route(200.0), lanes=2, repairs_per_km=40.0)
    return generate_world(cfg, np.random.default_rng(8))


def _base_water(world, weather, s, u, trench=None):
    """Water added to the bins of the base [m3/m3], summed over depth, ``(P,)``."""
    cfg = world.config
    zc = ((np.arange(cfg.n_depth_bins) + 0.5) * cfg.depth_step).astype(np.float32)
    interfaces = world.interface_depths(s, u)
    layer = np.zeros((len(s), len(zc)), np.int8)
    for k in range(interfaces.shape[1]):
        layer += zc[None, :] > interfaces[:, k : k + 1]
    trench = np.zeros(len(s)) if trench is None else trench
    added = hydrology.rain_water(world, weather, s, u, zc, layer, interfaces, trench, PATCH)
    return np.where(layer == 1, added, 0.0).sum(axis=1)


def test_a_patch_wets_the_base_more_than_intact_asphalt(world) -> None:
    rep = world.repairs_near(0.0, world.length)
    assert len(rep.s0) > 0
    s = np.array([0.5 * (rep.s0[0] + rep.s1[0])] * 2)
    u = np.array([0.5 * (rep.u0[0] + rep.u1[0])] * 2)
    weather = get_weather("rainy")
    with_patch = _base_water(world, weather, s, u)
    without = _base_water(world, get_weather("rainy", patch_leakage=0.0), s, u)
    assert world.in_repair(s, u)[0] == 1.0
    assert with_patch[0] > without[0] + 1e-4


def test_trench_backfill_and_cracks_let_water_in_that_intact_asphalt_keeps_out(world) -> None:
    s, u = np.full(2, 50.0), np.full(2, -2.0)
    weather = get_weather("rainy")
    dry_trench, wet_trench = _base_water(world, weather, s, u, np.array([0.0, 1.5]))
    assert wet_trench > dry_trench
    sealed = WeatherConfig(
        rain_mm=60.0,
        hours_since_rain=2.0,
        crack_infiltration=0.0,
        intact_infiltration=0.0,
        shoulder_reach=0.0,
    )
    assert np.all(_base_water(world, sealed, s, u) == 0.0)


def test_transverse_cracks_make_metre_scale_variation_along_the_road(world) -> None:
    s = np.arange(10.0, 190.0, 0.1)
    water = _base_water(world, get_weather("rainy"), s, np.full_like(s, -4.0))
    assert water.max() > 3 * np.median(water)
    # Correlation drops below 0.5 within a couple of metres (cracks every 2.5 m).
    w = water - water.mean()
    lag = 20  # 2 m
    assert np.dot(w[:-lag], w[lag:]) / np.dot(w, w) < 0.5


def test_perched_water_raises_the_contrast_by_the_crim_fresnel_amount(world) -> None:
    """A perched band in the bottom of the subbase (over the less permeable subgrade).

    CRIM: water replacing air in the pores adds ``theta (sqrt(eps_w) - 1)`` to
    ``sqrt(eps)``, the same in every bin of the uniform band; Fresnel at the band's
    top then gives ``R = (n - (n + dn)) / (n + (n + dn))``.
    """
    s = np.linspace(20.0, 180.0, 50)
    u = np.full_like(s, -4.0)
    weather = get_weather("rainy", perched_fraction=0.05)  # below saturation everywhere
    c0 = build_column(world, replace(weather, perched_fraction=0.0), s, u, 0.32, PATCH)
    c1 = build_column(world, weather, s, u, 0.32, PATCH)
    cfg = world.config
    zc = (np.arange(cfg.n_depth_bins) + 0.5) * cfg.depth_step

    def band_over(k: int) -> np.ndarray:
        z = world.interface_depths(s, u)[:, k]
        return (zc[None, :] <= z[:, None]) & (zc[None, :] > z[:, None] - weather.perched_thickness)

    # Base over subbase (permeability 1.0 over 0.8) and subbase over subgrade (0.8 over 0.4).
    band = band_over(2)
    dn = np.sqrt(c1.eps) - np.sqrt(c0.eps)
    assert np.allclose(dn[~(band | band_over(1))], 0.0, atol=1e-5)  # only the bands change
    rows = np.arange(len(s))
    top = np.argmax(band, axis=1)
    d_band = np.where(band, dn, np.nan)
    assert np.allclose(np.nanmin(d_band, axis=1), np.nanmax(d_band, axis=1), atol=1e-4)
    theta = dn[rows, top] / (np.sqrt(weather.eps_water) - 1.0)
    assert theta.max() > 0.01  # one per cent by volume and more where it entered
    n_above = np.sqrt(c0.eps[rows, top - 1])
    n_band = np.sqrt(c0.eps[rows, top])
    r0 = reflection_coefficient(n_above**2, n_band**2)
    r1 = reflection_coefficient(c1.eps[rows, top - 1], c1.eps[rows, top])
    expected = (n_above - (n_band + dn[rows, top])) / (n_above + n_band + dn[rows, top])
    assert np.allclose(r1, expected, atol=1e-5)
    assert np.mean(np.abs(r1) - np.abs(r0)) > 0.002


def test_layers_dry_at_different_rates(world) -> None:
    s, u = np.linspace(20.0, 180.0, 80), np.full(80, -4.0)
    fresh = build_column(world, get_weather("rainy"), s, u, 0.32, PATCH)
    later = build_column(world, get_weather("rainy", hours_since_rain=24.0), s, u, 0.32, PATCH)
    sunny = build_column(world, get_weather("sunny"), s, u, 0.32, PATCH)
    left = {}
    for name, k in (("asphalt", 0), ("subgrade", 3)):
        mask = fresh.layer == k
        added_fresh = (fresh.eps - sunny.eps)[mask].sum()
        added_later = (later.eps - sunny.eps)[mask].sum()
        left[name] = added_later / added_fresh
    assert left["asphalt"] < 0.5 * left["subgrade"]


def test_water_table_saturates_and_frost_depth_varies(world) -> None:
    s, u = np.linspace(20.0, 180.0, 80), np.full(80, -4.0)
    high = build_column(world, get_weather("sunny", water_table_depth=1.5), s, u, 0.32, PATCH)
    low = build_column(world, get_weather("sunny"), s, u, 0.32, PATCH)
    assert np.all(high.eps[:, -1] > low.eps[:, -1] + 5.0)  # saturated at 3.6 m
    frost = hydrology.frozen_depth(world, get_weather("snowy"), s, u)
    assert frost.std() > 0.05 * frost.mean() and abs(frost.mean() - 0.4) < 0.1


def test_film_is_thicker_in_wheel_path_ruts(world) -> None:
    s = np.full(2, 50.0)
    u = np.array([-4.0, -4.0 + hydrology.WHEEL_PATH_OFFSET])
    film = hydrology.surface_film_mm(world, get_weather("rainy", low_spot_fraction=0.0), s, u)
    assert film[1] > film[0]


def test_hydrology_is_stateless_in_any_order(world) -> None:
    rng = np.random.default_rng(0)
    s, u = rng.uniform(5, 195, 300), rng.uniform(-5, 1, 300)
    order = rng.permutation(300)
    a = _base_water(world, get_weather("rainy"), s, u)
    b = _base_water(world, get_weather("rainy"), s[order], u[order])
    assert np.array_equal(a[order], b)


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("joint_spacing", 0.5, r"joint_spacing \[m\] must lie in \[1.0, 200.0\]"),
        ("crack_infiltration", 1.5, r"crack_infiltration must lie in \[0.0, 1.0\]"),
        ("perched_thickness", 0.0, r"perched_thickness \[m\] must lie in \[0.02, 0.5\]"),
        ("water_table_depth", 0.1, r"water_table_depth \[m\] must lie in \[0.3, 100.0\]"),
        ("frost_variability", -0.1, r"frost_variability must lie in \[0.0, 1.0\]"),
    ],
)
def test_bad_hydrology_parameters_name_the_field_and_range(field, value, message) -> None:
    with pytest.raises(ValueError, match=message):
        WeatherConfig(**{field: value})


def test_snow_drifts_and_is_packed_in_the_wheel_tracks(world) -> None:
    s = np.linspace(20.0, 180.0, 400)
    snowy = get_weather("snowy")
    depth, density = hydrology.snow_cover(world, snowy, s, np.full_like(s, -4.0))
    track, track_rho = hydrology.snow_cover(
        world, snowy, s, np.full_like(s, -4.0 + hydrology.WHEEL_PATH_OFFSET)
    )
    assert depth.std() > 0.1 * depth.mean()  # drifts
    assert track.mean() < 0.7 * depth.mean() and np.all(track_rho > density)
    col = build_column(world, snowy, s, np.full_like(s, -4.0), 0.32, PATCH)
    assert col.air_gap.std() > 0 and np.allclose(col.air_gap + depth, 0.32)
    uniform = build_column(
        world, get_weather("snowy", snow_variability=0.0), s, np.full_like(s, -4.0), 0.32, PATCH
    )
    assert np.ptp(uniform.air_gap) < 1e-12
