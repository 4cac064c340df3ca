"""The dielectric column under each channel: permittivity, conductivity, travel time.

Every channel ground point gets a vertical column of depth bins. Its layer at
each depth comes from the world (interfaces, trenches), its water from the
weather; permittivity follows by CRIM, conductivity by Archie, and the
two-way travel time and amplitude loss accumulate bin by bin along a vertical
ray. This is the approximation: rays through the layers are vertical; slant
paths to off-nadir targets (pipes, scatterers) use the column's mean velocity
and loss down to the target depth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lgpr_sim import hydrology
from lgpr_sim.fields import Field2D
from lgpr_sim.materials import LayerConfig
from lgpr_sim.physics import C0_M_PER_NS, EPS_ICE, LOWLOSS_DB_PER_M, snow_permittivity
from lgpr_sim.weather import WeatherConfig
from lgpr_sim.world import World

ARCHIE_M = 1.5  # cementation exponent [-]; saturation exponent 2 (Archie)


@dataclass
class Column:
    """Columns under ``P`` points, with ``B`` depth bins of ``dz`` metres.

    Arrays are ``(P, B)`` unless noted. Times are two-way [ns] from transmission
    and include the air gap and any snow; ``att_top`` is the two-way amplitude
    factor from the surface to the top of each bin [-].
    """

    dz: float
    layer: NDArray[np.int64]  # layer index per bin (len(layers) = backfill)
    eps: NDArray[np.float64]
    sigma: NDArray[np.float64]  # [S/m]
    t_top: NDArray[np.float64]  # [ns]
    att_top: NDArray[np.float64]
    interfaces: NDArray[np.float64]  # (P, K) depths [m] of layer bottoms
    trench: NDArray[np.float64]  # (P,) backfill bottom depth [m], 0 where none
    t_ground: NDArray[np.float64]  # (P,) two-way time to the road surface [ns]
    eps_surface: NDArray[np.float64]  # (P,) effective permittivity of the wet top [-]
    eps_snow: NDArray[np.float64]  # (P,) snow permittivity [-] (1 where there is no snow)
    air_gap: NDArray[np.float64]  # (P,) antenna to snow or road surface [m]
    slowness2: NDArray[np.float64]  # two-way slowness [ns/m]
    loss_rate: NDArray[np.float64]  # two-way amplitude loss [Np/m]

    def blend(self, lo: NDArray[np.int64], hi: NDArray[np.int64], w: NDArray[np.float32]) -> Column:
        """Columns between rows: ``(1 - w) * row[lo] + w * row[hi]`` for continuous fields.

        Layer indices, interfaces, trenches, permittivity (read only for
        reflection coefficients at interfaces and targets) and conductivity (read by
        nothing downstream: ``loss_rate`` carries it) come from the nearer row. Used to
        fill in columns between anchor scans a few centimetres apart.
        """
        near = np.where(w < 0.5, lo, hi)
        wc = w[:, None]

        def mix(a: NDArray) -> NDArray:
            at_lo = a[lo]
            out = a[hi]
            out -= at_lo
            out *= wc
            out += at_lo  # a[lo] + wc * (a[hi] - a[lo]), without temporaries
            return out

        return Column(
            dz=self.dz, layer=self.layer[near], eps=self.eps[near], sigma=self.sigma[near],
            t_top=mix(self.t_top), att_top=mix(self.att_top), interfaces=self.interfaces[near],
            trench=self.trench[near], t_ground=self.t_ground[near],
            eps_surface=self.eps_surface[lo] + w * (self.eps_surface[hi] - self.eps_surface[lo]),
            eps_snow=self.eps_snow[near], air_gap=self.air_gap[near], slowness2=mix(self.slowness2),
            loss_rate=mix(self.loss_rate),
        )  # fmt: skip

    def flat_index(self, rows: NDArray[np.int64], z: NDArray[np.float64]) -> NDArray[np.int64]:
        """Flat index into ``(P, B)`` arrays of the bin holding depth ``z`` [m] in ``rows``."""
        n_bins = self.eps.shape[1]
        b = np.clip((z / self.dz).astype(np.int64), 0, n_bins - 1)
        return rows * n_bins + b

    def time_at(self, rows: NDArray[np.int64], z: NDArray[np.float64]) -> NDArray[np.float64]:
        """Two-way time [ns] to depth ``z`` [m] in columns ``rows``, within bins."""
        i = self.flat_index(rows, z)
        b = i % self.eps.shape[1]
        return self.t_top.ravel()[i] + (z - b * self.dz) * self.slowness2.ravel()[i]

    def attenuation_at(
        self, rows: NDArray[np.int64], z: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Two-way amplitude factor [-] from the surface to depth ``z`` [m]."""
        i = self.flat_index(rows, z)
        b = i % self.eps.shape[1]
        return self.att_top.ravel()[i] * np.exp(-(z - b * self.dz) * self.loss_rate.ravel()[i])

    def eps_at(self, rows: NDArray[np.int64], z: NDArray[np.float64]) -> NDArray[np.float64]:
        """Permittivity of the bin holding depth ``z`` [m] in columns ``rows``."""
        return self.eps.ravel()[self.flat_index(rows, z)]


def _layer_index(zc: NDArray[np.float32], interfaces: NDArray[np.float64]) -> NDArray[np.int8]:
    """Layer of every bin ``(P, B)``: the number of interfaces above its centre ``zc``.

    Interfaces increase with depth, so each row is a run of 0s, then 1s, and so on.
    """
    n_rows, n_bins = len(interfaces), len(zc)
    first_below = np.searchsorted(zc.astype(np.float64), interfaces, side="right")
    counts = np.diff(first_below, axis=1, prepend=0, append=n_bins)
    runs = np.tile(np.arange(interfaces.shape[1] + 1, dtype=np.int8), n_rows)
    return np.repeat(runs, counts.ravel()).reshape(n_rows, n_bins)


def build_column(
    world: World,
    weather: WeatherConfig,
    s: NDArray[np.float64],
    u: NDArray[np.float64],
    height: float,
    patchiness: Field2D,
) -> Column:
    """Columns under the points ``(s, u)`` for antennas ``height`` metres above the road.

    ``patchiness`` is the run's random wetting pattern (not persistent).
    """
    cfg = world.config
    layers: tuple[LayerConfig, ...] = (*cfg.layers, cfg.backfill)
    n_bins, dz = cfg.n_depth_bins, cfg.depth_step
    f32 = np.float32
    zc = ((np.arange(n_bins) + 0.5) * dz).astype(f32)  # bin centres [m]

    interfaces, porosity, moisture_factor, eps_delta = world.column_inputs(s, u)
    trench = world.trench_bottom(s, u)
    layer = _layer_index(zc, interfaces)
    if interfaces.shape[1] and trench.max(initial=0.0) > 0:
        in_trench = (zc[None, :] > interfaces[:, :1]) & (zc[None, :] < trench[:, None])
        np.copyto(layer, np.int8(len(cfg.layers)), where=in_trench)

    prop = {
        name: np.array([getattr(lay, name) for lay in layers], dtype=f32)
        for name in ("eps_solid", "water_content", "porosity", "permeability", "sigma_surface")
    }
    # Per point and layer first (P, L), then gathered to bins (P, B) with one index.
    phi_t = porosity.astype(f32)
    eps_solid_t = np.repeat(prop["eps_solid"][None, :], len(s), axis=0)
    eps_solid_t[:, 0] += eps_delta.astype(f32)
    moisture = moisture_factor.astype(f32)[:, None]
    dry_t = prop["water_content"] * (phi_t / prop["porosity"]) * moisture  # dry-day water
    index = layer + (np.arange(len(s)) * len(layers))[:, None]
    phi = phi_t.ravel()[index]
    water = dry_t.ravel()[index]
    root_solid = np.sqrt(eps_solid_t).ravel()[index]
    phi_m = (phi_t**ARCHIE_M).ravel()[index]
    sigma_surface = np.tile(prop["sigma_surface"], len(s))[index]

    if weather.rain_mm > 0:
        rain = hydrology.rain_water(world, weather, s, u, zc, layer, interfaces, trench, patchiness)
        water = np.minimum(water + rain, f32(0.95) * phi)
    if weather.water_table_depth < cfg.max_depth:
        table = hydrology.water_table_depth(world, weather, s, u).astype(f32)
        water = np.where(zc[None, :] > table[:, None], f32(0.95) * phi, water)
    liquid, ice = water, None
    frozen = weather.frozen_depth > 0
    if frozen:
        frost = hydrology.frozen_depth(world, weather, s, u).astype(f32)
        top = zc[None, :] < frost[:, None]
        liquid = np.where(top, water * f32(weather.unfrozen_fraction), water)
        # Ice takes 9 % more room than its water; it never overfills the pores.
        ice = np.where(top, np.minimum((water - liquid) * f32(1.09), phi - liquid), f32(0.0))

    # CRIM and Archie, as lgpr_sim.physics.crim_permittivity / archie_conductivity
    # (inlined on per-layer tables: this is the forward model's hot path).
    air = phi - liquid
    if ice is not None:
        air -= ice
    np.maximum(air, f32(0.0), out=air)
    root = 1 - phi
    root *= root_solid
    root += liquid * f32(np.sqrt(weather.eps_water))
    root += air
    if ice is not None:
        root += ice * f32(np.sqrt(EPS_ICE))
    eps = root * root
    sat = liquid / phi
    np.minimum(sat, f32(1.0), out=sat)
    sigma = phi_m * f32(weather.pore_water_conductivity)
    sigma *= sat
    sigma += sigma_surface
    sigma *= sat
    for i, lay in enumerate(layers):
        if lay.fixed:
            eps = np.where(layer == i, f32(lay.permittivity), eps)
            sigma = np.where(layer == i, f32(lay.conductivity), sigma)

    # Snow drifts and is packed thinner and denser in the wheel tracks.
    snow_depth, snow_density = hydrology.snow_cover(world, weather, s, u)
    eps_snow = np.ones(len(s))
    if weather.snow_depth > 0:
        eps_snow = snow_permittivity(snow_density, 0.03 if weather.snow_is_wet else 0.0)
    air_gap = np.maximum(height - snow_depth, 0.0)
    t_ground = 2.0 * air_gap / C0_M_PER_NS + 2.0 * snow_depth * np.sqrt(eps_snow) / C0_M_PER_NS
    root_eps = np.sqrt(eps)
    slowness2 = root_eps * f32(2.0 / C0_M_PER_NS)
    dt_bin = f32(dz) * slowness2
    t_top = np.cumsum(dt_bin, axis=1)
    t_top += t_ground.astype(f32)[:, None]
    t_top -= dt_bin
    # 2 x attenuation_neper_per_m(sigma, eps), reusing sqrt(eps).
    loss_rate = LOWLOSS_DB_PER_M * sigma
    loss_rate /= root_eps
    loss_rate /= 20.0 / math.log(10.0)
    loss_rate *= f32(2.0)
    loss = f32(dz) * loss_rate
    att_top = np.cumsum(loss, axis=1)
    att_top -= loss
    np.negative(att_top, out=att_top)
    np.exp(att_top, out=att_top)

    # A water film on the road wets the top: mix it into the first bin's permittivity.
    # Ponding in ruts and low spots makes it thicker in places.
    film = np.minimum(hydrology.surface_film_mm(world, weather, s, u) / 1000.0 / dz, 0.5)
    root = (1.0 - film) * np.sqrt(eps[:, 0]) + film * np.sqrt(weather.eps_water)
    return Column(
        dz=dz,
        layer=layer,
        eps=eps,
        sigma=sigma,
        t_top=t_top,
        att_top=att_top,
        interfaces=interfaces,
        trench=trench,
        t_ground=t_ground,
        eps_surface=root**2,
        eps_snow=eps_snow,
        air_gap=air_gap,
        slowness2=slowness2,
        loss_rate=loss_rate,
    )
