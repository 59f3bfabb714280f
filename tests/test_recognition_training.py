"""scripts/train_coil.py: recognition of generated objects end to end, run folder and summary."""

import json
import math

import pytest

from experiments import train_coil
from experiments.training import learn_task
from learner import AgentConfig


@pytest.mark.slow
def test_recognises_every_object_and_writes_the_run_folder(tmp_path):
    out = tmp_path / "run"
    summary = train_coil.main(
        ["--n-objects", "8", "--max-episodes", "200", "--codebook-images", "40"]
        + ["--out", str(out), "--summary", str(tmp_path / "s.json"), "--quiet", "--no-log"]
    )
    assert summary["accuracy"] == 1.0
    assert summary["converged"]
    assert summary["n_classes"] == summary["n_images"] == 8
    # One class can need a leaf of its own, and a leaf serves one label: 8 states at least.
    assert summary["n_states"] >= 8
    assert summary["n_nodes"] > summary["n_states"]
    assert summary["phases"] >= 1
    assert summary["sri"] == 0.0  # one image per class
    cost = summary["greedy_perception_per_decision"]
    assert 1 <= cost["extractions"] <= max(summary["avg_depth"] * summary["n_states"], 1)
    assert cost["pixels"] > 0
    for name in ("config.json", "model.json", "summary.json", "tree.png", "learning_curve.png"):
        assert (out / name).is_file(), name
    assert json.loads((tmp_path / "s.json").read_text())["accuracy"] == 1.0


def test_two_views_per_object_are_scored_and_counted():
    task = train_coil.RecognitionTask(n_objects=3, views=(0, 9))
    config = AgentConfig(max_episodes=150, codebook_images=20, seed=1)
    agent, env, wall = learn_task(task, config)
    summary = train_coil.evaluate(agent, env)
    assert summary["n_images"] == 6
    assert summary["accuracy"] * 6 == pytest.approx(round(summary["accuracy"] * 6))
    assert math.isfinite(summary["sri"]) and summary["sri"] >= 0.0  # eq. 9 is defined here
    assert wall > 0


def test_unknown_method_is_refused(capsys):
    with pytest.raises(SystemExit) as stopped:
        train_coil.main(["--method", "lookup-table", "--n-objects", "2", "--quiet", "--no-log"])
    assert stopped.value.code == 2
    assert "unknown method 'lookup-table'; known methods" in capsys.readouterr().err
