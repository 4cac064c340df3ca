"""The forward model's fast paths equal their plain references (issue 9, speed).

Each optimised step is checked against the straightforward computation it
replaced, bit for bit where the arithmetic is the same and to float rounding
where the order of a sum differs.
"""

from __future__ import annotations

import numpy as np
import pytest

from lgpr_sim import RadarConfig, WorldConfig, generate_world, get_weather, straight_route
from lgpr_sim.column import build_column
from lgpr_sim.events import Events, layer_events, surface_events
from lgpr_sim.fields import Field2D, field_stack
from lgpr_sim.forward import _NoiseBank, route_channel_points, simulate_scans
from lgpr_sim.parallel import keep_heap
from lgpr_sim.physics import reflection_coefficient


@pytest.fixture(scope="module")
def world():
    # Crossing utilities in trenches every few metres: backfill and trench bottoms appear.
    cfg = WorldConfig(
        route=straight_route(80.0),
        pipes_per_100m=12.0,
        trench_fraction=1.0,
        longitudinal_fraction=0.0,
    )
    return generate_world(cfg, np.random.default_rng(4))


def _drive(n: int = 300, s0: float = 20.0, speed: float = 10.0) -> np.ndarray:
    s = s0 + np.arange(n) * speed / 126.0
    return np.stack([s, -4.0 + 0.2 * np.sin(s), 0.02 * np.cos(s)], axis=1)


def test_field_stack_equals_fields_one_by_one() -> None:
    fields = [Field2D(k, sp, sp / 3) for k, sp in ((3, 8.0), (9, 8.0), (11, 15.0), (2**62, 0.7))]
    rng = np.random.default_rng(0)
    track = (np.repeat(np.arange(100, 120, 0.08), 11), np.tile(np.linspace(-5, -3, 11), 250))
    scattered = (rng.uniform(0, 1000, (6, 7)), rng.uniform(-14, 4, (6, 7)))  # the fallback
    for s, u in (track, scattered, (np.array(3.0), np.array(-1.0))):
        stacked = field_stack(fields, s, u)
        assert stacked.shape == (*np.shape(s), len(fields))
        for i, f in enumerate(fields):
            assert stacked[..., i].tobytes() == f.one_by_one(s, u).tobytes()
            assert f(s, u).tobytes() == f.one_by_one(s, u).tobytes()


def test_column_inputs_equal_the_separate_queries(world) -> None:
    s, u = np.linspace(5, 75, 400), np.linspace(-6, -2, 400)
    interfaces, porosity, moisture, eps_delta = world.column_inputs(s, u)
    assert interfaces.tobytes() == world.interface_depths(s, u).tobytes()
    assert porosity.tobytes() == world.porosity(s, u).tobytes()
    assert moisture.tobytes() == world.moisture_factor(s, u).tobytes()
    assert eps_delta.tobytes() == world.asphalt_eps_delta(s, u).tobytes()


def test_layer_index_counts_interfaces_above_each_bin(world) -> None:
    s, u = np.linspace(5, 75, 400), np.full(400, -4.0)
    col = build_column(world, get_weather("sunny"), s, u, 0.32, Field2D(1, 10.0, 3.0))
    zc = ((np.arange(col.layer.shape[1]) + 0.5) * col.dz).astype(np.float32)
    count = (zc[None, :, None] > col.interfaces[:, None, :]).sum(axis=2)
    in_trench = (zc[None, :] > col.interfaces[:, :1]) & (zc[None, :] < col.trench[:, None])
    assert in_trench.any()  # some trench is under these points
    assert np.array_equal(col.layer, np.where(in_trench, len(world.config.layers), count))


def test_layer_transmission_is_the_product_over_interfaces_above(world) -> None:
    radar = RadarConfig()
    s, u = np.linspace(5, 75, 400), np.full(400, -4.0)
    col = build_column(world, get_weather("rainy"), s, u, radar.height, Field2D(1, 10.0, 3.0))
    ev = Events(len(s), radar, np.zeros(len(s), np.float32))
    coupling = surface_events(ev, col, radar)
    transmit = layer_events(ev, world, col, coupling)
    # Reference: the loop over interfaces this replaced, in the same order.
    rows, dz = np.arange(len(s)), col.dz
    zc = (np.arange(col.eps.shape[1]) + 0.5) * dz
    expected = np.repeat(coupling.astype(np.float32)[:, None], len(zc), axis=1)
    depths = [*col.interfaces.T, np.where(col.trench > 0, col.trench, np.nan)]
    for z in depths:
        valid = np.isfinite(z)
        zz = np.where(valid, z, dz)
        r = reflection_coefficient(
            col.eps_at(rows, np.maximum(zz - dz / 2, 0.0)), col.eps_at(rows, zz + dz / 2)
        )
        below = valid[:, None] & (zc[None, :] > zz[:, None])
        expected = np.where(below, expected * (1 - r[:, None] ** 2), expected)
    assert np.isfinite(depths[-1]).any()
    assert transmit.tobytes() == expected.tobytes()


def test_dense_events_land_on_their_two_samples() -> None:
    radar = RadarConfig()
    rng = np.random.default_rng(2)
    n_rows, k = 40, 30
    shift = rng.normal(0, 0.02, n_rows).astype(np.float32)
    times = np.cumsum(rng.uniform(0.3, 4.0, (n_rows, k)), axis=1).astype(np.float32) - 5.0
    amps = rng.standard_normal((n_rows, k)).astype(np.float32)
    # Reference: every event split linearly over its two samples, dropped outside.
    pos = (times + (shift[:, None] + np.float32(radar.time_zero_ns))) * np.float32(1 / radar.dt_ns)
    inside = (pos >= 0) & (pos < radar.fft_size - 1)
    expected = np.zeros((n_rows, radar.fft_size))
    r, c = np.nonzero(inside)
    i0 = np.floor(pos[r, c]).astype(int)
    frac = pos[r, c] - np.floor(pos[r, c])
    np.add.at(expected, (r, i0), amps[r, c] * (1 - frac))
    np.add.at(expected, (r, i0 + 1), amps[r, c] * frac)
    assert (~inside).any() and inside.any()  # both cases are exercised
    for spacing in (None, 0.0):  # scanned spacing (np.add.at path when close) and forced
        ev = Events(n_rows, radar, shift)
        ev.add_dense(times.copy(), amps.copy(), spacing)
        np.testing.assert_allclose(ev.impulses(), expected, rtol=0, atol=1e-5)


def test_noise_rows_are_signed_bank_rows() -> None:
    radar = RadarConfig(samples=64, time_window_ns=12.0)
    bank = _NoiseBank(np.random.default_rng(0), radar, np.ones(radar.samples, np.float32))
    half = bank.bank[: bank.ROWS]
    assert np.array_equal(bank.bank[bank.ROWS :], -half)
    assert half.std() == pytest.approx(radar.noise_std, rel=0.02)
    traces = np.zeros((500, radar.samples), np.float32)
    bank.add_to(np.random.default_rng(1), traces)
    pick = np.random.default_rng(1).integers(0, 2 * bank.ROWS, size=500)
    sign = np.where(pick >= bank.ROWS, -1.0, 1.0)[:, None]
    assert np.array_equal(traces, sign * half[pick % bank.ROWS])


def test_pool_and_serial_scans_are_the_same_bytes(world) -> None:
    keep_heap()  # idempotent, and changes no result
    radar = RadarConfig()
    args = (world, get_weather("snowy"), _drive(), radar)
    one = simulate_scans(*args, np.random.default_rng(5), chunk=32, workers=1)
    two = simulate_scans(*args, np.random.default_rng(5), chunk=32, workers=2)
    assert one.tobytes() == two.tobytes()
    su, _ = route_channel_points(_drive(), radar)
    assert one.shape == (len(su), radar.channels, radar.samples)
