"""The main job from Python: ``grasplab.bench(...)`` is ``grasplab bench --json`` as a dict."""

import csv
import json
import os
import pathlib
import subprocess

import pytest

import grasplab

ROOT = pathlib.Path(__file__).resolve().parents[2]

# Method (a) on one object with a small planning stage: seconds, and no database or model.
SMALL = dict(objects=["bottle-0.9"], methods=["none"], episodes=4, plan_samples=300, quiet=True)


@pytest.fixture(autouse=True)
def own_cache(tmp_path, monkeypatch):
    """The planned grasps are cached where the test says, not in the user's cache."""
    monkeypatch.setenv("GRASPLAB_CACHE", str(tmp_path / "cache"))


def outcomes(report):
    """The methods' results without their wall times (which no two runs share)."""
    return [{k: v for k, v in m.items() if k != "wall_time"} for m in report["methods"]]


def test_bench_returns_the_main_jobs_report():
    report = grasplab.bench(**SMALL)
    assert {"protocol", "methods", "paired", "time_split", "objects", "settings", "episodes"} <= set(report)
    assert report["protocol"]["name"] == "pose-uncertainty"
    assert report["episodes"] == 4
    (none,) = report["methods"]
    assert none["name"] == "none" and none["episodes"] == 4
    assert len(none["success"]) == 6, "after 0..5 adjustments, the CLI's default"
    assert all(0.0 <= s <= 1.0 for s in none["success"])
    assert report["time_split"]["physics"] > 0.0
    assert report["settings"]["seed"] == 1


def test_the_same_seed_gives_the_same_episodes_whatever_the_thread_count():
    one = grasplab.bench(**SMALL, threads=1)
    two = grasplab.bench(**SMALL, threads=2)
    assert outcomes(one) == outcomes(two)
    other = grasplab.bench(**{**SMALL, "episodes": 12}, seed=2)
    assert other["settings"]["seed"] == 2 and other["episodes"] == 12


def test_out_writes_the_clis_files(tmp_path):
    out = tmp_path / "out"
    report = grasplab.bench(**SMALL, out=str(out))
    for name in ["methods.csv", "episodes.csv", "decisions.csv", "summary.json", "episodes.json", "success.png"]:
        assert (out / name).exists(), name
    with open(out / "episodes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and {r["method"] for r in rows} == {"none"}
    saved = json.loads((out / "summary.json").read_text())
    assert outcomes(saved) == outcomes(report)


def test_bench_is_the_command_lines_main_job():
    cli = ROOT / "target" / "debug" / "grasplab"
    if not cli.exists():
        pytest.skip(f"no CLI build at {cli.relative_to(ROOT)} to compare with (`cargo build` makes one)")
    args = ["bench", "--objects", "bottle-0.9", "--methods", "none", "--episodes", "4", "--plan-samples", "300"]
    printed = subprocess.run(
        [str(cli), *args, "--quiet", "--json"], capture_output=True, text=True, check=True, env=os.environ
    ).stdout
    from_cli = json.loads(printed)
    from_python = grasplab.bench(**SMALL)
    assert outcomes(from_python) == outcomes(from_cli)
    for key in ["protocol", "settings", "paired", "targets", "episodes"]:
        assert from_python[key] == from_cli[key], key


def test_importing_the_speed_script_keeps_bench_callable():
    import grasplab.bench

    report = grasplab.bench(**SMALL)
    assert report["episodes"] == 4


def test_bad_options_raise_errors_that_name_them():
    with pytest.raises(grasplab.GraspLabError, match="unknown method 'sideways'"):
        grasplab.bench(methods=["sideways"], quiet=True)
    with pytest.raises(ValueError, match="scale: unknown 'huge'; known: quick, paper"):
        grasplab.bench(scale="huge")
    with pytest.raises(grasplab.GraspLabError, match="sigma-xy"):
        grasplab.bench(**SMALL, sigma_xy=-1.0)
    with pytest.raises(TypeError, match="episode"):
        grasplab.bench(episode=3)
