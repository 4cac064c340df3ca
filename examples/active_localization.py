"""Active localization: baselines and a PPO agent on ``lgpr_sim/LGPRActiveLocalization-v0``.

Run from the repository root (PPO needs the test extra, ``pip install -e .[test]``)::

    OMP_NUM_THREADS=1 python examples/active_localization.py --out runs/active_localization

(about 30 min of training and 3 min of evaluation on one core of a 2-core AMD EPYC;
the 48 training worlds stay in memory, about 4.5 GB).

Training. PPO (stable-baselines3, ``MlpPolicy``) for ``--timesteps`` steps in
``--n-steps`` rollouts, learning rate decayed linearly to 0 (``--no-lr-decay``:
constant), on the env's reward plus the potential-based shaping of the lost timer
(:class:`envs.active_baselines.LostTimerShaping`; ``--no-shaping``: the env's reward
alone). The shaping leaves the optimal policy unchanged but tells the learner at once
what the lost limit will cost up to 100 steps later. Measured on held-out worlds
(``docs/active_localization.md``): 23.4 and 23.3 with training seeds 1 and 2 at these
defaults against the heuristic's 19.0; at 200,000 steps 15.7-22.0 over three seeds.

Protocol. PPO trains on worlds ``--train-world-seed .. + --train-worlds - 1``
(the env draws one per episode); every policy is then evaluated on the
``--eval-worlds`` world seeds starting at ``--eval-world-seed`` (1000 by
default), which no training used, ``--episodes`` episodes each, with the same
reset seeds for every policy (weather, start lane, offset and radar noise are
therefore the same across policies). The table gives, per policy, the mean
and standard deviation over the evaluation worlds of the per-world means of:
the return, the fraction of steps localized within 2 m, and the metres driven.

Writes to ``--out``: ``table.md`` and ``results.json`` (the table), the learning
curve ``learning_curve.png`` (PPO training episode returns against timesteps,
with the baselines' evaluation returns as lines) and ``episode.png`` (one
evaluation episode of the heuristic and of PPO: lane, speed, error and
confidence along the road). ``--small`` shrinks everything for a smoke test.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")

import gymnasium as gym
import numpy as np

import envs  # noqa: F401  (registers the ids)
from envs.active_baselines import (
    EpisodeResult,
    LostTimerShaping,
    Policy,
    evaluate,
    heuristic_policy,
    keep_lane_policy,
    random_policy,
    run_episode,
    summarise,
)

ENV_ID = "lgpr_sim/LGPRActiveLocalization-v0"
#: Small settings for CI and the notebook: a 260 m road, a short radar window.
SMALL = {
    "world": {"route": {"segments": [{"kind": "straight", "length": 260.0}]}, "lanes": 3},
    "stretch_range": (70.0, 110.0),
    "radar": {"samples": 48, "time_window_ns": 16.0},
    "particle_filter": {"n_particles": 150},
}


def make_env(env_id: str, small: bool, **kwargs: object) -> gym.Env:
    return gym.make(env_id, **({**SMALL, **kwargs} if small else kwargs))


def train_ppo(args: argparse.Namespace) -> tuple[object, list[tuple[int, float]]]:
    """PPO (stable-baselines3) on the training worlds; returns the model and the
    training curve ``(timestep at episode end, episode return)``."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.monitor import Monitor

    env = make_env(
        args.env_id, args.small, world_seed=args.train_world_seed, n_worlds=args.train_worlds
    )
    monitor = env = Monitor(env)  # records the env's own returns (the learning curve)
    if args.shaping:
        env = LostTimerShaping(monitor, args.gamma, monitor.unwrapped.config.reward.lost)
    lr = args.learning_rate
    schedule = (lambda remaining: lr * remaining) if args.lr_decay else lr
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=args.n_steps,
        batch_size=args.batch_size,
        n_epochs=10,
        learning_rate=schedule,
        gamma=args.gamma,
        gae_lambda=0.95,
        ent_coef=args.ent_coef,
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps, progress_bar=False)
    print(f"PPO: {args.timesteps} timesteps in {time.perf_counter() - t0:.0f} s", flush=True)
    ends = np.cumsum(monitor.get_episode_lengths())
    rewards = monitor.get_episode_rewards()
    curve = [(int(t), float(r)) for t, r in zip(ends, rewards, strict=True)]
    return model, curve


def ppo_policy(model: object) -> Policy:
    return lambda obs: int(model.predict(obs, deterministic=True)[0])


def write_table(summaries: dict[str, dict[str, float]], args: argparse.Namespace) -> str:
    seeds = list(range(args.eval_world_seed, args.eval_world_seed + args.eval_worlds))
    lines = [
        f"Protocol: {args.env_id}, evaluation world seeds {seeds[0]}..{seeds[-1]} "
        f"({args.episodes} episodes each, the same reset seeds for every policy); PPO trained "
        f"on world seeds {args.train_world_seed}..{args.train_world_seed + args.train_worlds - 1}"
        f" for {args.timesteps} timesteps. Mean +- std over the {len(seeds)} evaluation worlds "
        "of the per-world means.",
        "",
        "| policy | return | localized within 2 m | metres driven | ended lost | finished |",
        "|---|---|---|---|---|---|",
    ]
    for name, s in summaries.items():
        lines.append(
            f"| {name} | {s['ret_mean']:.1f} +- {s['ret_std']:.1f} | "
            f"{s['localized_fraction_mean']:.2f} +- {s['localized_fraction_std']:.2f} | "
            f"{s['metres_mean']:.0f} +- {s['metres_std']:.0f} | "
            f"{s['lost_fraction']:.2f} | {s['finished_fraction']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def plot_learning_curve(curve: list[tuple[int, float]], summaries: dict, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    if curve:
        t, r = np.array(curve).T
        ax.plot(t, r, ".", ms=2, alpha=0.3, color="C0", label="PPO training episodes")
        w = max(1, len(r) // 20)
        smooth = np.convolve(r, np.ones(w) / w, mode="valid")
        ax.plot(t[w - 1 :], smooth, color="C0", lw=2, label=f"PPO training (mean of {w})")
    colours = {"random": "C3", "keep lane": "C7", "heuristic": "C2", "PPO": "C0"}
    for name, s in summaries.items():
        ax.axhline(
            s["ret_mean"], ls="--", color=colours.get(name, "k"), label=f"{name}: evaluation worlds"
        )
    ax.set_xlabel("training timesteps (env steps, 0.1 s each)")
    ax.set_ylabel("episode return")
    ax.set_title("PPO on LGPRActiveLocalization-v0 (training worlds) vs held-out evaluation")
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_episode(episodes: dict[str, EpisodeResult], lane_width: float, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
    for i, (name, ep) in enumerate(episodes.items()):
        tr, c = ep.trace, f"C{i}"
        axes[0].plot(tr["s"], -tr["lane_u"] / lane_width, color=c, label=f"{name} (car)")
        axes[1].plot(tr["s"], tr["speed"], color=c, label=name)
        axes[2].plot(tr["s"], np.abs(tr["error"]), color=c, label=name)
        axes[3].plot(
            tr["s"], tr["confident"] + 0.04 * i, color=c, drawstyle="steps-post", label=name
        )
    tr = next(iter(episodes.values())).trace
    axes[0].plot(tr["s"], tr["mapped_lane"], "k:", lw=2, label="mapped lane")
    axes[0].set_ylabel("lane")
    axes[0].invert_yaxis()
    axes[1].set_ylabel("speed [m/s]")
    axes[2].axhline(2.0, color="k", ls="--", lw=1, label="2 m")
    axes[2].set_ylabel("|error| [m]")
    axes[2].set_yscale("log")
    axes[3].set_ylabel("confident")
    axes[3].set_yticks([0, 1], ["no", "yes"])
    axes[3].set_xlabel("true route position [m]")
    first = next(iter(episodes.values()))
    axes[0].set_title(
        f"One evaluation episode (world seed {first.world_seed}, episode {first.episode})"
    )
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env-id", default=ENV_ID)
    p.add_argument("--timesteps", type=int, default=400_000, help="PPO timesteps (0: no PPO)")
    p.add_argument("--n-steps", type=int, default=4096, help="PPO rollout length")
    p.add_argument("--batch-size", type=int, default=256, help="PPO minibatch size")
    p.add_argument("--learning-rate", type=float, default=3e-4, help="PPO learning rate")
    p.add_argument(
        "--lr-decay",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="decay the learning rate linearly to 0",
    )
    p.add_argument("--gamma", type=float, default=0.99, help="PPO discount")
    p.add_argument(
        "--shaping",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="train on the lost-timer shaped reward",
    )
    p.add_argument("--ent-coef", type=float, default=0.01, help="PPO entropy coefficient")
    p.add_argument("--train-world-seed", type=int, default=0)
    p.add_argument("--train-worlds", type=int, default=None, help="48 (4 with --small)")
    p.add_argument("--eval-world-seed", type=int, default=1000)
    p.add_argument("--eval-worlds", type=int, default=None, help="10 (2 with --small)")
    p.add_argument("--episodes", type=int, default=3, help="evaluation episodes per world")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--small", action="store_true", help="small settings (smoke test)")
    p.add_argument("--out", type=Path, default=Path("runs/active_localization"))
    args = p.parse_args()
    if args.train_worlds is None:
        args.train_worlds = 4 if args.small else 48
    if args.eval_worlds is None:
        args.eval_worlds = 2 if args.small else 10
    args.out.mkdir(parents=True, exist_ok=True)
    eval_seeds = list(range(args.eval_world_seed, args.eval_world_seed + args.eval_worlds))
    if set(eval_seeds) & set(
        range(args.train_world_seed, args.train_world_seed + args.train_worlds)
    ):
        p.error("the evaluation worlds overlap the training worlds")

    env = make_env(args.env_id, args.small)
    config = env.unwrapped.config
    policies: dict[str, Policy] = {
        "random": random_policy(np.random.default_rng(args.seed)),
        "keep lane": keep_lane_policy(),
        "heuristic": heuristic_policy(config),
    }
    curve: list[tuple[int, float]] = []
    if args.timesteps > 0:
        model, curve = train_ppo(args)
        model.save(args.out / "ppo_active_localization")
        policies["PPO"] = ppo_policy(model)
    results: dict[str, list[EpisodeResult]] = {}
    summaries: dict[str, dict[str, float]] = {}
    for name, policy in policies.items():
        t0 = time.perf_counter()
        results[name] = evaluate(env, policy, eval_seeds, args.episodes)
        summaries[name] = summarise(results[name])
        print(f"{name}: {summaries[name]} ({time.perf_counter() - t0:.0f} s)", flush=True)
    table = write_table(summaries, args)
    print(table)
    (args.out / "table.md").write_text(table)
    (args.out / "results.json").write_text(
        json.dumps(
            {
                "summaries": summaries,
                "curve": curve,
                "args": {k: str(v) for k, v in vars(args).items()},
                "episodes": {
                    n: [
                        {
                            "world_seed": r.world_seed,
                            "episode": r.episode,
                            "return": r.ret,
                            "localized_fraction": r.localized_fraction,
                            "metres": r.metres,
                            "end": r.end,
                            "steps": r.steps,
                        }
                        for r in rs
                    ]
                    for n, rs in results.items()
                },
            },
            indent=1,
        )
    )
    plot_learning_curve(curve, summaries, args.out / "learning_curve.png")
    shown = {n: policies[n] for n in ("heuristic", "PPO", "keep lane") if n in policies}
    episodes = {
        n: run_episode(env, pol, eval_seeds[0], 0, keep_trace=True) for n, pol in shown.items()
    }
    plot_episode(episodes, config.world.lane_width, args.out / "episode.png")
    print(f"wrote {args.out}/table.md, results.json, learning_curve.png, episode.png")


if __name__ == "__main__":
    main()
