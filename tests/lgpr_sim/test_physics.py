"""Physics with answers computable by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lgpr_sim import RadarConfig, WorldConfig, generate_world, get_weather, straight_route
from lgpr_sim.forward import simulate_channel_scans
from lgpr_sim.materials import LayerConfig
from lgpr_sim.physics import (
    C0_M_PER_NS,
    archie_conductivity,
    attenuation_db_per_m,
    bistatic_cylinder_path_m,
    crim_permittivity,
    cylinder_two_way_time_ns,
    reflection_coefficient,
    snow_permittivity,
    topp_permittivity,
    two_way_time_ns,
    wave_speed_m_per_ns,
)


def test_topp_polynomial() -> None:
    for theta in (0.0, 0.1, 0.25, 0.4):
        expected = 3.03 + 9.3 * theta + 146 * theta**2 - 76.7 * theta**3
        assert float(topp_permittivity(theta)) == pytest.approx(expected)
    assert float(topp_permittivity(0.2)) == pytest.approx(10.1164)


def test_crim_end_members_and_mixture() -> None:
    # No pores: the solid. All water: water. Half solid (eps 4), half air: (0.5*2 + 0.5*1)^2.
    assert float(crim_permittivity(0.0, 0.0, 5.0)) == pytest.approx(5.0)
    assert float(crim_permittivity(1.0, 1.0, 5.0)) == pytest.approx(80.0)
    assert float(crim_permittivity(0.5, 0.0, 4.0)) == pytest.approx(2.25)
    # Frozen water is ice, not free water.
    liquid = float(crim_permittivity(0.4, 0.2, 5.0))
    frozen = float(crim_permittivity(0.4, 0.0, 5.0, ice=0.2))
    assert frozen < liquid
    with pytest.raises(ValueError, match="exceeds porosity"):
        crim_permittivity(0.2, 0.3, 5.0)


def test_crim_and_topp_agree_roughly_for_a_sandy_soil() -> None:
    theta = np.linspace(0.05, 0.3, 6)
    crim = crim_permittivity(0.4, theta, 4.7)
    topp = topp_permittivity(theta)
    assert np.all(np.abs(crim - topp) / topp < 0.25)


def test_archie_and_attenuation() -> None:
    assert float(archie_conductivity(0.4, 0.4, 0.05, 1.5, 2.0)) == pytest.approx(0.05 * 0.4**1.5)
    assert float(archie_conductivity(0.4, 0.2, 0.05, 1.5, 2.0)) == pytest.approx(
        0.05 * 0.4**1.5 * 0.25
    )
    assert float(attenuation_db_per_m(0.01, 4.0)) == pytest.approx(1636 * 0.01 / 2)
    assert float(wave_speed_m_per_ns(4.0)) == pytest.approx(C0_M_PER_NS / 2)


def test_reflection_coefficients() -> None:
    assert float(reflection_coefficient(1.0, 9.0)) == pytest.approx(-0.5)
    assert float(reflection_coefficient(9.0, 1.0)) == pytest.approx(0.5)
    assert float(reflection_coefficient(6.0, 6.0)) == 0.0
    assert float(snow_permittivity(0.0)) == pytest.approx(1.0)
    assert 1.2 < float(snow_permittivity(0.3)) < 2.0


def test_cylinder_times() -> None:
    v = float(wave_speed_m_per_ns(6.0))
    assert float(cylinder_two_way_time_ns(0.0, 0.5, 0.05, v)) == pytest.approx(2 * 0.45 / v)
    assert float(cylinder_two_way_time_ns(0.3, 0.5, 0.05, v)) == pytest.approx(
        2 * (math.hypot(0.3, 0.5) - 0.05) / v
    )
    # With zero separation the bistatic path is the monostatic one.
    x = np.array([[0.3, 0.0]])
    path = bistatic_cylinder_path_m(x, x, np.array([[0.0, -0.5]]), 0.05)
    assert float(path[0]) == pytest.approx(2 * (math.hypot(0.3, 0.5) - 0.05), abs=1e-7)


def _flat_interface_scan(depth: float, eps_top: float, eps_bottom: float) -> tuple[float, float]:
    """Pick time and peak of a flat interface reflection in a fixed two-layer ground."""
    layers = (
        LayerConfig("top", depth, permittivity=eps_top, conductivity=0.0, heterogeneity=0.0),
        LayerConfig(
            "bottom", math.inf, permittivity=eps_bottom, conductivity=0.0, heterogeneity=0.0
        ),
    )
    cfg = WorldConfig(
        route=straight_route(10.0),
        lanes=1,
        layers=layers,
        pipes_per_100m=0.0,
        repairs_per_km=0.0,
        scatterers_per_m2=0.0,
        depth_step=0.01,
    )
    world = generate_world(cfg, np.random.default_rng(0))
    radar = RadarConfig(
        elements=2,
        array_width=0.1,
        height=0.0,
        samples=2048,
        time_window_ns=60.0,
        center_frequency_mhz=250.0,
        band_mhz=None,
        noise_std=0.0,
        gain_jitter=0.0,
        time_zero_jitter_ns=0.0,
        range_gain_db_per_ns=0.0,
    )
    su = np.array([[[5.0, 0.0]]])
    scan = simulate_channel_scans(
        world, get_weather("sunny"), su, np.array([[1.0, 0.0]]), radar, np.random.default_rng(0)
    )[0, 0]
    t = radar.times_ns
    late = t > 5.0  # past the direct wave and its tail
    k = int(np.argmax(np.abs(scan) * late))
    return float(t[k]), float(scan[k])


@pytest.mark.parametrize(("depth", "eps"), [(0.5, 4.0), (1.0, 9.0), (0.8, 16.0)])
def test_flat_interface_reflects_at_two_d_sqrt_eps_over_c(depth: float, eps: float) -> None:
    t, peak = _flat_interface_scan(depth, eps, eps * 2.5)
    expected = 2 * depth * math.sqrt(eps) / C0_M_PER_NS
    assert t == pytest.approx(expected, abs=0.05)
    assert expected == pytest.approx(float(two_way_time_ns(depth, eps)))
    assert peak < 0  # into a denser medium: negative reflection coefficient


def test_flat_interface_polarity_flips_for_a_lighter_layer_below() -> None:
    _, peak = _flat_interface_scan(0.6, 9.0, 4.0)
    assert peak > 0
