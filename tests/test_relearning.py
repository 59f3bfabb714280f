"""Learning on in a changed room: a trained model continued there (``train_epuck.py --from``),
its kept experience carried, what its tree kept, pruned and grew, and PPO fine-tuned."""

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from learner import SaccadeTreeAgent
from learner.fitted import Experience
from learner.tree import HistoryTest, SaccadeTest, SaccadeTree, tree_changes

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "scripts" / "train_epuck.py"
TINY = ["--max-episodes", "3", "--max-iterations", "2", "--max-episode-steps", "12", "--eval-starts", "2",
        "--phase-eval-starts", "2", "--codebook-images", "15", "--quiet"]
HAVE_SB3 = importlib.util.find_spec("stable_baselines3") is not None


def train(*arguments, check=True):
    return subprocess.run([sys.executable, str(SCRIPT), *TINY, *arguments], capture_output=True, text=True,
                          timeout=300, check=check, cwd=ROOT)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("relearn") / "base"
    train("--seed", "3", "--workers", "1", "--no-log", "--out", str(out))
    return out


@pytest.fixture(scope="module")
def continued(trained):
    out = trained.parent / "north_west"
    done = train("--from", str(trained / "model.json"), "--variant", "GoalNorthWest", "--workers", "1",
                 "--log-every", "1", "--out", str(out))
    (out / "stdout.txt").write_text(done.stdout)
    return out


def experience(decisions: int, n_tests: int = 3) -> Experience:
    kept = Experience(n_tests, 100)
    rows = np.arange((decisions + 1) * n_tests).reshape(-1, n_tests) % 7
    kept.add(rows, [i % 2 for i in range(decisions)], [0.0] * (decisions - 1) + [1.0], False)
    return kept


def test_an_experience_file_reads_back_the_same_decisions_and_a_corrupt_one_is_named(tmp_path):
    kept = experience(5)
    path = kept.save(tmp_path / "experience.json")
    again = Experience.load(path)
    for name in ("rows", "next_rows", "actions", "rewards", "terminated", "last"):
        assert np.array_equal(getattr(again, name), getattr(kept, name)), name
    assert len(again.with_capacity(3)) == 3 and np.array_equal(again.with_capacity(3).rows, kept.rows[-3:])
    path.write_text('{"format": "something else"}')
    with pytest.raises(ValueError, match="experience.json is not a readable experience"):
        Experience.load(path)


def test_the_tree_changes_name_what_was_kept_pruned_and_grown():
    before, after = SaccadeTree(), SaccadeTree()
    for tree in (before, after):
        tree.split(tree.root, HistoryTest(1, "action"), {0: 1, 1: 1, 2: 1})
    old_kids, new_kids = (list(t.nodes[t.root].children.values()) for t in (before, after))
    before.split(old_kids[0], SaccadeTest(10, 10), {0: 1, 1: 1})  # kept: the same test on the same path
    after.split(new_kids[0], SaccadeTest(10, 10), {0: 1, 1: 1})
    before.split(old_kids[1], SaccadeTest(20, 20), {0: 1, 1: 1})  # pruned: a leaf in the new tree
    after.split(new_kids[2], SaccadeTest(30, 30), {0: 1, 1: 1, 2: 1})  # grown below an old leaf
    changes = tree_changes(before, after)
    assert changes.to_dict() == {"kept_leaves": 2, "tests_kept": 2, "tests_new": 1, "pruned_subtrees": 1,
                                 "pruned_leaves": 2, "regrown_subtrees": 2, "regrown_leaves": 4}
    assert changes.pruned == (old_kids[1],) and changes.regrown == (new_kids[1], new_kids[2])
    assert tree_changes(before, before).to_dict()["kept_leaves"] == before.n_leaves
    assert not tree_changes(before, before).new


def test_learning_on_refuses_an_experience_it_cannot_read(trained):
    agent = SaccadeTreeAgent.load(trained / "model.json")
    with pytest.raises(ValueError, match="reads 3 tests a decision, this model's grid"):
        agent._new_experience(experience(4))
    with pytest.raises(ValueError, match="keeps no experience"):
        SaccadeTreeAgent(tree_fitting="incremental")._new_experience(experience(4))


@pytest.mark.slow
def test_a_model_learns_on_in_a_changed_room_from_its_tree_values_and_experience(trained, continued):
    base = json.loads((trained / "summary.json").read_text())
    config = json.loads((continued / "config.json").read_text())
    origin = config["from"]
    kept = Experience.load(trained / "experience.json")
    assert origin["model"] == str(trained / "model.json") and origin["experience_decisions"] == len(kept) > 0
    assert len(kept) == base["decisions"]  # every decision of the run, under the capacity
    assert config["room"] == {"goal_corner": "north-west"} and 0 <= origin["validation_success"] <= 1
    summary = json.loads((continued / "summary.json").read_text())
    before = SaccadeTreeAgent.load(trained / "model.json")
    after = SaccadeTreeAgent.load(continued / "model.json")
    assert after.codebook_.to_dict() == before.codebook_.to_dict()  # the same words
    assert after.curve_[:len(before.curve_)] == before.curve_  # the model's own history goes on
    own = after.curve_[origin["phases"]:]
    assert summary["decisions"] == sum(r["steps"] for r in own) == summary["env_steps"]  # no codebook walk
    timeline = json.loads((continued / "timeline.json").read_text())
    assert timeline[-1]["decisions"] == summary["decisions"]
    assert summary["variant"] == "GoalNorthWest" and 0 <= summary["training_room_success_rate"] <= 1
    assert summary["tree_changes"] == tree_changes(before.tree_, after.tree_).to_dict()
    assert "purple outline: grown since the model it learned on from" in (continued / "tree.html").read_text()
    printed = (continued / "stdout.txt").read_text()
    assert "in this room before relearning" in printed and "in the training room after it" in printed
    # the curves command starts the run's own curve at 0 steps, at the model's success there
    from experiments import curves_epuck

    curve = curves_epuck.tree_curve(continued)
    assert curve[0] == {"steps": 0, "seconds": 0.0, "validation_success": origin["validation_success"]}
    assert curve[-1]["steps"] == summary["decisions"] and curves_epuck.tree_kind(continued) == "saccade tree, learning on"


@pytest.mark.slow
def test_learning_on_keeps_the_models_settings_and_its_room_on_resume(trained, continued, tmp_path):
    done = train("--from", str(trained / "model.json"), "--seed", "9", "--out", str(tmp_path / "r"), "--no-log",
                 check=False)
    assert done.returncode == 2 and "--seed cannot change when learning goes on from a model" in done.stderr
    assert not (tmp_path / "r").exists()  # refused before any work
    unfinished = tmp_path / "unfinished"
    shutil.copytree(continued, unfinished)
    (unfinished / "summary.json").unlink()
    done = train("--out", str(unfinished), "--resume", "--variant", "Dim", "--no-log", check=False)
    assert done.returncode == 2 and "the run's saved room is" in done.stderr
    done = train("--out", str(unfinished), "--resume", "--from", str(unfinished / "model.json"), "--no-log",
                 check=False)
    assert done.returncode == 2 and "is not the model the run in" in done.stderr


@pytest.mark.slow
def test_the_relearning_log_holds_the_changed_room_and_replay_draws_it(continued, tmp_path):
    from experiments import replay
    from recording import read_run

    run = read_run(continued / "log.mcap")
    config = run.metadata["config"]
    assert json.loads(config["room"]) == {"goal_corner": "north-west"}
    assert json.loads(config["from"])["phases"] > 0
    (goal,) = [entity for entity in run.messages("/arena")[0].entities if entity.id == "goal"]
    centre = goal.cubes[0].pose.position
    assert centre.x < 0 < centre.y  # the goal in the north-west corner, as Foxglove's 3D panel shows it
    paths = replay.recorded_paths(run)
    assert paths and min(key[0] for key in paths) >= json.loads(config["from"])["phases"]  # this run's phases
    out = tmp_path / "map.png"
    assert replay.main([str(continued / "log.mcap"), "--map", str(out)]) == 0 and out.stat().st_size > 10_000


def test_the_variations_picture_has_a_row_a_room_each_showing_its_change():
    from experiments.epuck_pictures import ROW_HEIGHT, room_row

    training, moved = room_row("training room", {}, "photos"), room_row("GoalNorthWest", {"goal_corner": "north-west"}, "photos")
    assert training.shape == moved.shape and training.shape[0] == ROW_HEIGHT and training.shape[1] > 3 * ROW_HEIGHT
    assert np.abs(training.astype(int) - moved.astype(int)).mean() > 1  # the goal moved shows


@pytest.mark.slow
@pytest.mark.skipif(not HAVE_SB3, reason='stable-baselines3 is not installed (pip install -e ".[sb3]")')
def test_ppo_is_fine_tuned_from_its_saved_model_in_a_changed_room(tmp_path):
    from experiments import curves_epuck, epuck_baselines

    flags = ["--method", "ppo", "--starts", "2", "--validation-starts", "2", "--checkpoint-every", "128",
             "--n-envs", "2", "--n-steps", "64", "--batch-size", "64", "--n-epochs", "1", "--steps", "128"]
    epuck_baselines.main([*flags, "--save", str(tmp_path / "base")])
    (result,) = epuck_baselines.main([*flags, "--from", str(tmp_path / "base" / "model.zip"),
                                      "--variant", "GoalNorthWest", "--save", str(tmp_path / "tuned")])
    assert result["from"] == str(tmp_path / "base" / "model.zip") and result["room"] == {"goal_corner": "north-west"}
    assert [p["steps"] for p in result["validation_curve"]] == [0, 128]  # the saved model first
    assert result["validation_curve"][0]["seconds"] == 0.0 and result["training_room_success_rate"] is not None
    assert curves_epuck.ppo_kind(tmp_path / "tuned") == "PPO, fine-tuned"
    with pytest.raises(SystemExit):
        epuck_baselines.main(["--method", "pose", "--from", str(tmp_path / "base" / "model.zip")])


@pytest.mark.slow
def test_the_zero_shot_table_evaluates_each_model_once_a_room_and_gives_each_seed(trained, tmp_path):
    from experiments import zero_shot_epuck

    flags = ["--tree", str(trained / "model.json"), "--variants", "Dim,RedBox", "--starts", "2", "--out", str(tmp_path)]
    table = zero_shot_epuck.main(flags)
    assert list(table) == ["Dim", "RedBox"]
    dim = table["Dim"]["saccade tree"]
    saved = json.loads((tmp_path / "base_Dim.json").read_text())
    assert dim["seeds"] == [saved["changed_room"]["success_rate"]] and dim["interval_95"] == [dim["mean"]] * 2
    assert dim["drop"] == pytest.approx(saved["training_room"]["success_rate"] - dim["mean"])
    written = (tmp_path / "base_Dim.json").stat().st_mtime_ns
    assert zero_shot_epuck.main(flags) == table and (tmp_path / "base_Dim.json").stat().st_mtime_ns == written
    assert "| appearance-easy | Dim |" in (tmp_path / "table.md").read_text()
    with pytest.raises(SystemExit):  # the saved evaluations are of 2 starts
        zero_shot_epuck.main([*flags[:-4], "--starts", "3", "--out", str(tmp_path)])


@pytest.mark.slow
def test_draw_tree_outlines_what_grew_since_the_model_a_run_learned_on_from(trained, continued, tmp_path):
    from experiments import draw_tree

    assert draw_tree.main([str(continued / "model.json"), "--no-frames", "--out", str(tmp_path / "a")]) == 0
    assert "purple outline: grown since" in (tmp_path / "a" / "tree.html").read_text()
    assert draw_tree.main([str(trained / "model.json"), "--no-frames", "--out", str(tmp_path / "b")]) == 0
    assert "purple outline" not in (tmp_path / "b" / "tree.html").read_text()  # a model learned anew
    assert draw_tree.main([str(trained / "model.json"), "--no-frames", "--before", str(trained / "model.json"),
                           "--out", str(tmp_path / "c")]) == 0
    assert '"new":true' not in (tmp_path / "c" / "tree.html").read_text()  # nothing grew since itself
