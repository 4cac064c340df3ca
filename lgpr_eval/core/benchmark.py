"""The paper's comparison on simulated runs, as independent (seed, protocol, challenge) pairs.

For each world seed a sunny map run is driven (lane 1, steady speed) and the
standard queries (:func:`lgpr_sim.driving.recording.standard_plans`): sunny at
0.65x and 1.35x speed, rainy, snowy, the neighbouring lane and a lane change.
Every method of :func:`lgpr_eval.core.methods.method_table` localizes every query
under every frame protocol (:mod:`lgpr_eval.core.protocols`).

How it runs: the runs are simulated first (:class:`lgpr_eval.core.runcache.RunCache`,
on disk so that other processes read them). Then every (seed, protocol,
challenge) pair, and every seed's kidnapped-robot table, is one task
(:class:`PairTask`, :func:`evaluate_pair`): it cuts the frames, computes each
descriptor's similarity matrix once for all methods
(:class:`lgpr_eval.core.methods.SimilarityCache`), and draws its particle
filters from its own generator (``run_generator(10_000 + seed)`` per pair,
``20_000 + seed`` for the kidnapped table), so a pair's numbers do not depend on
where or in which order it runs: in this process, in a process pool, or as Ray
tasks with retries (:func:`lgpr_eval.core.tasks.run_tasks`). The results are put
together in table order (:func:`run_benchmark`).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lgpr_common import ConfigError, FromDictMixin, check_int, check_positive, config_to_dict
from lgpr_eval.core.methods import (
    K_MAX,
    Candidates,
    SimilarityCache,
    default_descriptors,
    method_table,
    sequence,
)
from lgpr_eval.core.protocols import CHALLENGES, PROTOCOLS, Frames, cut_frames
from lgpr_eval.core.runcache import RunCache, RunSpec
from lgpr_eval.core.seeds import run_generator


@dataclass(frozen=True)
class BenchmarkConfig(FromDictMixin):
    """What the benchmark runs.

    Attributes
    ----------
    map_length_m : float
        Length of the straight road and so of the map [m] (>= 3 km by default,
        so chance Recall@1 is small).
    lanes : int
        Lanes of the road (>= 2 for the lane challenges).
    map_speed : float
        Map speed [m/s]; the sunny queries drive at 0.65x and 1.35x of it.
    world_seeds : tuple[int, ...]
        One world per seed; tables give the mean and range over them.
    descriptors : tuple[str, ...]
        Registered descriptors, single-scan and sequence-matched (default: those of
        ``raw``, ``gprHOG``, ``HOVPS``, ``mws`` that are registered).
    dl : int
        Sequence length of Table A's sequence rows [frames].
    lengths : tuple[int, ...]
        Sequence lengths of Table B [frames].
    protocols : tuple[str, ...]
        ``"paper"`` and/or ``"distance"``.
    tolerance_m : float
        Metric tolerance reported beside the frame tolerance [m].
    kidnap_frame_step : int
        Scans per frame of the kidnapped-robot runs (the localizers' default).
    methods : tuple[str, ...]
        Table A rows to run (empty: all of :func:`lgpr_eval.core.methods.method_table`).
    kidnap_frames : int
        Query frames of the kidnapped-robot runs (the start of the query; the
        map is whole), which keeps the streaming localizers' time bounded.
    """

    map_length_m: float = 3000.0
    lanes: int = 3
    map_speed: float = 20.0
    world_seeds: tuple[int, ...] = (0, 1, 2)
    descriptors: tuple[str, ...] = field(default_factory=lambda: default_descriptors())
    dl: int = 10
    lengths: tuple[int, ...] = (5, 10, 15, 25)
    protocols: tuple[str, ...] = ("paper", "distance")
    tolerance_m: float = 1.0
    kidnap_frame_step: int = 5
    methods: tuple[str, ...] = ()
    kidnap_frames: int = 1200

    def __post_init__(self) -> None:
        check_positive("map_length_m [m]", self.map_length_m)
        check_int("lanes", self.lanes, lo=2)
        check_positive("map_speed [m/s]", self.map_speed)
        check_positive("tolerance_m [m]", self.tolerance_m)
        check_int("dl", self.dl, lo=1)
        check_int("kidnap_frame_step", self.kidnap_frame_step, lo=1)
        if not self.world_seeds:
            raise ConfigError("world_seeds must name at least one seed")
        for p in self.protocols:
            PROTOCOLS.get(p)  # an unknown name: UnknownNameError with a suggestion

    @classmethod
    def quick(cls) -> BenchmarkConfig:
        """A reduced but complete benchmark: short map, two seeds, every method."""
        return cls(map_length_m=300.0, world_seeds=(0, 1))


def world_config(config: BenchmarkConfig) -> Any:
    """The straight road of the benchmark."""
    from lgpr_sim.route import straight_route
    from lgpr_sim.world import WorldConfig

    return WorldConfig(route=straight_route(config.map_length_m), lanes=config.lanes)


def run_specs(config: BenchmarkConfig, world_seed: int) -> dict[str, RunSpec]:
    """Map and challenge runs of one world; every run has its own run seed."""
    from lgpr_sim.driving.recording import SUITE_WEATHER, standard_plans
    from lgpr_sim.weather import get_weather

    wc = world_config(config)
    plans = standard_plans(wc, config.map_speed)
    names = ("map", *CHALLENGES)
    return {
        name: RunSpec(
            world=wc,
            world_seed=world_seed,
            weather=get_weather(SUITE_WEATHER.get(name, "sunny")),
            plan=plans[name],
            run_seed=1000 * world_seed + i,
        )
        for i, name in enumerate(names)
    }


def score(cands: Candidates, m: Frames, q: Frames, tol_frames: int, tol_m: float) -> dict:
    """Recall@1..15 in frames and in metres, and median along/across errors [m]."""
    from localizers.metrics import nearest_map_indices

    truth = nearest_map_indices(q.s, m.s)
    hit_f = np.abs(cands.indices - truth[:, None]) <= tol_frames
    hit_m = np.abs(m.s[cands.indices] - q.s[:, None]) <= tol_m
    rec_f = (np.cumsum(hit_f, axis=1) > 0).mean(axis=0)
    rec_m = (np.cumsum(hit_m, axis=1) > 0).mean(axis=0)
    along = cands.position - q.s
    map_u = np.interp(q.s, m.s, m.u)
    true_lat = q.u - map_u
    est_lat = np.zeros_like(true_lat) if cands.lateral is None else cands.lateral
    across = est_lat - true_lat
    return {
        "recall_frames": [float(x) for x in rec_f],
        "recall_metric": [float(x) for x in rec_m],
        "along_median_abs_m": float(np.median(np.abs(along))),
        "along_p95_abs_m": float(np.percentile(np.abs(along), 95)),
        "across_median_abs_m": float(np.median(np.abs(across))),
        "estimates_lateral": cands.lateral is not None,
    }


def _chance(m: Frames, tol_frames: int, tol_m: float) -> dict:
    """Recall@1..15 of random candidates (:func:`localizers.metrics.chance_recall`).

    ``frames``/``metric``: K distinct random map frames (the level for spread-out
    candidates); ``*_contiguous``: one random place and its K-1 neighbours (the
    fairer floor for plain top-K, whose candidates are mostly adjacent frames).
    The metric tolerance is taken as the nearest whole number of map frames.
    """
    from localizers.metrics import chance_recall

    n = len(m.s)
    ks = range(1, min(K_MAX, n) + 1)
    tol_mf = round(tol_m / m.spacing_m)
    out = {}
    for name, tol in (("frames", tol_frames), ("metric", tol_mf)):
        out[name] = [chance_recall(n, k, tol) for k in ks]
        out[f"{name}_contiguous"] = [chance_recall(n, k, tol, contiguous=True) for k in ks]
    return out


def seed_key(config: BenchmarkConfig, seed: int) -> str:
    """Hash of what one seed's results depend on: the config less the seed list, and the code.

    The package version stands for the code, so results of another release are
    never reused.
    """
    import hashlib
    import importlib.metadata

    from lgpr_sim.atomic_io import canonical_json

    try:
        version = importlib.metadata.version("lgpr-sim")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - source tree
        version = "unknown"
    spec = {**config_to_dict(config), "world_seeds": None, "seed": seed, "version": version}
    return hashlib.sha256(canonical_json(spec)).hexdigest()[:16]


def _load_seed(path: Path) -> dict[str, Any] | None:
    """One finished seed's results, or None where the file is missing or unreadable."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or not {"per_seed", "runs"} <= set(data):
        return None
    return data


@dataclass(frozen=True)
class PairTask:
    """One independent piece of the benchmark.

    Attributes
    ----------
    config : BenchmarkConfig
        The benchmark.
    seed : int
        The world seed.
    protocol : str
        A registered protocol, or ``"kidnapped"`` for the seed's kidnapped-robot table.
    challenge : str
        The query run (:data:`lgpr_eval.core.protocols.CHALLENGES`; ``"sunny_slow"``
        for the kidnapped table).
    cache : str, optional
        The run cache folder (None: the runs of this process's cache, or simulated).
    """

    config: BenchmarkConfig
    seed: int
    protocol: str
    challenge: str
    cache: str | None = None


# Per process: the driver's cache (by folder) and the latest map descriptors, so the
# pairs of one (seed, protocol) that run in one process extract the map once.
_CACHES: dict[str | None, RunCache] = {}
_MAP_DESCRIPTORS: dict[tuple, dict] = {}


def _runs(task: PairTask, names: tuple[str, ...]) -> dict[str, Any]:
    cache = _CACHES.get(task.cache)
    if cache is None:
        cache = _CACHES[task.cache] = RunCache(task.cache, keep_in_memory=False, workers=1)
    specs = run_specs(task.config, task.seed)
    return {name: cache.run(specs[name]) for name in names}


def evaluate_pair(task: PairTask) -> dict[str, Any]:
    """The results of one pair (deterministic; see the module docstring), computed with
    one OpenBLAS thread (:mod:`lgpr_common.blas`: a product's last bits depend on the
    thread count, and two workers with two threads each oversubscribe two cores).

    Returns
    -------
    dict
        For a protocol: ``{"query_frames", "methods", "table_b"}`` of the challenge,
        plus ``"_map"`` (the protocol's map figures and chance levels). For
        ``"kidnapped"``: :func:`kidnapped`'s table.
    """
    from lgpr_common.blas import blas_threads

    with blas_threads(1):  # the same bits wherever the pair runs, and no oversubscription
        return _evaluate_pair(task)


def _evaluate_pair(task: PairTask) -> dict[str, Any]:
    config = task.config
    if task.protocol == "kidnapped":
        return kidnapped(config, _runs(task, ("map", "sunny_slow")), task.seed)
    runs = _runs(task, ("map", task.challenge))
    protocol = PROTOCOLS[task.protocol]
    m = cut_frames(runs["map"], protocol.frame_indices(runs["map"]))
    q = cut_frames(runs[task.challenge], protocol.frame_indices(runs[task.challenge]))
    tol_f = protocol.tolerance_frames
    key = (runs["map"].meta.get("spec_key"), task.seed, task.protocol)
    if key not in _MAP_DESCRIPTORS:
        _MAP_DESCRIPTORS.clear()  # one map at a time per process
        _MAP_DESCRIPTORS[key] = {}
    sims = SimilarityCache(m, q, _MAP_DESCRIPTORS[key])
    rng = run_generator(10_000 + task.seed)
    row: dict[str, Any] = {"query_frames": len(q.s), "methods": {}, "table_b": {}}
    for label, fn in _methods(config).items():
        t0 = time.perf_counter()
        res = score(fn(sims, rng), m, q, tol_f, config.tolerance_m)
        res["seconds"] = time.perf_counter() - t0
        row["methods"][label] = res
    for length in config.lengths:
        for rr in (False, True):
            c = sequence(sims, "raw", length, rerank=rr)
            row["table_b"][f"L={length}{' + rerank' if rr else ''}"] = score(
                c, m, q, tol_f, config.tolerance_m
            )
    row["_map"] = {
        "protocol": protocol.describe(),
        "map_frames": len(m.s),
        "map_frame_spacing_m": m.spacing_m,
        "tolerance_frames_m": tol_f * m.spacing_m,
        "tolerance_m": config.tolerance_m,
        "chance": _chance(m, tol_f, config.tolerance_m),
    }
    return row


def _methods(config: BenchmarkConfig) -> dict[str, Any]:
    """Table A's methods of ``config``, in row order (``config.methods`` picks some)."""
    methods = method_table(config.descriptors, config.dl)
    if config.methods:
        unknown = sorted(set(config.methods) - set(methods))
        if unknown:
            raise ConfigError(f"unknown methods {unknown}; expected some of {list(methods)}")
        methods = {k: v for k, v in methods.items() if k in config.methods}
    return methods


def benchmark_tasks(config: BenchmarkConfig, seed: int, cache: str | None) -> list[PairTask]:
    """The pairs of one seed in table order, then its kidnapped table."""
    pairs = [PairTask(config, seed, p, ch, cache) for p in config.protocols for ch in CHALLENGES]
    return [*pairs, PairTask(config, seed, "kidnapped", "sunny_slow", cache)]


def _assemble(config: BenchmarkConfig, tasks: list[PairTask], results: list) -> dict[str, Any]:
    """One seed's results in the order the tables read them."""
    per_seed: dict[str, Any] = {}
    for task, res in zip(tasks, results, strict=True):
        if task.protocol == "kidnapped":
            per_seed["kidnapped"] = res
            continue
        res = dict(res)
        head = res.pop("_map")
        entry = per_seed.setdefault(task.protocol, {**head, "challenges": {}})
        entry["challenges"][task.challenge] = res
    return per_seed


def _work(config: BenchmarkConfig, task: PairTask, frames: dict) -> float:
    """Relative cost of a task for the progress bar: map frames x query frames."""
    if task.protocol == "kidnapped":
        n_map = frames["map", "kidnapped"]
        return 4.0 * n_map * min(config.kidnap_frames, frames["sunny_slow", "kidnapped"])
    return float(frames["map", task.protocol]) * frames[task.challenge, task.protocol]


def run_benchmark(
    config: BenchmarkConfig,
    cache: RunCache,
    *,
    progress: bool = True,
    seed_store: str | Path | None = None,
    on_seed: Any = None,
    workers: int | None = None,
    ray: bool = False,
    max_retries: int = 3,
    evaluate: Callable[[PairTask], Any] = evaluate_pair,
) -> dict[str, Any]:
    """Every method on every challenge, protocol and world seed (JSON-ready).

    Parameters
    ----------
    cache : RunCache
        Where the runs come from. The pairs of a cache with a folder run in
        ``workers`` processes (they read the runs from the folder); those of a
        memory-only cache run in this process unless ``workers`` is given.
    seed_store : path, optional
        Folder where each finished seed's results are written at once
        (``seed_<n>_<key>.json``, atomically). A seed whose file is there, for the
        same config and package version (:func:`seed_key`), is read instead of
        run again, so an interrupted benchmark resumes; an unreadable file is
        run again.
    on_seed : callable, optional
        Called with the results so far after every seed (to write partial tables).
    workers : int, optional
        Local processes for the pairs (default: the cores where the cache has a
        folder, else 1).
    ray : bool
        Run the pairs as Ray tasks (retried ``max_retries`` times when a worker
        dies); the results are the local run's.
    evaluate : callable
        The pair function (tests wrap :func:`evaluate_pair`).
    """
    from lgpr_common.progress import progress_bar
    from lgpr_eval.core.tasks import run_tasks
    from lgpr_sim.atomic_io import write_atomic

    _methods(config)  # unknown method names fail before anything is simulated
    folder = None if cache.folder is None else str(cache.folder)
    if workers is None and folder is None:
        workers = 1
    _CACHES[folder] = cache
    out: dict[str, Any] = {"config": config_to_dict(config), "seeds": {}, "runs": {}}
    store = Path(seed_store) if seed_store is not None else None
    per_seed: dict[int, Any] = {}
    todo: list[PairTask] = []
    frames: dict[int, dict] = {}
    seed_runs: dict[int, dict] = {}
    n_runs = len(config.world_seeds) * (1 + len(CHALLENGES))
    sim_bar = progress_bar(
        progress=progress, default="benchmark: simulating", overall=True, total=n_runs, unit="run"
    )
    for seed in config.world_seeds:
        saved_path = store / f"seed_{seed}_{seed_key(config, seed)}.json" if store else None
        saved = _load_seed(saved_path) if saved_path is not None else None
        if saved is not None:
            per_seed[seed] = saved
            sim_bar.update(1 + len(CHALLENGES))
            continue
        seed_runs[seed], frames[seed] = {}, {}
        for name, spec in run_specs(config, seed).items():
            sim_bar.set_description(f"seed {seed}: simulating {name}", refresh=False)
            run = cache.run(spec, progress=progress)
            seed_runs[seed][f"{seed}/{name}"] = {**spec.describe(), "scans": run.n_scans}
            for p in config.protocols:
                frames[seed][name, p] = len(PROTOCOLS[p].frame_indices(run))
            frames[seed][name, "kidnapped"] = len(range(0, run.n_scans, config.kidnap_frame_step))
            sim_bar.update()
        todo += benchmark_tasks(config, seed, folder)
    sim_bar.close()
    work = [_work(config, t, frames[t.seed]) for t in todo]
    bar = progress_bar(
        progress=progress,
        default=f"benchmark ({'ray' if ray else 'local'})",
        overall=True,
        total=sum(work) / 1e6,
        unit="Mframe-pairs",
        bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} {unit} [{elapsed}<{remaining}]{postfix}",
    )
    results: list[Any] = [None] * len(todo)
    left = {seed: len(benchmark_tasks(config, seed, folder)) for seed in frames}
    finished: list[int] = []

    def done(i: int, res: Any) -> None:
        task = todo[i]
        results[i] = res
        bar.update(work[i] / 1e6)  # unrounded: the bar ends exactly at its total
        left[task.seed] -= 1
        done_seeds = len(finished) + (left[task.seed] == 0)
        bar.set_postfix_str(f"{done_seeds}/{len(frames)} seeds", refresh=False)
        if left[task.seed]:
            return
        tasks = [t for t in todo if t.seed == task.seed]
        mine = [results[j] for j, t in enumerate(todo) if t.seed == task.seed]
        record = {"per_seed": _assemble(config, tasks, mine), "runs": seed_runs[task.seed]}
        per_seed[task.seed] = record
        finished.append(task.seed)
        if store is not None:
            path = store / f"seed_{task.seed}_{seed_key(config, task.seed)}.json"
            path.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(path, json.dumps(record, default=float, sort_keys=True).encode())
        if on_seed is not None:
            on_seed(_in_order(out, config, per_seed))

    for seed in config.world_seeds:  # seeds read back from the store count as done
        if seed in per_seed and on_seed is not None:
            on_seed(_in_order(out, config, per_seed))
    # Seed by seed (so finished seeds are stored early), the heaviest protocol first (so
    # the small pairs fill the end); one (seed, protocol) at a time shares its map.
    group = {(t.seed, t.protocol): 0.0 for t in todo}
    for t, w in zip(todo, work, strict=True):
        group[t.seed, t.protocol] += w
    seeds = list(config.world_seeds)
    order = sorted(
        range(len(todo)),
        key=lambda i: (seeds.index(todo[i].seed), -group[todo[i].seed, todo[i].protocol]),
    )
    try:
        run_tasks(
            [todo[i] for i in order],
            evaluate,
            lambda j, res: done(order[j], res),
            ray=ray,
            workers=workers,
            max_retries=max_retries,
        )
    finally:
        bar.close()
        _CACHES.pop(folder, None)
        _MAP_DESCRIPTORS.clear()
    return _in_order(out, config, per_seed)


def without_timings(data: Any) -> Any:
    """``data`` less its wall-clock fields: each method's ``seconds`` and the total ``wall_s``.

    What is left is deterministic for a config and its seeds, wherever the pairs
    ran (the kidnapped table's ``seconds`` is a recovery time in scan periods and
    stays).
    """
    if isinstance(data, dict):
        drop = {"wall_s", "seconds"} if "recall_frames" in data else {"wall_s"}
        return {k: without_timings(v) for k, v in data.items() if k not in drop}
    if isinstance(data, list):
        return [without_timings(v) for v in data]
    return data


def _in_order(out: dict[str, Any], config: BenchmarkConfig, per_seed: dict) -> dict[str, Any]:
    """``out`` with the finished seeds' results and runs, in the config's seed order."""
    res = {**out, "seeds": {}, "runs": {}}
    for seed in config.world_seeds:
        if seed in per_seed:
            res["seeds"][str(seed)] = per_seed[seed]["per_seed"]
            res["runs"].update(per_seed[seed]["runs"])
    return res


def kidnapped(
    config: BenchmarkConfig, runs: dict, seed: int, *, progress: bool = False
) -> dict[str, Any]:
    """Time and distance to recover after a kidnapping, per localizer (sunny_slow query)."""
    from lgpr_eval.core.evaluation import run_comparison
    from localizers.particle_filter.filter import ParticleFilterConfig
    from localizers.registry import LocalizerSettings, available_localizers, build_localizer

    step = config.kidnap_frame_step
    m = cut_frames(runs["map"], np.arange(0, runs["map"].n_scans, step))
    q_idx = np.arange(0, runs["sunny_slow"].n_scans, step)[: config.kidnap_frames]
    q = cut_frames(runs["sunny_slow"], q_idx)
    rng = run_generator(20_000 + seed)
    build = {
        "sequence": ("sequence", LocalizerSettings(descriptor="raw")),
        "SeqSLAM": ("seqslam", LocalizerSettings()),
        "PF 1D": ("particle_filter", LocalizerSettings(descriptor="raw")),
        "PF 2D": (
            "particle_filter",
            LocalizerSettings(
                descriptor="raw", configs={"particle_filter": ParticleFilterConfig(mode="2d")}
            ),
        ),
    }
    locs = {
        k: build_localizer(n, m.scans, m.s, rng=rng, settings=st) for k, (n, st) in build.items()
    }
    # Every other registered localizer (the hybrid, a user's) under its own name, raw
    # descriptor, defaults, each with a generator of its own: spawning leaves ``rng``'s
    # stream as it was, so the rows above do not depend on which others are registered.
    for name in available_localizers():
        if name not in {n for n, _ in build.values()}:
            (own,) = rng.spawn(1)
            settings = LocalizerSettings(descriptor="raw")
            locs[name] = build_localizer(name, m.scans, m.s, rng=own, settings=settings)
    ka, kt = len(q.s) // 2, len(q.s) // 8
    res = run_comparison(
        m.scans,
        m.s,
        q.scans,
        q.odometry,
        q.s,
        scan_period_s=q.period_s,
        rng=rng,
        tolerance_m=2.0,
        kidnap_at=ka,
        kidnap_to=kt,
        query_true_lateral=q.u,
        map_lateral=m.u,
        localizers=locs,
        progress=progress,
        scans_per_frame=step,
    )
    table = {}
    for name, lr in res.runs.items():
        mt = lr.metrics
        table[name] = {
            "recovered": mt.recovery_frames is not None,
            "frames": mt.recovery_frames,
            "scans": mt.recovery_scans,
            "seconds": mt.recovery_s,
            "metres": mt.recovery_m,
        }
    return {
        "query": "sunny_slow",
        "frame_step_scans": step,
        "tolerance_m": 2.0,
        "kidnap_at_frame": ka,
        "query_frames": len(q.s),
        "jump_m": float(q.s[kt] - q.s[ka]),
        "localizers": table,
    }
