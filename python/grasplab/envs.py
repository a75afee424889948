"""Gymnasium environments over the Rust grasping environment.

``GraspEnv`` is one hand above one object on the table. The action is the palm's twist in its
own frame (vx, vy, vz, wx, wy, wz, each in [-1, 1], scaled by ``max_speed`` m/s and
``max_turn_rate`` rad/s) and a finger drive in [-1, 1] (above 1/3 closes, below -1/3 opens,
between holds the fingers where they are). An episode is terminated when the object has been
lifted and held for the scene's hold time (reward 1), when it leaves the workspace, or when the
physics blows up (``info["diverged"]`` says why); ``max_episode_steps`` truncates it.

``GraspVectorEnv`` steps ``num_envs`` of them in parallel in Rust and returns stacked arrays,
with next-step autoreset.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import gymnasium as gym
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _native

_SEED_HIGH = 2**63 - 1


def _spaces(description: dict[str, Any]) -> tuple[spaces.Dict, spaces.Box]:
    # The bounds come from the Rust environment, which clamps every observation to them.
    low, high = description["low"], description["high"]
    observation = spaces.Dict({key: spaces.Box(low[key], high[key], dtype=np.float32) for key in low})
    action = spaces.Box(-1.0, 1.0, (_native.ACTION_LEN,), np.float32)
    return observation, action


# "rgb_array" where the module has the renderer built in (``grasplab._native.RENDER``).
RENDER_MODES = ["rgb_array"] if _native.RENDER else []


def _check_render_mode(render_mode: str | None, modes: list[str]) -> None:
    if render_mode is None or render_mode in modes:
        return
    if render_mode == "rgb_array" and not _native.RENDER:
        raise _native.GraspLabError(_native.NO_RENDERER)
    raise ValueError(f"render_mode: {render_mode!r} is not available; available: {modes}")


def _native_seed(rng: np.random.Generator) -> int:
    return int(rng.integers(0, _SEED_HIGH))


def native_seed_of(seed: int) -> int:
    """The Rust seed ``GraspEnv.reset(seed=seed)`` starts its episode from."""
    return _native_seed(seeding.np_random(seed)[0])


class GraspEnv(gym.Env):
    """Grasp an object with a tactile hand: ``gymnasium.make("grasplab/Grasp-v0", hand=..., object=...)``.

    Keyword arguments: ``hand`` and ``object`` (built-in names, see ``grasplab.hands()`` and
    ``grasplab.objects()``), or ``scene`` (a ``grasplab.Scene``); ``grasp`` (``top``,
    ``tilted_top``, ``side``, ``mixed``: how the start is planned; default top), ``frame_skip``
    (physics steps of 1/240 s per step, default 8), ``max_speed``, ``max_turn_rate``,
    ``reward_type`` (``sparse`` or ``shaped``), ``object_offset`` (m: the object stands up to this
    far from where the start was planned). ``render_mode="rgb_array"`` (where the renderer is
    built in): ``render()`` returns the world seen by the front camera, ``height`` x ``width`` x 3
    uint8, with the taxels coloured by pressure.
    """

    # One environment step is 1/30 s at the default frame_skip.
    metadata = {"render_modes": RENDER_MODES, "render_fps": 30}

    def __init__(
        self,
        hand: str = "barrett",
        object: str = "cylinder",
        *,
        scene: _native.Scene | None = None,
        grasp: str | None = None,
        frame_skip: int = 8,
        max_speed: float = 0.15,
        max_turn_rate: float = 0.5,
        reward_type: str = "sparse",
        object_offset: float = 0.0,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
    ):
        _check_render_mode(render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self._render_size = (width, height)
        config = _native.EnvConfig(
            hand,
            object,
            scene=scene,
            grasp=grasp,
            frame_skip=frame_skip,
            max_speed=max_speed,
            max_turn_rate=max_turn_rate,
            reward_type=reward_type,
            object_offset=object_offset,
        )
        self._native = _native.NativeGraspEnv(config)
        description = self._native.description
        self.observation_space, self.action_space = _spaces(description)
        self.joint_names: list[str] = description["joint_names"]
        self.pad_names: list[str] = description["pad_names"]
        self.control_dt: float = description["control_dt"]
        self.metadata = {**self.metadata, "control_dt": self.control_dt, "render_fps": round(1.0 / self.control_dt)}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        return self._native.reset(_native_seed(self.np_random))

    def step(self, action):
        a = np.asarray(action, dtype=np.float32)
        if a.shape != (_native.ACTION_LEN,):
            raise ValueError(f"action: expected shape ({_native.ACTION_LEN},), got {a.shape}")
        obs, reward, terminated, truncated, info = self._native.step(np.ascontiguousarray(a))
        return obs, float(reward), bool(terminated), bool(truncated), info

    def render(self):
        """With ``render_mode="rgb_array"``: the world now, ``height`` x ``width`` x 3 uint8 (RGB);
        otherwise None."""
        if self.render_mode != "rgb_array":
            return None
        width, height = self._render_size
        return self._native.render(width, height)


class GraspVectorEnv(VectorEnv):
    """``num_envs`` grasping environments stepped in parallel in Rust:
    ``gymnasium.make_vec("grasplab/Grasp-v0", num_envs=N, ...)``, with ``GraspEnv``'s keyword
    arguments, and ``max_episode_steps`` (the vector environment truncates its episodes itself).

    Seeding matches ``SyncVectorEnv`` of ``GraspEnv``: ``reset(seed=s)`` starts environment i as
    ``GraspEnv.reset(seed=s + i)`` does. After an episode ends, the next step resets that
    environment (``AutoresetMode.NEXT_STEP``), with a seed of its own seed stream.
    """

    # Pictures come from the single environment (render_mode="rgb_array"); this one draws none.
    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 2,
        hand: str = "barrett",
        object: str = "cylinder",
        *,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        **kwargs: Any,
    ):
        _check_render_mode(render_mode, self.metadata["render_modes"])
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, not {num_envs!r}")
        config = _native.EnvConfig(hand, object, max_episode_steps=max_episode_steps, **kwargs)
        self._native = _native.NativeVectorEnv(num_envs, config)
        self.num_envs = num_envs
        self.render_mode = render_mode
        description = self._native.description
        self.single_observation_space, self.single_action_space = _spaces(description)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.joint_names: list[str] = description["joint_names"]
        self.pad_names: list[str] = description["pad_names"]

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        n = self.num_envs
        if seed is None:
            seeds = [_native_seed(self.np_random) for _ in range(n)]
        else:
            per_env = [seed + i for i in range(n)] if isinstance(seed, int) else list(seed)
            if len(per_env) != n:
                raise ValueError(f"seed: {len(per_env)} seeds for {n} environments")
            # What GraspEnv.reset(seed=s) draws from its generator: the same first episodes.
            seeds = [native_seed_of(s) for s in per_env]
        return self._native.reset(seeds), {}
    def step(self, actions):
        a = np.ascontiguousarray(actions, dtype=np.float32)
        if a.shape != (self.num_envs, _native.ACTION_LEN):
            raise ValueError(f"actions: expected shape ({self.num_envs}, {_native.ACTION_LEN}), got {a.shape}")
        obs, out = self._native.step(a)
        infos: dict[str, Any] = {}
        present = np.ones(self.num_envs, dtype=bool)
        for key in ("is_success", "object_pose", "object_rise", "touching_links", "grip_force", "autoreset"):
            infos[key] = out[key]
            infos["_" + key] = present
        diverged = np.array(out["diverged"], dtype=object)
        infos["diverged"] = diverged
        infos["_diverged"] = diverged != ""
        return (
            obs,
            out["reward"],
            out["terminated"],
            out["truncated"],
            infos,
        )
