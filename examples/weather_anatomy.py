"""Anatomy of the weather: what rain and snow do to the scans, and why sequences help.

Writes four PNGs to a folder (default ``out/weather_anatomy``)::

    python examples/weather_anatomy.py [OUT_DIR] [--seed 3] [--length 300]

1. ``same_place.png``: one channel along 30 m of road, sunny, rainy and snowy at
   one colour scale, and the rainy and snowy differences from sunny.
2. ``delay_amplitude.png``: the change of two-way time [ns] and of two-way
   amplitude [dB] with depth along 60 m of road (rainy and snowy against sunny),
   and their mean and spread per depth.
3. ``margins.png``: per query frame (paper protocol, every 20th scan), the raw-NCC
   similarity of the true place minus that of the best wrong place (outside +-5
   frames), in units of the row's spread; a frame is found when it is > 0.
4. ``correlation_length.png``: the along-track correlation of scans with scans
   ``lag`` metres further on, and of the weather change (rainy or snowy minus
   sunny) with itself: the change decorrelates within metres, so it acts on a
   sequence of frames partly at random.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib.pyplot as plt
import numpy as np

from lgpr_eval.commands.evaluate import frames
from lgpr_sim import RadarConfig, WorldConfig, generate_world, get_weather, straight_route
from lgpr_sim.column import build_column
from lgpr_sim.driving import DrivePlan, constant_speed, make_run
from lgpr_sim.fields import Field2D
from lgpr_sim.forward import simulate_scans
from localizers.descriptors.catalog import get_descriptor
from localizers.metrics import nearest_map_indices
from localizers.sequence.similarity import ncc_matrix

WEATHERS = ("sunny", "rainy", "snowy")
COLOURS = {"sunny": "tab:orange", "rainy": "tab:blue", "snowy": "tab:purple"}


def same_place(world, radar, out: Path) -> None:
    s = np.arange(100.0, 130.0, 0.05)
    poses = np.stack([s, np.full_like(s, -4.0), np.zeros_like(s)], axis=1)
    quiet = RadarConfig(noise_std=0.0, gain_jitter=0.0, time_zero_jitter_ns=0.0)
    scans = {
        w: simulate_scans(world, get_weather(w), poses, quiet, np.random.default_rng(0))[:, 5]
        for w in WEATHERS
    }
    panels = [(w, scans[w]) for w in WEATHERS]
    panels += [(f"{w} - sunny", scans[w] - scans["sunny"]) for w in ("rainy", "snowy")]
    vmax = float(np.percentile(np.abs(np.stack(list(scans.values()))), 99))
    fig, axes = plt.subplots(1, 5, figsize=(17, 5), sharey=True)
    extent = (s[0], s[-1], radar.times_ns[-1], radar.times_ns[0])
    for ax, (title, img) in zip(axes, panels, strict=True):
        im = ax.imshow(img.T, aspect="auto", cmap="seismic", vmin=-vmax, vmax=vmax, extent=extent)
        ax.set_title(title)
        ax.set_xlabel("along track s [m]")
    axes[0].set_ylabel("two-way time [ns]")
    fig.colorbar(im, ax=axes, label="amplitude [-] (one scale for all panels)", shrink=0.9)
    fig.suptitle("Channel 6, lane 1, the same 30 m in three weathers (no noise, no jitter)")
    fig.savefig(out / "same_place.png", dpi=110)
    plt.close(fig)


def delay_amplitude(world, radar, out: Path) -> None:
    s = np.arange(100.0, 160.0, 0.05)
    u = np.full_like(s, -4.0)
    patch = Field2D(11, 10.0, 3.0)
    cols = {w: build_column(world, get_weather(w), s, u, radar.height, patch) for w in WEATHERS}
    cfg = world.config
    depth = (np.arange(cfg.n_depth_bins) + 0.5) * cfg.depth_step
    fig, axes = plt.subplots(2, 3, figsize=(16, 8), gridspec_kw={"width_ratios": [3, 3, 1.4]})
    for row, w in enumerate(("rainy", "snowy")):
        delay = cols[w].t_top - cols["sunny"].t_top  # [ns]
        amp_db = 20 * np.log10(cols[w].att_top / cols["sunny"].att_top)
        for ax, img, label, cmap in (
            (axes[row, 0], delay, "delay [ns]", "viridis"),
            (axes[row, 1], amp_db, "amplitude change [dB]", "RdBu"),
        ):
            lim = float(np.percentile(np.abs(img), 99)) or 1.0
            vmin = -lim if cmap == "RdBu" else float(img.min())
            im = ax.imshow(
                img.T,
                aspect="auto",
                cmap=cmap,
                vmin=vmin,
                vmax=lim,
                extent=(s[0], s[-1], depth[-1], depth[0]),
            )
            fig.colorbar(im, ax=ax, label=label)
            ax.set_title(f"{w} - sunny: two-way {label}")
            ax.set_ylabel("depth [m]")
            ax.set_xlabel("along track s [m]")
        ax = axes[row, 2]
        for img, label, c in (
            (delay, "delay [ns]", "k"),
            (amp_db / 10, "amplitude [dB / 10]", "r"),
        ):
            m, sd = img.mean(axis=0), img.std(axis=0)
            ax.plot(m, depth, c, label=f"mean {label}")
            ax.fill_betweenx(depth, m - sd, m + sd, color=c, alpha=0.2, label="+-1 std along road")
        ax.invert_yaxis()
        ax.set_xlabel("change")
        ax.set_title("per depth")
        ax.legend(fontsize=7)
    fig.suptitle("Where the weather acts: change against the sunny column under lane 1")
    fig.tight_layout()
    fig.savefig(out / "delay_amplitude.png", dpi=110)
    plt.close(fig)


def runs(world, radar, seed: int) -> dict:
    streams = np.random.default_rng(seed + 100).spawn(len(WEATHERS) + 1)
    plan = DrivePlan(start_lane=1, speed=constant_speed(20.0), wander_std=0.05)
    out = {"map": make_run(world, get_weather("sunny"), plan, radar, streams[0])}
    qplan = DrivePlan(start_lane=1, speed=constant_speed(20.0), wander_std=0.1)
    for w, st in zip(WEATHERS, streams[1:], strict=True):
        out[w] = make_run(world, get_weather(w), qplan, radar, st)
    return out


def margins(all_runs: dict, out: Path) -> None:
    desc = get_descriptor("raw")
    m = frames(all_runs["map"], 20)
    dm = desc.extract(m.scans)
    fig, ax = plt.subplots(figsize=(8, 5))
    bins = np.linspace(-4, 4, 41)
    for w in WEATHERS:
        q = frames(all_runs[w], 20)
        sim = ncc_matrix(desc.extract(q.scans), dm)
        truth = nearest_map_indices(q.s, m.s)
        near = np.abs(np.arange(sim.shape[1])[None, :] - truth[:, None]) <= 5
        true = np.where(near, sim, -np.inf).max(axis=1)
        wrong = np.where(near, -np.inf, sim).max(axis=1)
        margin = (true - wrong) / sim.std(axis=1)
        found = float(np.mean(margin > 0))
        label = f"{w}: single-scan R@1 {found:.2f}, median {np.median(margin):+.2f}"
        ax.hist(margin, bins, histtype="step", lw=2, color=COLOURS[w], label=label)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("(true place - best wrong place) / row std of raw NCC [-]")
    ax.set_ylabel("query frames")
    ax.set_title(
        f"Similarity margin, paper protocol (every 20th scan, +-5 frames); "
        f"chance R@1 {11 / len(m.s):.2f}",
        fontsize=9,
    )
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "margins.png", dpi=110)
    plt.close(fig)


def correlation_length(world, radar, out: Path) -> None:
    step = 0.1
    s = np.arange(50.0, 250.0, step)
    poses = np.stack([s, np.full_like(s, -4.0), np.zeros_like(s)], axis=1)
    quiet = RadarConfig(noise_std=0.0, gain_jitter=0.0, time_zero_jitter_ns=0.0)
    scans = {
        w: simulate_scans(world, get_weather(w), poses, quiet, np.random.default_rng(0)).reshape(
            len(s), -1
        )
        for w in WEATHERS
    }
    lags = np.arange(0, 60)
    fig, ax = plt.subplots(figsize=(8, 5))

    def corr(x: np.ndarray) -> np.ndarray:
        x = x - x.mean(axis=1, keepdims=True)
        x = x / np.linalg.norm(x, axis=1, keepdims=True)
        return np.array([np.mean(np.sum(x[: len(x) - k] * x[k:], axis=1)) for k in lags])

    sunny = scans["sunny"] - scans["sunny"].mean(axis=0)  # background removed
    ax.plot(lags * step, corr(sunny), "k", label="sunny scans (mean trace removed)")
    for w in ("rainy", "snowy"):
        change = scans[w] - scans["sunny"]
        c = corr(change - change.mean(axis=0))
        half = lags[np.argmax(c < 0.5)] * step
        ax.plot(
            lags * step,
            c,
            color=COLOURS[w],
            label=f"{w} - sunny change (falls to 0.5 at {half:.1f} m)",
        )
    ax.axvline(
        20 * 20.0 / radar.sweep_rate_hz,
        color="gray",
        ls="--",
        label="frame spacing of the paper protocol at 20 m/s",
    )
    ax.set_xlabel("along-track lag [m]")
    ax.set_ylabel("mean correlation [-]")
    ax.set_title("Along-track correlation of scans and of the weather change (lane 1)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "correlation_length.png", dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", default="out/weather_anatomy")
    parser.add_argument("--seed", type=int, default=3, help="world seed")
    parser.add_argument("--length", type=float, default=300.0, help="road length [m]")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    world = generate_world(
        WorldConfig(route=straight_route(args.length), lanes=2), np.random.default_rng(args.seed)
    )
    radar = RadarConfig()
    same_place(world, radar, out)
    delay_amplitude(world, radar, out)
    margins(runs(world, radar, args.seed), out)
    correlation_length(world, radar, out)
    print(f"wrote {sorted(p.name for p in out.glob('*.png'))} to {out}")


if __name__ == "__main__":
    main()
