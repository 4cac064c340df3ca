"""Env benchmark: headless env steps per second and milliseconds per rendered frame.

Run from the repository root: ``python benchmarks/bench_env.py``. Prints one JSON
object per figure. The default env (400 m straight road, 4 lanes, full-size
radar, no traffic, no localizer) is driven lane-keeping (``IDLE``), so the
speculative renderer serves most steps from its batches; the random-action
figures show the cost of frequent command changes, with the default
``pose_tolerance`` (scans rendered for the old commands served while within
5 mm of the true ground points) and with ``pose_tolerance=0`` (every scan at the
true pose). Each steps/s figure is the median of ``PASSES`` passes (the machine
is shared); ``scan_renders_per_1000_steps`` is the forward-model calls per 1000
steps. Map building is excluded (a warm-up reset builds and caches it).

``env_steps_per_s_with_localizer`` is the active-localization env
(``lgpr_sim/LGPRActiveLocalization-v0``: 600 m, 3 lanes, the particle filter
with 300 particles updated every step, one sweep per 0.1 s step) driven
lane-keeping; printed beside it are the machine's ``sum(range(10**6))`` time
(the issue's target, 1,000 steps/s, is for a machine where it takes 10 ms:
``scaled_to_10ms_sum_range`` is the rate times ``sum_range_ms / 10``), the CPU
model, numpy's SIMD extensions and a numpy add rate (the floor). Run it with
``OMP_NUM_THREADS=1``: the particle filter's small matrix products are several
times slower with BLAS threads on a busy machine.
"""

from __future__ import annotations

import json
import os
import statistics
import time
import warnings

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")

import gymnasium as gym
import numpy as np

import envs  # noqa: F401

ENV_ID = "lgpr_sim/LGPRLocalization-v0"
ACTIVE_ID = "lgpr_sim/LGPRActiveLocalization-v0"
PASSES = 5
warnings.filterwarnings("ignore", message=".*Box observation space m.*infinity.*")


def emit(name: str, value: float, unit: str, **context: object) -> None:
    print(json.dumps({"name": name, "value": round(value, 4), "unit": unit, **context}), flush=True)


def steps_per_s(env: gym.Env, n_steps: int, policy: str, seed: int = 0) -> tuple[float, float]:
    """Steps per second over ``n_steps`` steps (resets excluded) and renders per 1000 steps."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    renders = env.unwrapped.scan_renders
    elapsed, done = 0.0, 0
    while done < n_steps:
        action = 1 if policy == "idle" else int(rng.integers(env.action_space.n))
        t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(action)
        elapsed += time.perf_counter() - t0
        done += 1
        if term or trunc:
            env.reset(seed=seed + done)
    return done / elapsed, 1000.0 * (env.unwrapped.scan_renders - renders) / done


def median_steps_per_s(env: gym.Env, n_steps: int, policy: str) -> dict[str, object]:
    """Median steps/s over ``PASSES`` passes (seeds 0, 1, ...) with its context."""
    runs = [steps_per_s(env, n_steps, policy, seed) for seed in range(PASSES)]
    rates = [r for r, _ in runs]
    return {
        "value": statistics.median(rates),
        "passes": [round(r) for r in rates],
        "scan_renders_per_1000_steps": round(statistics.median(n for _, n in runs), 1),
        "pose_tolerance_m": getattr(env.unwrapped.config, "pose_tolerance", None),
        "steps_per_pass": n_steps,
    }


def emit_rate(name: str, figure: dict[str, object], **context: object) -> None:
    emit(name, float(figure.pop("value")), "steps/s", **figure, **context)


def render_ms(n_frames: int = 50) -> float:
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(100):
        env.step(1)
    t0 = time.perf_counter()
    for _ in range(n_frames):
        env.step(1)
        env.render()
    t_with = time.perf_counter() - t0
    env.close()
    return 1e3 * t_with / n_frames


def sum_range_ms(repeats: int = 7) -> float:
    """Median time of ``sum(range(10**6))`` [ms]: the issue's machine-speed yardstick."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sum(range(10**6))
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def machine() -> dict[str, object]:
    """CPU model, numpy's SIMD extensions found at run time, and a numpy add rate."""
    model = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            model = next(
                (ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), model
            )
    except OSError:
        pass
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
    except ImportError:  # numpy < 2
        from numpy.core._multiarray_umath import __cpu_features__ as features
    simd = [k for k in ("AVX512F", "AVX2", "AVX", "SSE42", "NEON") if features.get(k)]
    a = np.ones(1 << 16, np.float32)
    b, c = a.copy(), a.copy()
    reps = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(200):
            np.add(a, b, out=c)
        reps.append((time.perf_counter() - t0) / 200)
    return {
        "cpu": model,
        "simd": simd,
        "numpy_add_gelem_per_s": round(a.size / statistics.median(reps) / 1e9, 3),
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS", "unset"),
    }


def bench_active() -> None:
    """Lane-keeping steps/s of the active-localization env, the localizer in the loop."""
    env = gym.make(ACTIVE_ID)
    env.reset(seed=0)  # builds the map and the localizer of the first world
    figure = median_steps_per_s(env, 1000, "idle")
    figure.pop("pose_tolerance_m")
    ms = sum_range_ms()
    cfg = env.unwrapped.config
    emit("sum_range_1e6_ms", ms, "ms", note="sum(range(10**6)); the target assumes 10 ms")
    emit_rate(
        "env_steps_per_s_with_localizer",
        figure,
        policy="IDLE",
        render=False,
        localizer=cfg.localizer,
        n_particles=cfg.particle_filter.n_particles,
        step_s=cfg.step_s,
        scaled_to_10ms_sum_range=round(figure["value"] * ms / 10.0),
        **machine(),
    )


def main() -> None:
    env = gym.make(ENV_ID)
    t0 = time.perf_counter()
    env.reset(seed=0)
    emit("env_first_reset_s", time.perf_counter() - t0, "s", note="builds the map run")
    t0 = time.perf_counter()
    for seed in range(5):
        env.reset(seed=seed + 1)
    emit("env_reset_ms", 1e3 * (time.perf_counter() - t0) / 5, "ms", note="map cached")
    emit_rate(
        "env_steps_per_s",
        median_steps_per_s(env, 4000, "idle"),
        policy="IDLE",
        traffic=0,
        render=False,
        localizer="none",
    )
    bench_active()
    emit_rate(
        "env_steps_per_s_random_actions",
        median_steps_per_s(env, 600, "random"),
        policy="uniform random",
        traffic=0,
        render=False,
    )
    exact = gym.make(ENV_ID, pose_tolerance=0.0)
    emit_rate(
        "env_steps_per_s_random_actions_exact_pose",
        median_steps_per_s(exact, 600, "random"),
        policy="uniform random",
        traffic=0,
        render=False,
    )
    seq = gym.make(ENV_ID, localizer="sequence")
    emit_rate(
        "env_steps_per_s_sequence_localizer",
        median_steps_per_s(seq, 600, "idle"),
        policy="IDLE",
        localizer="sequence",
    )
    emit("env_render_ms", render_ms(), "ms/frame", note="step + rgb_array frame, 640x416")


if __name__ == "__main__":
    main()
