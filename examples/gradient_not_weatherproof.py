"""Why gradient features are not weather-proof: what gprHOG keeps and loses, depth by depth.

Writes three PNGs to a folder (default ``out/gradient_not_weatherproof``)::

    python examples/gradient_not_weatherproof.py [OUT_DIR] [--seed 7] [--length 400]

1. ``scans.png``: one place, channel 5 along 20 m, as mapped on a sunny day and
   as driven in snow without and with the spray ringing (one colour scale).
2. ``agreement_by_depth.png``: at the true place, the correlation of map and
   query per depth: raw scans (per 1.4 ns window) and gprHOG blocks (per block
   column), with the map scan's share of energy per depth; snowy without and
   with the spray ringing. Raw NCC weights each depth by its energy, which sits
   in the top few nanoseconds; gprHOG gives every block the same weight, so the
   deep blocks, where ringing (or noise) replaces the ground's gradients, count
   as much as the shallow ones.
3. ``recall_by_mechanism.png``: single-scan Recall@1 (paper protocol) of raw,
   gprHOG and HOVPS for a sunny query, the snowy preset without its new
   mechanism, with salted slush, with the spray ringing (the preset) and with
   both, beside Table II and the chance level.

The world seed (default 7) is not one the presets were tuned on (0-2).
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
from lgpr_sim.driving import DrivePlan, constant_speed, make_run
from localizers.descriptors.catalog import get_descriptor
from localizers.metrics import nearest_map_indices, paper_recall_at_k
from localizers.sequence.similarity import ncc_matrix

FIELD_R1 = {
    "raw": {"sunny": 0.78, "snowy": 0.15},
    "gprHOG": {"sunny": 0.76, "snowy": 0.09},
    "HOVPS": {"sunny": 0.75, "snowy": 0.06},
}
NEW = {"spray_ringing": 0.0}  # the snowy preset's new mechanism, off


def drives(seed: int, length: float) -> tuple:
    """World, radar, the sunny map run and a query maker (same stream for every query)."""
    world_rng, run_rng = np.random.default_rng(seed).spawn(2)
    world = generate_world(WorldConfig(route=straight_route(length), lanes=3), world_rng)
    radar = RadarConfig()
    map_stream, query_seed = run_rng.spawn(2)
    plan = DrivePlan(start_lane=1, speed=constant_speed(20.0), wander_std=0.05)
    map_run = make_run(world, get_weather("sunny"), plan, radar, map_stream)
    qplan = DrivePlan(start_lane=1, speed=constant_speed(20.0), wander_std=0.1)
    state = query_seed.bit_generator.state

    def query(weather: str, **changes: float):
        stream = np.random.default_rng()
        stream.bit_generator.state = state  # common random numbers: same drive
        return make_run(world, get_weather(weather, **changes), qplan, radar, stream)

    return world, radar, map_run, query


def plot_scans(radar, map_run, queries: dict, out: Path) -> None:
    panels = {"sunny map": map_run, **queries}
    imgs = {}
    for name, run in panels.items():
        s = run.channel_su[:, 5, 0]
        i0, i1 = np.searchsorted(s, [100.0, 120.0])
        imgs[name] = (s[i0:i1], run.scans[i0:i1, 5].astype(np.float32))
    below = radar.times_ns > 5.0  # the scale of the subsurface, not of the direct wave
    vmax = float(
        np.percentile(np.abs(np.concatenate([v[1][:, below].ravel() for v in imgs.values()])), 99.5)
    )
    fig, axes = plt.subplots(1, len(imgs), figsize=(5 * len(imgs), 5), sharey=True)
    for ax, (name, (s, img)) in zip(axes, imgs.items(), strict=True):
        extent = (s[0], s[-1], radar.times_ns[-1], radar.times_ns[0])
        im = ax.imshow(img.T, aspect="auto", cmap="seismic", vmin=-vmax, vmax=vmax, extent=extent)
        ax.set_title(name)
        ax.set_xlabel("along-track s [m]")
    axes[0].set_ylabel("two-way time [ns]")
    fig.colorbar(im, ax=axes, label="amplitude (after range gain) [-]", shrink=0.8, extend="both")
    fig.suptitle(
        "Channel 5 at the same 20 m of road; one colour scale (clipped at the "
        "subsurface's 99.5th percentile)"
    )
    fig.savefig(out / "scans.png", dpi=110)
    plt.close(fig)


def agreement(map_run, query_run, radar) -> dict[str, np.ndarray]:
    """Per-depth map/query correlation at the true place, raw and gprHOG, and energy share."""
    m, q = frames(map_run, 20), frames(query_run, 20)
    truth = nearest_map_indices(q.s, m.s)
    ms, qs = m.scans[truth].astype(np.float32), q.scans.astype(np.float32)
    win = 8  # samples per raw window, as one HOG cell along depth
    n_win = radar.samples // win
    raw = np.empty(n_win)
    energy = np.empty(n_win)
    for w in range(n_win):
        a = ms[:, :, w * win : (w + 1) * win].reshape(len(ms), -1)
        b = qs[:, :, w * win : (w + 1) * win].reshape(len(qs), -1)
        a = a - a.mean(axis=1, keepdims=True)
        b = b - b.mean(axis=1, keepdims=True)
        num = (a * b).sum(axis=1)
        raw[w] = np.mean(num / np.sqrt((a * a).sum(axis=1) * (b * b).sum(axis=1) + 1e-12))
        energy[w] = (a * a).sum()
    hog = get_descriptor("gprHOG")
    hm = hog.extract(ms).reshape(len(ms), 3, 45, 36)
    hq = hog.extract(qs).reshape(len(qs), 3, 45, 36)
    hm = hm - hm.mean(axis=(1, 3), keepdims=True)
    hq = hq - hq.mean(axis=(1, 3), keepdims=True)
    num = (hm * hq).sum(axis=(1, 3))
    den = np.sqrt((hm * hm).sum(axis=(1, 3)) * (hq * hq).sum(axis=(1, 3))) + 1e-12
    return {"raw": raw, "hog": (num / den).mean(axis=0), "energy": energy / energy.sum()}


def plot_agreement(radar, map_run, queries: dict, out: Path) -> None:
    fig, (ax, ax_e) = plt.subplots(
        1, 2, figsize=(12, 5.5), sharey=True, gridspec_kw={"width_ratios": [3, 1]}
    )
    t_raw = radar.times_ns[4::8][: radar.samples // 8]
    t_hog = radar.times_ns[0] + (np.arange(45) + 1.0) * 8 * radar.dt_ns  # block centres
    energy = None
    for (name, run), colour in zip(queries.items(), ("tab:blue", "tab:red"), strict=True):
        a = agreement(map_run, run, radar)
        ax.plot(a["raw"], t_raw, color=colour, label=f"raw, {name}")
        ax.plot(a["hog"], t_hog, color=colour, ls="--", label=f"gprHOG blocks, {name}")
        energy = a["energy"]
    ax.axvline(0.0, color="0.5", lw=0.8)
    ax.invert_yaxis()
    ax.set_xlabel("map-query correlation at the true place [-]")
    ax.set_ylabel("two-way time [ns]")
    ax.legend(fontsize=8)
    ax.set_title("What each descriptor keeps, depth by depth (snowy query vs sunny map)")
    ax_e.barh(t_raw, energy, height=8 * radar.dt_ns, color="0.6")
    ax_e.set_xscale("log")
    ax_e.set_xlabel("share of the map scan's energy [-], log\n(raw NCC's weight per depth)")
    fig.tight_layout()
    fig.savefig(out / "agreement_by_depth.png", dpi=110)
    plt.close(fig)


def recall(map_run, query_run) -> dict[str, float]:
    m, q = frames(map_run, 20), frames(query_run, 20)
    out = {}
    for name in FIELD_R1:
        d = get_descriptor(name)
        sim = ncc_matrix(d.extract(q.scans), d.extract(m.scans))
        top = np.argmax(sim, axis=1)[:, None]
        out[name] = float(paper_recall_at_k(top, q.s, m.s, ks=(1,))[0])
    out["chance"] = min(1.0, 11.0 / len(m.s))
    return out


def plot_recall(map_run, query, length: float, out: Path) -> None:
    snowy = get_weather("snowy")
    slush = {"slush_mm": 3.0, "slush_conductivity": 2.0}
    cases = {
        "sunny query": query("sunny"),
        "snowy, new\nmechanisms off": query("snowy", **NEW),
        "+ salted slush\n3 mm, 2 S/m": query("snowy", **{**NEW, **slush}),
        "+ spray ringing\n(the preset)": query("snowy"),
        "+ both": query("snowy", **slush),
    }
    figs = {k: recall(map_run, v) for k, v in cases.items()}
    x = np.arange(len(cases))
    fig, ax = plt.subplots(figsize=(11, 5))
    for i, (name, colour) in enumerate(
        zip(FIELD_R1, ("0.3", "tab:green", "tab:purple"), strict=True)
    ):
        ax.bar(x + (i - 1) * 0.27, [f[name] for f in figs.values()], 0.27, color=colour, label=name)
        for j, cond in ((0, "sunny"), (3, "snowy")):
            ax.plot(
                [j + (i - 1) * 0.27 - 0.12, j + (i - 1) * 0.27 + 0.12],
                [FIELD_R1[name][cond]] * 2,
                color="k",
                lw=2,
            )
    ax.axhline(figs["sunny query"]["chance"], color="0.5", ls=":", label="chance (+-5 frames)")
    ax.plot([], [], color="k", lw=2, label="field, Table II")
    ax.set_xticks(x, list(cases))
    ax.set_ylabel("single-scan Recall@1 (paper protocol)")
    ax.set_ylim(0, 1)
    ax.legend(fontsize=8)
    ax.set_title(
        f"One world (not a tuning seed), {length:.0f} m road; the snowy preset has "
        f"spray ringing {snowy.spray_ringing} and no slush"
    )
    fig.tight_layout()
    fig.savefig(out / "recall_by_mechanism.png", dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", default="out/gradient_not_weatherproof")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--length", type=float, default=400.0, help="road length [m]")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _, radar, map_run, query = drives(args.seed, args.length)
    queries = {"snowy, no spray": query("snowy", spray_ringing=0.0), "snowy": query("snowy")}
    plot_scans(radar, map_run, queries, out)
    plot_agreement(radar, map_run, queries, out)
    plot_recall(map_run, query, args.length, out)
    print(f"figures in {out}/")


if __name__ == "__main__":
    main()
