"""``lgpr-sim localize``: localize one run against a map run, score it where truth exists.

Either run may be a simulator run folder (``manifest.json``) or a GROUNDED
folder (``run.npy`` + ``positions.npy``, imported by
:func:`lgpr_sim.grounded.import_grounded`). The localizer sees every
``frame_step``-th scan with the odometry summed in between; a run without
odometry (GROUNDED) gets the distance along its own recorded track instead,
which is noise-free, and the summary says so.

Truth: the query's array centre projected onto the map's track (nearest map
scan in the plane, then along that scan's heading), so the along-track error is
in the map's own coordinates whichever way both runs were made. Both runs of
one simulated world share route coordinates and use them directly.

Default frame step: 5 scans (4 cm at 1 m/s ... 0.8 m at 20 m/s). The particle
filter fed every 126 Hz scan of a run scored Recall@1 0.03 in 53 s, fed every
5th scan 0.37 in 0.9 s (issue 12): its motion noise is per update, so
updating on every scan diffuses the particles faster than the scans pull
them together.

Examples
--------
The same in Python::

    from lgpr_eval.commands.localize import load_any_run, localize_run
    result = localize_run(load_any_run("query"), load_any_run("map"), localizer="sequence")
    print(result.summary["recall_at_1"])
    result.write("out/localize")
"""

from __future__ import annotations

import argparse
import csv
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lgpr_common import ConfigError, RunNotFoundError, check_int, check_positive
from lgpr_eval.core.evaluation import LocalizerRun, run_localizer
from lgpr_eval.core.protocols import Frames, cut_frames
from lgpr_sim.run import Run
from localizers.registry import available_localizers

DEFAULT_FRAME_STEP = 5


def load_any_run(path: str | Path) -> Run:
    """A simulator run folder or a GROUNDED folder (``run.npy``, ``positions.npy``)."""
    from lgpr_sim.grounded import RUN_FILE, import_grounded
    from lgpr_sim.run import MANIFEST

    folder = Path(path)
    if (folder / MANIFEST).is_file():
        return Run.load(folder)
    if (folder / RUN_FILE).is_file():
        return import_grounded(folder)
    raise RunNotFoundError(
        f"{folder} is neither a run folder ({MANIFEST}) nor a GROUNDED folder ({RUN_FILE})"
    )


def _shared_route(query: Run, map_run: Run) -> bool:
    qw, mw = query.meta.get("world"), map_run.meta.get("world")
    return isinstance(qw, dict) and qw == mw


def truth_on_map(query: Frames, q_xy: NDArray, map_run: Run, map_s: NDArray) -> tuple:
    """True along-track position on the map's track and lateral offset from it [m].

    ``q_xy`` ``(n, 2)`` are the query frames' array centres; ``map_s`` the map's
    along-track position of every scan.
    """
    from scipy.spatial import cKDTree

    m_xy = np.asarray(map_run.channel_xy, np.float64).mean(axis=1)
    yaw = np.asarray(map_run.vehicle_pose, np.float64)[:, 2]
    _, j = cKDTree(m_xy).query(q_xy)
    d = q_xy - m_xy[j]
    along = d[:, 0] * np.cos(yaw[j]) + d[:, 1] * np.sin(yaw[j])
    left = -d[:, 0] * np.sin(yaw[j]) + d[:, 1] * np.cos(yaw[j])
    return map_s[j] + along, left


@dataclass(frozen=True)
class LocalizeResult:
    """What ``localize`` writes: the frames, the core's record and a JSON-ready ``summary``.

    The per-frame estimates, truth and latencies are those of ``run``
    (:class:`lgpr_eval.core.evaluation.LocalizerRun`); ``true_u`` is the true
    lateral offset from the map's track [m].
    """

    frames: Frames
    run: LocalizerRun
    true_u: NDArray[np.float64]
    summary: dict[str, Any]

    @property
    def position(self) -> NDArray[np.float64]:
        """Estimated along-track position per frame [m]."""
        return self.run.positions

    @property
    def lateral(self) -> NDArray[np.float64] | None:
        """Estimated lateral offset per frame [m] (None for a 1D localizer)."""
        return self.run.laterals

    @property
    def true_s(self) -> NDArray[np.float64]:
        """True along-track position per frame on the map's track [m]."""
        assert self.run.true_positions is not None
        return self.run.true_positions

    @property
    def latency_ms(self) -> NDArray[np.float64]:
        """Wall time of every update [ms]."""
        return self.run.latency_ms

    def write(self, out: str | Path) -> dict[str, Path]:
        """``estimates.csv``, ``summary.json``, ``summary.md`` and ``error_along_run.png``."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        f = self.frames
        err = self.position - self.true_s
        paths = {"estimates": out / "estimates.csv"}
        with paths["estimates"].open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(
                [
                    "frame",
                    "scan",
                    "t_s",
                    "estimate_s_m",
                    "estimate_u_m",
                    "true_s_m",
                    "true_u_m",
                    "along_error_m",
                    "latency_ms",
                ]
            )
            lat = self.lateral if self.lateral is not None else np.full(len(err), np.nan)
            for i in range(len(err)):
                w.writerow(
                    [
                        i,
                        int(f.index[i]),
                        f"{f.t[i]:.4f}",
                        f"{self.position[i]:.3f}",
                        f"{lat[i]:.3f}",
                        f"{self.true_s[i]:.3f}",
                        f"{self.true_u[i]:.3f}",
                        f"{err[i]:.3f}",
                        f"{self.latency_ms[i]:.3f}",
                    ]
                )
        paths["summary"] = out / "summary.json"
        paths["summary"].write_text(json.dumps(self.summary, indent=1, sort_keys=True))
        paths["table"] = out / "summary.md"
        paths["table"].write_text(summary_markdown(self.summary))
        paths["figure"] = plot_error_along_run(self, out / "error_along_run.png")
        return paths


def summary_markdown(s: dict[str, Any]) -> str:
    """The summary as a two-column Markdown table."""
    rows = [
        ("localizer", s["localizer"]),
        ("descriptor", s["descriptor"]),
        ("frame step [scans]", s["frame_step"]),
        ("frames", s["frames"]),
        ("frame spacing [m]", f"{s['frame_spacing_m']:.2f}"),
        (f"Recall@1 within {s['tolerance_m']} m", f"{s['recall_at_1']:.3f}"),
        ("chance Recall@1", f"{s['chance_recall_at_1']:.4f}"),
        ("median abs along-track error [m]", f"{s['median_abs_error_m']:.2f}"),
        ("p95 abs along-track error [m]", f"{s['p95_abs_error_m']:.2f}"),
        ("median abs lateral error [m]", _fmt(s["median_abs_lateral_error_m"])),
        (
            "first fix [frames / scans / s / m]",
            " / ".join(_fmt(s["first_fix"].get(k)) for k in ("frames", "scans", "s", "m")),
        ),
        ("latency per frame, median [ms]", f"{s['latency_median_ms']:.2f}"),
        ("odometry", s["odometry"]),
        ("truth", s["truth"]),
    ]
    lines = ["| figure | value |", "|---|---|", *(f"| {a} | {b} |" for a, b in rows)]
    return "\n".join(lines) + "\n"


def _fmt(v: Any) -> str:
    return "-" if v is None else f"{v:.2f}" if isinstance(v, float) else str(v)


def localize_run(
    query: Run,
    map_run: Run,
    *,
    localizer: str = "sequence",
    descriptor: str = "raw",
    frame_step: int = DEFAULT_FRAME_STEP,
    pf_mode: str = "1d",
    tolerance_m: float = 2.0,
    seed: int = 0,
    progress: bool = False,
) -> LocalizeResult:
    """Localize ``query`` against ``map_run`` (see the module docstring)."""
    from localizers.metrics import chance_recall, first_fix
    from localizers.particle_filter.filter import ParticleFilterConfig
    from localizers.registry import LocalizerSettings, build_localizer

    check_int("frame_step [scans]", frame_step, lo=1)
    check_positive("tolerance_m [m]", tolerance_m)
    if query.scans.shape[1:] != map_run.scans.shape[1:]:
        raise ConfigError(
            f"query scans are {query.scans.shape[1:]} (channels, samples) but the map's are "
            f"{map_run.scans.shape[1:]}"
        )
    m = cut_frames(map_run, np.arange(0, map_run.n_scans, frame_step))
    q = cut_frames(query, np.arange(0, query.n_scans, frame_step))
    if _shared_route(query, map_run):
        true_s, true_u = q.s, q.u - np.interp(q.s, m.s, m.u)
        truth = "route coordinates shared by both runs (same world)"
    else:
        q_xy = np.asarray(query.channel_xy, np.float64)[q.index].mean(axis=1)
        true_s, true_u = truth_on_map(q, q_xy, map_run, map_run.array_su[:, 0])
        truth = "query positions projected onto the map's track"
    settings = LocalizerSettings(
        descriptor=descriptor,
        configs={"particle_filter": ParticleFilterConfig(mode=pf_mode, descriptor=descriptor)},
    )
    loc = build_localizer(
        localizer, m.scans, m.s, rng=np.random.default_rng(seed), settings=settings
    )
    run = run_localizer(
        loc,
        q.scans,
        q.odometry,
        true_s,
        name=localizer,
        tolerance_m=tolerance_m,
        scan_period_s=q.period_s,
        true_lateral=true_u,
        scans_per_frame=frame_step,
        progress=f"localize ({localizer})" if progress else False,
        unit="frame",
    )
    n, lateral, lat_ms, err = len(q.s), run.laterals, run.latency_ms, run.errors_m
    fix = first_fix(err, tolerance_m, 0, 3)
    spacing = m.spacing_m
    summary = {
        "localizer": localizer if localizer != "particle_filter" else f"particle_filter {pf_mode}",
        "descriptor": descriptor,
        "frame_step": frame_step,
        "frames": n,
        "map_frames": len(m.s),
        "frame_spacing_m": q.spacing_m,
        "tolerance_m": tolerance_m,
        "recall_at_1": float(np.mean(err <= tolerance_m)),
        "chance_recall_at_1": chance_recall(len(m.s), 1, round(tolerance_m / spacing)),
        "median_abs_error_m": float(np.median(err)),
        "p95_abs_error_m": float(np.percentile(err, 95)),
        "median_abs_lateral_error_m": (
            None if lateral is None else float(np.median(np.abs(lateral - true_u)))
        ),
        "first_fix": {}
        if fix is None
        else {
            "frames": fix,
            "scans": int(q.index[fix] - q.index[0]),
            "s": float(q.t[fix] - q.t[0]),
            "m": float(abs(true_s[fix] - true_s[0])),
        },
        "latency_median_ms": float(np.median(lat_ms)),
        "odometry": "wheel odometry of the run"
        if query.odometry is not None
        else "distance along the recorded track (the run has no odometry)",
        "truth": truth,
        "seed": seed,
    }
    return LocalizeResult(q, run, true_u, summary)


def plot_error_along_run(result: LocalizeResult, path: Path) -> Path:
    """Along-track error (log) and estimate vs truth against distance driven."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    s = result.summary
    fig = Figure(figsize=(9, 6), constrained_layout=True)
    FigureCanvasAgg(fig)
    ax_e, ax_p = fig.subplots(2, 1, sharex=True)
    driven = result.true_s - result.true_s[0]
    err = np.abs(result.position - result.true_s)
    ax_e.semilogy(driven, np.maximum(err, 1e-3), lw=1, label="|along-track error|")
    if result.lateral is not None:
        ax_e.semilogy(
            driven,
            np.maximum(np.abs(result.lateral - result.true_u), 1e-3),
            lw=1,
            label="|lateral error|",
        )
    ax_e.axhline(s["tolerance_m"], color="grey", ls=":", label=f"tolerance {s['tolerance_m']} m")
    ax_e.set_ylabel("error [m]")
    ax_e.legend(fontsize=8)
    ax_e.set_title(
        f"{s['localizer']} ({s['descriptor']}), every {s['frame_step']} scans: "
        f"Recall@1 {s['recall_at_1']:.2f} (chance {s['chance_recall_at_1']:.3f})"
    )
    ax_p.plot(driven, result.true_s, "k--", lw=1, label="truth")
    ax_p.plot(driven, result.position, lw=1, label="estimate")
    ax_p.set_xlabel("distance driven [m]")
    ax_p.set_ylabel("position on the map [m]")
    ax_p.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    return path


def cmd_localize(args: argparse.Namespace) -> int:
    """``lgpr-sim localize``."""
    result = localize_run(
        load_any_run(args.query),
        load_any_run(args.map),
        localizer=args.localizer,
        descriptor=args.descriptor,
        frame_step=args.frame_step,
        pf_mode=args.pf_mode,
        tolerance_m=args.tolerance,
        seed=args.seed,
        progress=True,
    )
    paths = result.write(args.out)
    print(summary_markdown(result.summary))
    print(f"wrote {', '.join(str(p) for p in paths.values())}")
    return 0


def add_localize_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``lgpr-sim localize``."""
    p.add_argument("query", help="query run folder (simulator run or GROUNDED folder)")
    p.add_argument("--map", required=True, help="map run folder (simulator run or GROUNDED)")

    p.add_argument(
        "--localizer",
        choices=available_localizers(),
        default="sequence",
        help="registered localizer to run",
    )
    p.add_argument("--descriptor", default="raw", help="registered descriptor (raw, gprHOG, ...)")
    p.add_argument(
        "--frame-step", type=int, default=DEFAULT_FRAME_STEP, help="scans per localizer frame"
    )
    p.add_argument("--pf-mode", choices=("1d", "2d"), default="1d", help="particle filter mode")
    p.add_argument("--tolerance", type=float, default=2.0, help="correct-fix tolerance [m]")
    p.add_argument("--seed", type=int, default=0, help="seed of the particle filter")
    p.add_argument("--out", required=True, help="output folder")
