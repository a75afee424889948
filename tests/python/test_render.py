"""``render_mode="rgb_array"``: pictures of the world, where the renderer is built in."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import grasplab
from grasplab import _native
from grasplab.policies import ScriptedGrasp

needs_renderer = pytest.mark.skipif(
    not _native.RENDER,
    reason="this build has no renderer (MATURIN_PEP517_ARGS='--features python,render' pip install . builds one)",
)


@needs_renderer
def test_the_checker_passes_with_rgb_array():
    check_env(gym.make(grasplab.ENV_ID, render_mode="rgb_array", width=64, height=48).unwrapped)


@needs_renderer
def test_frames_show_the_episode_and_repeat_with_the_seed():
    env = gym.make(grasplab.ENV_ID, render_mode="rgb_array", width=96, height=72)
    obs, _ = env.reset(seed=3)
    first = env.render()
    assert first.shape == (72, 96, 3) and first.dtype == np.uint8
    assert len(np.unique(first.reshape(-1, 3), axis=0)) > 10, "a picture, not a flat colour"
    policy = ScriptedGrasp()
    for _ in range(40):
        obs, *_ = env.step(policy(obs))
    later = env.render()
    assert (later != first).any(axis=2).sum() > 100, "the hand moved in the picture"
    env.reset(seed=3)
    assert np.array_equal(env.render(), first), "the same seed, the same first frame"


def test_other_render_modes_are_refused():
    from grasplab.envs import GraspEnv, GraspVectorEnv

    with pytest.raises(ValueError, match="render_mode: 'human' is not available"):
        GraspEnv(render_mode="human")
    with pytest.raises((ValueError, grasplab.GraspLabError), match="render_mode"):
        GraspVectorEnv(render_mode="rgb_array")
    plain = gym.make(grasplab.ENV_ID)
    plain.reset(seed=0)
    assert plain.render() is None


@pytest.mark.skipif(_native.RENDER, reason="this build has the renderer")
def test_without_the_renderer_rgb_array_says_how_to_build_it():
    from grasplab.envs import GraspEnv

    with pytest.raises(grasplab.GraspLabError, match="--features python,render"):
        GraspEnv(render_mode="rgb_array")
