"""Localize in the loop: the sequence localizer and the particle filter on env observations.

Run from the repository root::

    python examples/localize_in_the_loop.py [--weather rainy] [--steps 800] [--gif out.gif]

The env's own map run (``env.unwrapped.map_run``) is the prior map; both
localizers see only the observations (scan and odometry), and their errors
against the ground truth in ``info`` are printed at the end. With ``--gif`` a
short animation of the rendered frames (every 10th step) is written with Pillow.
"""

from __future__ import annotations

import argparse
import os
import warnings

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")

import gymnasium as gym
import numpy as np

import envs  # noqa: F401
from localizers import SequenceLocalizer, SequenceMatchConfig
from localizers.particle_filter.filter import ParticleFilterConfig, ParticleFilterLocalizer, Prior

warnings.filterwarnings("ignore", message=".*Box observation space m.*infinity.*")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weather", default="sunny", help="query weather (map: sunny)")
    parser.add_argument("--steps", type=int, default=800, help="env steps (126 per second)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--gif", default=None, help="write a GIF of the rendered frames here")
    args = parser.parse_args()

    render_mode = "rgb_array" if args.gif else None
    # The env's own localizer (sequence) drives the reward and the rendered estimate.
    env = gym.make(
        "lgpr_sim/LGPRLocalization-v0",
        weather=args.weather,
        localizer="sequence",
        render_mode=render_mode,
    )
    obs, info = env.reset(seed=args.seed)
    m = env.unwrapped.map_run
    seq = SequenceLocalizer(m.scans, m.positions, "raw", SequenceMatchConfig(dl=10))
    prior = Prior(position_m=info["route_position"], std_m=2.0)
    pf = ParticleFilterLocalizer(
        m.scans,
        m.positions,
        ParticleFilterConfig(n_particles=1000),
        rng=np.random.default_rng(args.seed),
        prior=prior,
    )
    pf.reset()
    errors: dict[str, list[float]] = {"sequence": [], "particle_filter": []}
    frames = []
    for step in range(args.steps):
        odometry = obs["odometry"].astype(np.float64)
        truth = info["route_position"]
        errors["sequence"].append(seq.update(obs["scan"], odometry).position - truth)
        errors["particle_filter"].append(pf.update(obs["scan"], odometry).position - truth)
        if args.gif and step % 10 == 0:
            frames.append(env.render())
        obs, _, terminated, truncated, info = env.step(1)  # IDLE: keep lane and speed
        if terminated or truncated:
            break
    print(f"{len(errors['sequence'])} sweeps, query weather {args.weather}, map sunny")
    for name, e in errors.items():
        e = np.abs(np.asarray(e[20:]))  # skip the first sweeps (sequence window filling)
        print(
            f"{name:16s} mean |error| {e.mean():6.2f} m  median {np.median(e):6.2f} m  "
            f"within 1 m {np.mean(e < 1.0):5.1%}  final {e[-1]:6.2f} m"
        )
    if args.gif:
        from PIL import Image

        images = [Image.fromarray(f) for f in frames]
        images[0].save(args.gif, save_all=True, append_images=images[1:], duration=80, loop=0)
        print(f"wrote {len(images)} frames to {args.gif}")
    env.close()


if __name__ == "__main__":
    main()
