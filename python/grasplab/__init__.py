"""GraspLab: robot hands with tactile skins learn to grasp.

The Rust engine as a Python module: built-in hands and objects, scenes, steerable trials whose
views hold joints, contacts and taxel images as numpy arrays, and the Gymnasium environment
``grasplab/Grasp-v0`` (registered on import) with its vectorised form.

    import gymnasium as gym
    import grasplab

    env = gym.make("grasplab/Grasp-v0", hand="barrett", object="cylinder")
    obs, info = env.reset(seed=1)

``grasplab.bench(...)`` runs the main job (``grasplab bench``) and returns its report as a dict.
"""

from ._native import (
    ACTION_LEN,
    Experience,
    GraspLabError,
    Scene,
    StabilityModel,
    Trial,
    TrialView,
    __version__,
    hands,
    objects,
    quality,
    stability_features,
)
from .job import bench

ENV_ID = "grasplab/Grasp-v0"

__all__ = [
    "ACTION_LEN",
    "ENV_ID",
    "Experience",
    "GraspLabError",
    "Scene",
    "StabilityModel",
    "Trial",
    "TrialView",
    "__version__",
    "bench",
    "hands",
    "objects",
    "quality",
    "register_envs",
    "stability_features",
]


def register_envs() -> None:
    """Register ``grasplab/Grasp-v0`` with Gymnasium (done on import; calling again is harmless).

    Gymnasium 1.x reads no entry points, so importing ``grasplab`` (or naming the module in
    ``gym.make("grasplab:grasplab/Grasp-v0")``) is what makes the id known.
    """
    import gymnasium

    if ENV_ID in gymnasium.registry:
        return
    gymnasium.register(
        id=ENV_ID,
        entry_point="grasplab.envs:GraspEnv",
        vector_entry_point="grasplab.envs:GraspVectorEnv",
        # 150 steps of 1/30 s: 5 s, time for an approach, a close, a lift and the hold.
        max_episode_steps=150,
    )


register_envs()
