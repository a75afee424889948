"""A random policy on grasplab/Grasp-v0, its taxel images saved with numpy.

    python examples/random_rollout.py [--steps 100] [--seed 0] [--out taxels.npy]

Writes `taxels.npy` (steps x pads x rows x cols, float32, kPa) and `rewards.npy` beside it; read them
back with `numpy.load`. The pad names are printed, in the file's pad order.
"""

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

import grasplab


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="taxels.npy")
    args = p.parse_args()
    env = gym.make(grasplab.ENV_ID, hand="barrett", object="cylinder")
    env.action_space.seed(args.seed)
    obs, _ = env.reset(seed=args.seed)
    frames, rewards = [obs["taxels"]], []
    for _ in range(args.steps):
        # Mostly forward along the approach and closing, so the skin has something to read.
        a = env.action_space.sample()
        a[2] = abs(a[2])
        obs, reward, terminated, truncated, _ = env.step(a)
        frames.append(obs["taxels"])
        rewards.append(reward)
        if terminated or truncated:
            obs, _ = env.reset()
    taxels = np.stack(frames)
    np.save(args.out, taxels)
    np.save(Path(args.out).with_name("rewards.npy"), np.array(rewards, dtype=np.float32))
    print(f"pads {env.unwrapped.pad_names}; wrote {args.out} {taxels.shape}, max {taxels.max():.1f} kPa, "
          f"{int((taxels.reshape(len(taxels), -1) > 0).any(axis=1).sum())} steps with contact")


if __name__ == "__main__":
    main()
