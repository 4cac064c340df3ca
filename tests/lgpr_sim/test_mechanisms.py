"""The weather-mechanism pipeline: ownership of fields, order, sweep axes, extension."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lgpr_common import ConfigError
from lgpr_sim import WorldConfig, generate_world, get_weather, straight_route
from lgpr_sim.column import build_column
from lgpr_sim.fields import Field2D
from lgpr_sim.mechanisms import MECHANISMS, Mechanism, pipeline, register, sweep_axes
from lgpr_sim.physics import archie_conductivity, crim_permittivity
from lgpr_sim.weather import WeatherConfig


def test_every_weather_field_is_owned_by_exactly_one_mechanism() -> None:
    owned = [spec.name for unit in pipeline() for spec in unit.fields]
    assert len(owned) == len(set(owned))
    fields = {f.name for f in dataclasses.fields(WeatherConfig)} - {"name"}
    assert set(owned) == fields


def test_pipeline_order_puts_water_before_mixing_before_travel_times() -> None:
    names = [unit.name for unit in pipeline()]
    assert names.index("rain") < names.index("frost") < names.index("dielectric")
    assert names.index("dielectric") < names.index("propagation")
    assert names[0] == "dry_ground"


def test_sweep_axes_name_their_preset_and_unit() -> None:
    axes = sweep_axes()
    assert axes["rain_mm"].preset == "rainy" and axes["rain_mm"].unit == "mm"
    assert axes["frozen_depth"].preset == "snowy" and axes["frozen_depth"].unit == "m"
    for axis in axes.values():  # each axis is a field of the preset it varies
        assert hasattr(get_weather(axis.preset), axis.name)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("infiltration_depth", 0.0, r"infiltration_depth \[m\] must be finite and > 0"),
        ("snow_density", 2.0, r"snow_density \[g/cm3\] must lie in \[0.05, 0.917\]"),
        ("temperature_c", 60.0, r"temperature_c \[degC\] must lie in \[-40.0, 45.0\]"),
    ],
)
def test_a_unit_validates_its_own_fields_by_name_and_range(field, value, message) -> None:
    with pytest.raises(ConfigError, match=message):
        WeatherConfig(**{field: value})


def test_a_registered_unit_runs_in_its_place_and_a_taken_order_is_refused() -> None:
    world = generate_world(WorldConfig(route=straight_route(60.0)), np.random.default_rng(2))
    s, u = np.linspace(5.0, 55.0, 50), np.zeros(50)
    patch = Field2D(3, 10.0, 3.0)
    before = build_column(world, get_weather("sunny"), s, u, 0.32, patch)

    class Soak(Mechanism):  # a toy: every bin 0.01 wetter, before the mixing
        name, order = "toy_soak", 36

        def apply(self, st) -> None:
            st.water = np.minimum(st.water + np.float32(0.01), np.float32(0.95) * st.phi)

    register(Soak)
    try:
        after = build_column(world, get_weather("sunny"), s, u, 0.32, patch)
        with pytest.raises(ConfigError, match="order 36 is taken"):

            class Clash(Soak):
                name = "toy_clash"

            register(Clash)
    finally:
        MECHANISMS._items.pop("toy_soak")
    assert (after.eps >= before.eps).all() and (after.eps > before.eps).mean() > 0.5
    assert after.t_top[:, -1].mean() > before.t_top[:, -1].mean()  # travel times follow


def test_column_permittivity_and_conductivity_are_crim_and_archie() -> None:
    world = generate_world(WorldConfig(route=straight_route(60.0)), np.random.default_rng(2))
    s, u = np.linspace(5.0, 55.0, 20), np.zeros(20)
    col = build_column(world, get_weather("rainy"), s, u, 0.32, Field2D(3, 10.0, 3.0))
    # Rebuild one bin of the base layer from its inputs with the general functions.
    layer = world.config.layers[1]
    row, b = 7, int(np.argmax(col.layer[7] == 1))
    phi = float(world.column_inputs(s[row : row + 1], u[row : row + 1])[1][0, 1])
    eps = float(col.eps[row, b])
    root = np.sqrt(eps)
    # Water content that CRIM inverts to this permittivity, then Archie's sigma for it.
    w_rain = get_weather("rainy")
    theta = (root - (1 - phi) * np.sqrt(layer.eps_solid) - phi) / (np.sqrt(w_rain.eps_water) - 1)
    assert 0.0 < theta < phi  # a water content, not an artefact of the inversion
    assert float(crim_permittivity(phi, theta, layer.eps_solid, eps_water=w_rain.eps_water)) == (
        pytest.approx(eps, rel=1e-5)
    )
    sigma = archie_conductivity(
        phi, theta, w_rain.pore_water_conductivity, sigma_surface=layer.sigma_surface
    )
    assert float(sigma) == pytest.approx(float(col.sigma[row, b]), rel=1e-4)
