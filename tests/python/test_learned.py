"""Quality, the stability model and the experience database from Python."""

import json

import numpy as np
import pytest

import grasplab


def closed_trial(seed=1):
    trial = grasplab.Trial("barrett", "cylinder", seed=seed)
    x, y, z = trial.view().palm_pose[:3]
    trial.step(palm=[x, y, z - 0.03], steps=60)
    trial.step(fingers="close", steps=240)
    return trial


def test_quality_of_an_opposed_pair_and_of_three_fingers():
    # Two antipodal contacts on a unit sphere with friction: no force closure in 6-D (no
    # torque about their axis) with point contacts; soft fingers close it.
    points = [[1, 0, 0], [-1, 0, 0]]
    normals = [[-1, 0, 0], [1, 0, 0]]
    point = grasplab.quality(points, normals, [0, 0, 0], 1.0)
    soft = grasplab.quality(points, normals, [0, 0, 0], 1.0, soft_finger=True, patch_radius=0.2)
    assert not point["force_closure"] and point["epsilon"] == 0.0
    assert soft["force_closure"] and soft["epsilon"] > 0.0
    a = np.linspace(0, 2 * np.pi, 4)[:3]
    ring = np.stack([np.cos(a), np.sin(a), np.zeros(3)], axis=1)
    three = grasplab.quality(ring, -ring, [0, 0, 0], 1.0, friction=0.8, soft_finger=True)
    assert three["force_closure"] and three["volume"] > 0.0


def test_quality_refuses_bad_contacts_naming_them():
    with pytest.raises(grasplab.GraspLabError, match="normals"):
        grasplab.quality([[1, 0, 0]], [], [0, 0, 0], 1.0)
    with pytest.raises(grasplab.GraspLabError, match=r"contacts\[0\]\.normal"):
        grasplab.quality([[1, 0, 0]], [[0, 0, 0]], [0, 0, 0], 1.0)
    with pytest.raises(grasplab.GraspLabError, match="max_radius"):
        grasplab.quality([[1, 0, 0]], [[-1, 0, 0]], [0, 0, 0], 0.0)


def test_a_closed_trial_has_a_quality_and_an_open_one_none():
    assert grasplab.Trial("barrett", "cylinder", seed=1).quality() is None
    q = closed_trial().quality()
    assert q is not None and q["wrenches"] > 0 and q["epsilon"] >= 0.0


def write_model(path, features, sv, coefficient, rho, gamma):
    n = len(features)
    model = {
        "format": "grasplab-stability-svm",
        "version": 1,
        "hand": "barrett",
        "features": features,
        "scaler": {"mean": [0.0] * n, "std": [1000.0] * n},
        "svm": {"gamma": gamma, "c": 1.0, "dim": n, "support_vectors": [sv],
                "coefficients": [coefficient], "rho": rho},
        "filter": {"filter": {"kind": "mean", "window": 3}, "threshold": 0.6},
        "trained_on": 1,
    }
    path.write_text(json.dumps(model))


def test_stability_model_decides_on_a_trial_as_its_formula_says(tmp_path):
    features = grasplab.stability_features("barrett")
    assert features[0] == "palm_m00" and features[-1].startswith("q_")
    sv = [0.5] * len(features)
    write_model(tmp_path / "m.json", features, sv, 2.0, 0.25, 0.01)
    model = grasplab.StabilityModel.load(tmp_path / "m.json")
    assert model.hand == "barrett" and model.features == features
    trial = closed_trial()
    x = model.features_of(trial)
    assert x.shape == (len(features),) and x[: 6 * 4 : 6].max() > 0  # some pad's m00
    scaled = x / 1000.0
    want = 2.0 * np.exp(-0.01 * np.sum((np.array(sv) - scaled) ** 2)) - 0.25
    assert model.decision(trial) == pytest.approx(want, rel=1e-9)
    assert model.decision(list(x)) == pytest.approx(want, rel=1e-9)
    with pytest.raises(grasplab.GraspLabError, match="features"):
        model.decision([1.0, 2.0])
    with pytest.raises(grasplab.GraspLabError, match="hand"):
        model.decision(grasplab.Trial("parallel-jaw", "box"))


def test_a_broken_model_file_is_refused_naming_the_key(tmp_path):
    features = grasplab.stability_features("barrett")
    write_model(tmp_path / "m.json", features, [0.0] * (len(features) - 1), 1.0, 0.0, 0.1)
    with pytest.raises(grasplab.GraspLabError, match=r"m\.json.*svm"):
        grasplab.StabilityModel.load(tmp_path / "m.json")


@pytest.fixture(scope="module")
def experience(tmp_path_factory):
    path = tmp_path_factory.mktemp("db") / "experience.sqlite"
    return grasplab.Experience.build(path, hand="barrett", objects=["mug-m", "bottle-m"], samples=150, seed=1), path


def test_an_experience_built_from_python_opens_again(experience):
    built, path = experience
    assert len(built) > 0 and built.hand == "barrett"
    again = grasplab.Experience.open(path)
    assert len(again) == len(built)
    np.testing.assert_array_equal(again.epsilon, built.epsilon)
    assert (built.epsilon >= 0.1).all()  # the planner keeps grasps above its threshold


def test_knn_finds_a_database_grasp_at_distance_zero(experience):
    db, _ = experience
    g = db.grasp(3)
    hits = db.knn(g["contacts"], g["dofs"], k=3)
    assert len(hits) == 3 and hits[0][0] == 3 and hits[0][2] == pytest.approx(0.0, abs=1e-3)
    assert [h[2] for h in hits] == sorted(h[2] for h in hits)
    with pytest.raises(grasplab.GraspLabError, match="dofs"):
        db.knn(g["contacts"], [], k=3)


def test_adjust_leads_a_trial_grasp_to_a_neighbour(experience):
    db, _ = experience
    a = db.adjust(closed_trial(seed=2), seed=1)
    assert a["goal"].shape == (7,) and a["dofs"].shape == (1,)
    assert a["neighbour"] is None or 0 <= a["neighbour"] < len(db)
    assert a["distance"] <= a["neighbour_distance"] + 1e-6
    with pytest.raises(grasplab.GraspLabError, match="hand"):
        db.adjust(grasplab.Trial("parallel-jaw", "box"))
