"""The scripted grasp (approach, close, lift) on grasplab/Grasp-v0 over a range of seeds.

    python examples/scripted_policy.py [--hand barrett] [--object cylinder] [--episodes 20] [--object-offset 0.0]

Prints one line per episode and the success share, with a Wilson 95 % interval.
"""

import argparse
import math

import gymnasium as gym

import grasplab
from grasplab.policies import ScriptedGrasp


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--hand", default="barrett")
    p.add_argument("--object", default="cylinder")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--object-offset", type=float, default=0.0, help="m: the object misplaced by up to this")
    args = p.parse_args()
    env = gym.make(grasplab.ENV_ID, hand=args.hand, object=args.object, object_offset=args.object_offset)
    policy = ScriptedGrasp()
    held = 0
    for seed in range(args.episodes):
        obs, _ = env.reset(seed=seed)
        policy.reset()
        steps = 0
        while True:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            steps += 1
            if terminated or truncated:
                break
        held += info["is_success"]
        why = info["diverged"] or ("held" if info["is_success"] else "not held")
        print(f"seed {seed:3d}: {why:9s} after {steps:3d} steps, object rose {1000 * info['object_rise']:6.1f} mm")
    lo, hi = wilson(held, args.episodes)
    print(f"held {held}/{args.episodes} ({100 * held / args.episodes:.0f} %, 95 % CI {100 * lo:.0f}-{100 * hi:.0f} %)")


if __name__ == "__main__":
    main()
