"""The library from Python: catalogues, scenes, steerable trials and their numpy views."""

import pathlib
import threading

import numpy as np
import pytest

import grasplab

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_catalogues():
    assert {"barrett", "armar", "parallel-jaw"} <= set(grasplab.hands())
    assert {"cylinder", "box", "mug-m"} <= set(grasplab.objects())


def test_scene_from_file_and_toml_round_trip():
    scene = grasplab.Scene.from_file(ROOT / "assets" / "scenes" / "default.toml")
    again = grasplab.Scene.from_toml(scene.to_toml())
    assert again.to_toml() == scene.to_toml()
    assert scene.hand == "barrett"


def test_scene_errors_name_the_file_and_the_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[physics]\ndt = 'fast'\n")
    with pytest.raises(grasplab.GraspLabError, match=r"(?s)bad\.toml.*dt"):
        grasplab.Scene.from_file(bad)
    with pytest.raises(grasplab.GraspLabError, match="cannot read"):
        grasplab.Scene.from_file(tmp_path / "missing.toml")


def test_trial_closes_and_its_view_holds_numpy_arrays():
    trial = grasplab.Trial("barrett", "cylinder", seed=1)
    first = trial.view()
    assert first.taxels.shape[0] == len(trial.pad_names)
    assert first.joints.dtype == np.float32 and first.taxels.dtype == np.float32
    assert first.contacts["force"].shape == (0,)
    # Down to the object, then close for a second.
    x, y, z = first.palm_pose[:3]
    trial.step(palm=[x, y, z - 0.03], steps=60)
    view = trial.step(fingers="close", steps=240)
    assert view.time == pytest.approx(300 * trial.dt, rel=1e-4)
    assert view.phase == "approach"
    c = view.contacts
    assert len(c["link"]) > 0 and c["point"].shape == (len(c["link"]), 3)
    assert (c["force"] > 0).any()
    assert view.taxels.max() > 0.0
    assert not np.array_equal(view.joints, first.joints)


def test_same_seed_same_trial():
    a = grasplab.Trial("parallel-jaw", "box", seed=4).step(fingers="close", steps=100)
    b = grasplab.Trial("parallel-jaw", "box", seed=4).step(fingers="close", steps=100)
    np.testing.assert_array_equal(a.joints, b.joints)
    np.testing.assert_array_equal(a.palm_pose, b.palm_pose)


def test_trial_arguments_are_checked():
    with pytest.raises(grasplab.GraspLabError, match="unknown hand"):
        grasplab.Trial("no-such-hand")
    trial = grasplab.Trial()
    with pytest.raises(grasplab.GraspLabError, match="fingers"):
        trial.step(fingers="squeeze")
    with pytest.raises(grasplab.GraspLabError, match=r"palm\[1\]"):
        trial.step(palm=[0.0, float("nan"), 0.2])
    with pytest.raises(grasplab.GraspLabError, match="grasp"):
        grasplab.Trial(grasp="sideways")


def test_trials_step_in_threads_side_by_side():
    # The world steps with the GIL released: two Python threads step two trials at once and
    # get what one thread gets.
    def run(out, i):
        out[i] = grasplab.Trial("barrett", "cylinder", seed=2).step(fingers="close", steps=200).joints

    out = [None, None]
    threads = [threading.Thread(target=run, args=(out, i)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    alone = grasplab.Trial("barrett", "cylinder", seed=2).step(fingers="close", steps=200).joints
    np.testing.assert_array_equal(out[0], alone)
    np.testing.assert_array_equal(out[1], alone)
