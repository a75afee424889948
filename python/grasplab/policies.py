"""Hand-written policies for ``grasplab/Grasp-v0``: baselines, examples and tests."""

from __future__ import annotations

import numpy as np


def lab_to_palm(palm_pose: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A lab-frame vector in the palm frame (``palm_pose``: x, y, z, qx, qy, qz, qw)."""
    q = np.asarray(palm_pose[3:7], dtype=np.float64)
    u, w = -q[:3], q[3]  # the inverse rotation
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


class ScriptedGrasp:
    """Approach along the palm's axis until a taxel reads pressure (or ``approach_steps``
    steps), close for ``close_steps`` steps, then lift straight up squeezing: the CLI's grasp
    script as a policy over observations. Call ``reset()`` at each new episode."""

    def __init__(self, approach_steps: int = 6, close_steps: int = 30):
        self.approach_steps = approach_steps
        self.close_steps = close_steps
        self.reset()

    def reset(self) -> None:
        """Start a new episode."""
        self.step = 0
        self.closing_since: int | None = None

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """The action for observation ``obs``."""
        a = np.zeros(7, dtype=np.float32)
        touched = float(obs["taxels"].max()) > 0.0
        if self.closing_since is None and (touched or self.step >= self.approach_steps):
            self.closing_since = self.step
        if self.closing_since is None:
            a[2], a[6] = 1.0, -1.0  # along the approach, fingers open
        elif self.step - self.closing_since < self.close_steps:
            a[6] = 1.0  # close where the hand is
        else:
            a[:3] = lab_to_palm(obs["palm_pose"], np.array([0.0, 0.0, 1.0]))
            a[6] = 1.0  # keep squeezing while lifting
        self.step += 1
        return a
