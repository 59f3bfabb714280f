"""Bad input and faults (docs/reliability.md): one line and exit status 2 before any work,
resume that never destroys, a model that refuses another env, faults that keep what they can."""

from __future__ import annotations

import json
import os

import pytest

from experiments import replay, train_coil, train_epuck, train_gridworld
from experiments.training import TrainingRun
from learner import SaccadeTreeAgent

TINY_GRID = ["--max-episodes", "4", "--max-iterations", "3", "--codebook-images", "8", "--quiet"]


def files_under(folder) -> set:
    return {str(path.relative_to(folder)) for path in folder.rglob("*")}


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("not a folder")
    (tmp_path / "empty").mkdir()
    (tmp_path / "wrong").mkdir()
    (tmp_path / "wrong" / "picture.png").write_bytes(b"x")
    return tmp_path


BAD_INPUT = [
    (train_gridworld, ["--radius", "500"], "cannot fit a 128x128 image"),
    (train_gridworld, ["--size", "0"], "size must be"),
    (train_gridworld, ["--goal", "99"], "goal must be a cell number"),
    (train_gridworld, ["--goal", "6"], "obstacle 6 is on the goal"),
    (train_gridworld, ["--seed", "-1"], "seed must be a whole number >= 0"),
    (train_gridworld, ["--max-episode-steps", "0"], "max_episode_steps must be >= 1"),
    (train_gridworld, ["--method", "lookup"], "unknown method 'lookup'"),
    (train_gridworld, ["--out", "afile"], "is a file; give a folder"),
    (train_gridworld, ["--out", "afile/run"], "afile is a file"),
    (train_gridworld, ["--out", "run", "--log", "empty"], "--log empty is a folder"),
    (train_gridworld, ["--resume"], "--resume needs --out"),
    (train_gridworld, ["--log-every", "-1"], "--log-every must be >= 0"),
    (train_epuck, ["--log-jpeg-quality", "0"], "--log-jpeg-quality must lie in 1..100"),
    (train_gridworld, ["--resume", "--out", "nothing"], "nothing to resume"),
    (train_epuck, ["--turn-angle-deg", "-30"], "turn_angle_deg must lie in"),
    (train_epuck, ["--eval-starts", "0"], "eval_starts must be a whole number >= 1"),
    (train_epuck, ["--radius", "500"], "cannot fit a 320x240 image"),
    (train_epuck, ["--summary", "afile/summary.json"], "afile is a file"),
    (train_coil, ["--image-source", "coil"], "needs coil_dir"),
    (train_coil, ["--image-source", "coil", "--coil-dir", "missing"], "does not exist"),
    (train_coil, ["--image-source", "coil", "--coil-dir", "empty"], "is empty"),
    (train_coil, ["--image-source", "coil", "--coil-dir", "wrong"], "no files matching"),
    (train_coil, ["--n-objects", "0"], "n_objects must be"),
    (train_coil, ["--views", "999"], "view must be in 0..71"),
    (replay, ["afile"], "is not an MCAP file"),
    (replay, ["afile", "--video", "missing/out.mp4"], "is not a writable folder"),
]


@pytest.mark.parametrize(
    "module, argv, message", BAD_INPUT, ids=[f"{m.__name__.split('.')[-1]} {' '.join(a)}" for m, a, _ in BAD_INPUT]
)
def test_bad_input_is_one_line_exit_2_and_nothing_written(workdir, capsys, module, argv, message):
    before = files_under(workdir)
    if module is not replay and "--out" not in argv and "--resume" not in argv:
        argv = [*argv, "--out", "run"]
    with pytest.raises(SystemExit) as stopped:
        module.main(argv)
    assert stopped.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0]
    assert files_under(workdir) == before


@pytest.mark.parametrize("module", [train_gridworld, train_coil, train_epuck])
def test_help_lists_the_flags(module, capsys):
    with pytest.raises(SystemExit) as stopped:
        module.main(["--help"])
    assert stopped.value.code == 0 and "--log-jpeg-quality" in capsys.readouterr().out


def tiny_gridworld(out, *extra):
    return train_gridworld.main(["--out", str(out), "--no-log", *TINY_GRID, *extra])


def test_a_finished_run_is_left_untouched(workdir, capsys):
    tiny_gridworld(workdir / "run")
    before = {name: (workdir / "run" / name).read_bytes() for name in ("model.json", "summary.json")}
    with pytest.raises(SystemExit) as stopped:
        tiny_gridworld(workdir / "run", "--resume")
    assert stopped.value.code == 2
    assert "already finished" in capsys.readouterr().err
    assert before == {name: (workdir / "run" / name).read_bytes() for name in before}


def interrupt_after(monkeypatch, iterations: int):
    """Make the run stop (as a kill would) right after its ``iterations``-th checkpoint."""
    original, calls = TrainingRun.save_checkpoint, []

    def save_then_stop(self, agent):
        original(self, agent)
        calls.append(1)
        if len(calls) == iterations:
            raise KeyboardInterrupt

    monkeypatch.setattr(TrainingRun, "save_checkpoint", save_then_stop)


def test_resume_refuses_a_contradicting_flag_and_ends_identical(workdir, capsys, monkeypatch):
    whole = tiny_gridworld(workdir / "whole", "--seed", "3")
    with monkeypatch.context() as patch:
        interrupt_after(patch, 1)
        with pytest.raises(KeyboardInterrupt):
            tiny_gridworld(workdir / "cut", "--seed", "3")
    assert not (workdir / "cut" / "summary.json").exists()
    with pytest.raises(SystemExit) as stopped:
        tiny_gridworld(workdir / "cut", "--resume", "--seed", "4")
    assert stopped.value.code == 2
    assert "--seed 4 contradicts the run's saved seed = 3" in capsys.readouterr().err
    resumed = train_gridworld.main(["--out", str(workdir / "cut"), "--resume", "--quiet", "--no-log"])
    models = [json.loads((workdir / run / "model.json").read_text()) for run in ("whole", "cut")]
    assert models[0]["tree"] == models[1]["tree"] and models[0]["q_table"] == models[1]["q_table"]
    assert resumed["n_states"] == whole["n_states"]


def test_a_model_refuses_another_env_naming_both(workdir):
    tiny_gridworld(workdir / "grid")
    agent = SaccadeTreeAgent.load(workdir / "grid" / "model.json")
    recognition = train_coil.RecognitionTask(n_objects=3).make_env()
    with pytest.raises(ValueError, match=r"learned on 4 actions .*this env has 3: \('class 0'"):
        agent.check_env(recognition)
    with pytest.raises(ValueError, match="learned on 4 actions"):
        agent.learn(recognition)


def test_a_deleted_run_folder_stops_the_run_and_keeps_the_checkpoint(workdir, monkeypatch):
    original = TrainingRun.save_checkpoint

    def delete_then_save(self, agent):
        for path in sorted(self.run.path.rglob("*"), reverse=True):
            path.unlink() if path.is_file() else path.rmdir()
        self.run.path.rmdir()
        original(self, agent)

    monkeypatch.setattr(TrainingRun, "save_checkpoint", delete_then_save)
    with pytest.raises(SystemExit, match="was deleted during the run") as stopped:
        tiny_gridworld(workdir / "run")
    assert stopped.value.code != 0
    SaccadeTreeAgent.load(workdir / "run" / "checkpoint.json")  # kept, and readable
    assert json.loads((workdir / "run" / "config.json").read_text())["task"]["size"] == 4


def test_a_full_disk_stops_the_run_and_keeps_the_last_checkpoint(workdir, monkeypatch):
    original, calls = SaccadeTreeAgent.save, []

    def save_until_full(self, path):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(28, os.strerror(28))
        original(self, path)

    monkeypatch.setattr(SaccadeTreeAgent, "save", save_until_full)
    with pytest.raises(SystemExit, match="cannot write the checkpoint .*No space left") as stopped:
        tiny_gridworld(workdir / "run")
    assert stopped.value.code != 0
    kept = SaccadeTreeAgent.load(workdir / "run" / "checkpoint.json")
    assert len([r for r in kept.curve_ if r["kind"] == "policy"]) >= 1


def test_a_deleted_log_stops_the_run_and_keeps_the_checkpoint(workdir, monkeypatch):
    original = TrainingRun.save_checkpoint

    def delete_log_then_save(self, agent):
        os.remove(self.recorder.path)
        original(self, agent)

    monkeypatch.setattr(TrainingRun, "save_checkpoint", delete_log_then_save)
    with pytest.raises(SystemExit, match=r"the log .*log.mcap was deleted during the run"):
        train_gridworld.main(["--out", str(workdir / "run"), *TINY_GRID])
    SaccadeTreeAgent.load(workdir / "run" / "checkpoint.json")


def test_a_run_stopped_after_learning_only_evaluates_again(workdir):
    first = tiny_gridworld(workdir / "run")
    (workdir / "run" / "summary.json").unlink()  # as if killed while evaluating
    again = train_gridworld.main(["--out", str(workdir / "run"), "--resume", "--quiet", "--no-log"])
    assert again["phases"] == first["phases"] and again["n_states"] == first["n_states"]
