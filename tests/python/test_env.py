"""The Gymnasium environments: Gymnasium's own checker, seeds, shapes, a policy that must hold,
bad arguments, and the vector form against SyncVectorEnv."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import grasplab
from grasplab.policies import ScriptedGrasp

ID = grasplab.ENV_ID


def rollout(env, seed, policy, steps):
    obs, _ = env.reset(seed=seed)
    policy.reset()
    out = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        out.append(obs)
        if terminated or truncated:
            break
    return out, reward, terminated, info


@pytest.mark.parametrize("kwargs", [{}, {"hand": "parallel-jaw", "reward_type": "shaped"}])
def test_gymnasium_checker_passes(kwargs):
    # Any warning of the checker fails the test (pytest filterwarnings = error).
    check_env(gym.make(ID, **kwargs).unwrapped)


def test_registered_on_import_and_by_module_prefix():
    assert ID in gym.registry
    env = gym.make("grasplab:grasplab/Grasp-v0", object="box")
    assert env.unwrapped.spec.id == ID
    assert env.spec.max_episode_steps == 150


def test_the_module_prefix_imports_grasplab_in_a_fresh_interpreter():
    # Gymnasium 1.x reads no entry points: "grasplab:" must import the module that registers.
    code = (
        "import sys, gymnasium as gym\n"
        "assert 'grasplab' not in sys.modules\n"
        "env = gym.make('grasplab:grasplab/Grasp-v0', object='mug-0.7')\n"
        "obs, _ = env.reset(seed=0)\n"
        "print(obs['taxels'].shape)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "(4, 8, 7)"


def test_same_seed_same_observations_and_other_seeds_differ():
    env = gym.make(ID)
    a, _, _, _ = rollout(env, 7, ScriptedGrasp(), 40)
    b, _, _, _ = rollout(env, 7, ScriptedGrasp(), 40)
    assert len(a) == len(b)
    for x, y in zip(a, b):
        for key in x:
            np.testing.assert_array_equal(x[key], y[key])
    c, _ = env.reset(seed=8)
    assert not np.array_equal(a[0]["palm_pose"], c["palm_pose"])


def test_shapes_and_dtypes():
    env = gym.make(ID, hand="armar")
    obs, info = env.reset(seed=0)
    u = env.unwrapped
    assert obs["taxels"].shape[0] == len(u.pad_names)
    assert obs["joints"].shape == (len(u.joint_names),)
    assert obs["palm_pose"].shape == (7,)
    for key, box in env.observation_space.spaces.items():
        assert obs[key].dtype == np.float32, key
        assert obs[key].shape == box.shape, key
    assert env.action_space.shape == (7,)
    assert env.observation_space.contains(obs)
    assert set(info) >= {"is_success", "object_pose", "object_rise", "grip_force", "diverged"}


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_scripted_policy_holds_the_reference_cylinder(seed):
    env = gym.make(ID, hand="barrett", object="cylinder")
    frames, reward, terminated, info = rollout(env, seed, ScriptedGrasp(), 150)
    assert terminated and reward == 1.0 and info["is_success"], info
    assert info["object_rise"] > 0.05
    # The skin saw the grasp.
    assert max(float(f["taxels"].max()) for f in frames) > 0.0


def test_a_policy_that_never_closes_gets_nothing():
    env = gym.make(ID, max_episode_steps=40)
    env.reset(seed=1)
    up = np.array([0, 0, -1, 0, 0, 0, -1], dtype=np.float32)
    for _ in range(40):
        _, reward, terminated, truncated, info = env.step(up)
        assert reward == 0.0 and not info["is_success"]
        if terminated or truncated:
            break
    assert truncated and not terminated


@pytest.mark.parametrize(
    "kwargs, named",
    [
        ({"hand": "no-such-hand"}, "hand"),
        ({"object": "no-such-object"}, "object"),
        ({"reward_type": "dense"}, "reward_type"),
        ({"frame_skip": 0}, "frame_skip"),
        ({"max_speed": -1.0}, "max_speed"),
        ({"grasp": "sideways"}, "grasp"),
    ],
)
def test_bad_arguments_raise_naming_the_argument(kwargs, named):
    with pytest.raises(ValueError, match=named):
        gym.make(ID, **kwargs)


def test_bad_actions_raise_naming_the_action():
    env = gym.make(ID)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros(6, dtype=np.float32))
    with pytest.raises(grasplab.GraspLabError, match=r"action\[2\]"):
        env.unwrapped.step(np.array([0, 0, np.nan, 0, 0, 0, 0], dtype=np.float32))


def test_vector_env_matches_sync_vector_env_over_a_first_episode():
    n, steps = 2, 45
    vec = gym.make_vec(ID, num_envs=n)
    sync = gym.vector.SyncVectorEnv([lambda: gym.make(ID) for _ in range(n)])
    assert isinstance(vec, grasplab.envs.GraspVectorEnv)
    a, _ = vec.reset(seed=11)
    b, _ = sync.reset(seed=11)
    policies = [ScriptedGrasp() for _ in range(n)]
    for t in range(steps):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=f"{key} at step {t}")
        actions = np.stack([p({k: v[i] for k, v in a.items()}) for i, p in enumerate(policies)])
        a, ra, ta, _, _ = vec.step(actions)
        b, rb, tb, _, _ = sync.step(actions)
        np.testing.assert_array_equal(ra, rb)
        np.testing.assert_array_equal(ta, tb)
    assert vec.observation_space.contains(a)


def test_vector_env_truncates_and_autoresets_the_next_step():
    vec = gym.make_vec(ID, num_envs=2, max_episode_steps=5)
    obs, _ = vec.reset(seed=0)
    start = obs["palm_pose"].copy()
    hold = np.zeros((2, 7), dtype=np.float32)
    for t in range(5):
        obs, reward, terminated, truncated, info = vec.step(hold)
    assert truncated.all() and not terminated.any()
    obs, reward, terminated, truncated, info = vec.step(hold)
    assert info["autoreset"].all() and (reward == 0).all() and not (terminated | truncated).any()
    # A fresh episode of each environment's own seed stream: not the first one again.
    assert not np.array_equal(obs["palm_pose"], start)


def test_vector_env_rejects_bad_shapes():
    vec = gym.make_vec(ID, num_envs=2)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="actions"):
        vec.step(np.zeros((3, 7), dtype=np.float32))
    with pytest.raises(ValueError, match="num_envs"):
        gym.make_vec(ID, num_envs=0)
