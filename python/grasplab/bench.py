"""Speed of the Gymnasium environments: ``python -m grasplab.bench [--help]``.

Prints, measured in one run with rounds alternating (this kind of machine drifts):
- the Rust environment's step (physics, skin, observation) against ``GraspEnv.step`` from
  Python on the same episodes (the wrapper's overhead);
- ``GraspVectorEnv`` (N environments stepped in parallel in Rust) against the single
  environment, in environment steps per second.
Episodes are the scripted grasp (approach, close, lift) of ``grasplab.policies``.

(``grasplab.bench(...)``, the function, is the main job: ``grasplab.job.bench``. Importing this
module keeps it callable as that function.)
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
import types

import gymnasium as gym
import numpy as np

from . import ENV_ID, _native
from .envs import native_seed_of
from .policies import ScriptedGrasp


def record_episodes(hand: str, obj: str, episodes: int, seed: int) -> list[tuple[int, np.ndarray]]:
    """The scripted grasp's actions for episodes seeded ``seed``, ``seed + 1``, ... (each with
    the Rust seed its reset draws)."""
    env = gym.make(ENV_ID, hand=hand, object=obj).unwrapped
    out = []
    for e in range(episodes):
        policy = ScriptedGrasp()
        obs, _ = env.reset(seed=seed + e)
        actions = []
        for _ in range(150):
            a = policy(obs)
            actions.append(a)
            obs, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                break
        out.append((native_seed_of(seed + e), np.array(actions, dtype=np.float32)))
    return out


def time_python(env, plan, seed: int) -> float:
    """Seconds ``env.step`` takes for the recorded episodes (resets not timed)."""
    spent = 0.0
    for e, (_, actions) in enumerate(plan):
        env.reset(seed=seed + e)
        for a in actions:
            t = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(a)
            spent += time.perf_counter() - t
            if terminated or truncated:
                break
    return spent


def time_vector(vec, plan, seed: int) -> tuple[float, int]:
    """Seconds and environment steps of the vector env replaying each recorded episode in all
    its environments at once."""
    spent, steps = 0.0, 0
    for e, (_, actions) in enumerate(plan):
        vec.reset(seed=seed + e * vec.num_envs)
        for a in actions:
            batch = np.broadcast_to(a, (vec.num_envs, a.size))
            t = time.perf_counter()
            vec.step(batch)
            spent += time.perf_counter() - t
            steps += vec.num_envs
    return spent, steps


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m grasplab.bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--hand", default="barrett", help="built-in hand (default barrett)")
    p.add_argument("--object", default="cylinder", help="built-in object (default cylinder)")
    p.add_argument("--episodes", type=int, default=6, help="scripted episodes per round (default 6)")
    p.add_argument("--rounds", type=int, default=3, help="alternating rounds (default 3)")
    p.add_argument("--num-envs", type=int, default=os.cpu_count() or 2, help="vector env size (default: CPU count)")
    p.add_argument("--seed", type=int, default=1, help="first episode's seed (default 1)")
    p.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    args = p.parse_args(argv)
    if args.episodes < 1 or args.rounds < 1 or args.num_envs < 1:
        p.error("--episodes, --rounds and --num-envs must be at least 1")

    plan = record_episodes(args.hand, args.object, args.episodes, args.seed)
    steps = sum(len(a) for _, a in plan)
    env = gym.make(ENV_ID, hand=args.hand, object=args.object)
    vec = gym.make_vec(ENV_ID, num_envs=args.num_envs, hand=args.hand, object=args.object)
    rounds = []
    print(f"{args.hand} on {args.object}: {args.episodes} scripted episodes, {steps} steps a round, "
          f"{args.rounds} rounds, vector of {args.num_envs}", file=sys.stderr)
    for r in range(args.rounds):
        native = _native.time_native_steps(plan, _native.EnvConfig(args.hand, args.object))
        python = time_python(env, plan, args.seed)
        vec_s, vec_steps = time_vector(vec, plan, args.seed)
        rounds.append({
            "rust_us_per_step": 1e6 * native / steps,
            "python_us_per_step": 1e6 * python / steps,
            "overhead": python / native - 1.0,
            "single_steps_per_s": steps / python,
            "vector_steps_per_s": vec_steps / vec_s,
            "vector_speedup": (vec_steps / vec_s) / (steps / python),
        })
        print(f"round {r + 1}: rust {rounds[-1]['rust_us_per_step']:.1f} us, "
              f"python {rounds[-1]['python_us_per_step']:.1f} us, "
              f"vector x{rounds[-1]['vector_speedup']:.2f}", file=sys.stderr)
    med = {k: statistics.median(x[k] for x in rounds) for k in rounds[0]}
    print()
    print("| figure (median of rounds) | value |")
    print("|---|---|")
    print(f"| Rust env step + observation | {med['rust_us_per_step']:.1f} us |")
    print(f"| GraspEnv.step from Python (gym.make, wrappers) | {med['python_us_per_step']:.1f} us |")
    print(f"| Python's overhead on the Rust step | {100 * med['overhead']:+.1f} % |")
    print(f"| single env | {med['single_steps_per_s']:,.0f} steps/s |")
    print(f"| vector env of {args.num_envs} | {med['vector_steps_per_s']:,.0f} steps/s |")
    print(f"| vector / single | x{med['vector_speedup']:.2f} |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"hand": args.hand, "object": args.object, "steps_per_round": steps,
                       "num_envs": args.num_envs, "rounds": rounds, "median": med}, f, indent=2)
    return 0


class _MainJobModule(types.ModuleType):
    """After ``import grasplab.bench`` the package's ``bench`` attribute is this module; calling
    it still runs the main job, as ``grasplab.bench(...)`` does before that import."""

    def __call__(self, **options):
        from .job import bench

        return bench(**options)


if __name__ == "__main__":
    sys.exit(main())
else:
    sys.modules[__name__].__class__ = _MainJobModule
