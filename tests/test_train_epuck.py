"""The main job, CI-sized: run folder, MCAP log that pymcap-cli accepts, and --resume after SIGKILL."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from PIL import Image

from experiments.plots import MAX_PIXELS
from experiments.replay import sizes
from learner import SaccadeTreeAgent
from recording import read_run
from sim.arena import ARENA_SIZE

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "scripts" / "train_epuck.py"
TINY = [
    "--max-episodes", "3", "--max-iterations", "3", "--max-episode-steps", "15",
    "--eval-starts", "2", "--phase-eval-starts", "2", "--codebook-images", "15", "--quiet",
    "--seed", "4",
    # split whenever any TD-error variance shows, so that no run finishes before its last iteration
    # (read by the incremental tree only: fitted trees, the defaults, run every iteration anyway)
    "--mem-threshold", "2", "--aliasing-threshold", "0",
]


def run_script(*arguments, timeout=240):
    return subprocess.run(
        [sys.executable, str(SCRIPT), *TINY, *arguments],
        capture_output=True, text=True, timeout=timeout, check=True, cwd=ROOT,
    )


@pytest.fixture(scope="module")
def whole_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("epuck") / "run"
    done = run_script("--out", str(out), "--log-every", "1")
    (out.parent / "stdout.txt").write_text(done.stdout)
    return out


@pytest.mark.slow
def test_run_folder_holds_everything(whole_run):
    for name in ("config.json", "checkpoint.json", "model.json", "summary.json", "tree.png",
                 "tree.html", "scanpaths.png", "learning_curve.png", "log.mcap"):
        assert (whole_run / name).is_file(), name
    summary = json.loads((whole_run / "summary.json").read_text())
    for key in ("success_rate", "collision_rate", "random_success_rate", "n_states", "avg_depth",
                "training_seconds", "kept_phase", "empty_word_fraction"):
        assert key in summary
    with Image.open(whole_run / "tree.png") as picture:
        assert max(picture.size) <= MAX_PIXELS
    # The log's size, stored and printed.
    assert summary["log_bytes"] == (whole_run / "log.mcap").stat().st_size > 0
    assert summary["log_bytes_per_decision"] == pytest.approx(summary["log_bytes"] / summary["decisions"])
    printed = (whole_run.parent / "stdout.txt").read_text()
    assert f"log: {summary['log_bytes'] / 1e6:.1f} MB ({summary['log_bytes_per_decision']:.0f} bytes/decision)" in printed
    agent = SaccadeTreeAgent.load(whole_run / "model.json")
    policy = [r for r in agent.curve_ if r["kind"] == "policy"]
    assert policy and all(0.0 <= r["greedy_success"] <= 1.0 for r in policy)
    assert summary["kept_phase"] in [r["phase"] for r in policy]
    final = SaccadeTreeAgent.load(whole_run / summary["final_model"]["file"])  # kept or not
    assert final.curve_[-1]["phase"] == summary["final_model"]["phase"] == agent.curve_[-1]["phase"]
    assert summary["empty_word_fraction"] == 0.0  # the default colour words are never EMPTY


@pytest.mark.slow
def test_eval_script_rolls_out_on_the_training_task(whole_run, tmp_path):
    summary = tmp_path / "eval.json"
    done = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "eval_epuck.py"), "--model", str(whole_run / "model.json"),
         "--starts", "2", "--seed", "1000", "--summary", str(summary)],
        capture_output=True, text=True, timeout=240, check=True, cwd=ROOT,
    )
    assert "at most 15 steps" in done.stdout  # TINY's --max-episode-steps, not the env's 100
    result = json.loads(summary.read_text())
    assert result["starts"] == 2
    for figures in (result, result["random"]):
        assert figures["success_rate"] + figures["collision_rate"] + figures["timeout_rate"] == 1.0


@pytest.mark.slow
def test_log_passes_pymcap_doctor_and_poses_follow_the_simulator(whole_run, pymcap_cli):
    log = whole_run / "log.mcap"
    assert subprocess.run([pymcap_cli, "doctor", str(log)], capture_output=True).returncode == 0
    run = read_run(log)
    steps, poses = run.messages("/agent/step"), run.messages("/tf")
    assert steps and len(poses) == len(steps)
    assert all(p.child_frame_id == "epuck" for p in poses)
    # every pose lies inside the arena, and the robot moved
    half = ARENA_SIZE / 2
    assert all(abs(p.translation.x) < half and abs(p.translation.y) < half for p in poses)
    assert len({(round(p.translation.x, 4), round(p.translation.y, 4)) for p in poses}) > 1
    ends = run.messages("/metrics/phase")
    phases = [m for m in ends if m["phase_kind"] == "policy"]
    assert phases and all(m["greedy_success"] is not None for m in phases)
    # Every decision recorded in full has its image; the training episodes' are counted.
    training = [m for m in steps if m["phase_kind"] != "evaluation"]
    assert ends[-1]["recorded_decisions"] <= ends[-1]["decisions"]
    assert 0 < ends[-1]["recorded_decisions"] <= len(training)
    tree = run.messages("/learner/tree")[-1]
    assert tree == json.loads(json.dumps(SaccadeTreeAgent.load(whole_run / "model.json").tree_.to_dict()))


def test_replay_sizes_give_each_topics_bytes_per_recorded_decision(whole_run):
    run = read_run(whole_run / "log.mcap")
    images = zip(run["/camera/image"], run.sizes["/camera/image"], strict=True)
    assert all(size > len(logged.message.data) > 1000 for logged, size in images)  # JPEGs
    table = sizes(run).splitlines()
    header, rows = table[1].split(), [line.split() for line in table[2:]]
    assert len(rows) == len(run.messages("/metrics/phase"))
    column = header.index("image")
    recorded = [row for row in rows if row[column] != "-"]
    assert recorded and all(int(row[column]) > 1000 for row in recorded)
    assert all(0 < float(row[2]) <= 1 for row in recorded)


@pytest.mark.slow
def test_the_timeline_stamps_every_iteration_and_the_curves_command_draws_it(whole_run, tmp_path):
    from experiments import curves_epuck

    agent = SaccadeTreeAgent.load(whole_run / "model.json")
    summary = json.loads((whole_run / "summary.json").read_text())
    timeline = json.loads((whole_run / "timeline.json").read_text())
    policy = [r["phase"] for r in agent.curve_ if r["kind"] == "policy"]
    assert [entry["phase"] for entry in timeline] == policy  # one stamp an iteration, at its end
    assert timeline[-1]["decisions"] == summary["decisions"]
    seconds = [entry["seconds"] for entry in timeline]
    assert 0 < seconds[0] <= seconds[-1] <= summary["training_seconds"] and seconds == sorted(seconds)
    # the tree's curve: env steps = the codebook's walk + the decisions so far
    curve = curves_epuck.tree_curve(whole_run)
    assert curve[-1]["steps"] == agent.config.codebook_images + summary["decisions"]
    assert [p["validation_success"] for p in curve] == [
        r["greedy_success"] for r in agent.curve_ if r["kind"] == "policy"]
    ppo = tmp_path / "ppo"
    ppo.mkdir()
    (ppo / "curve.json").write_text(json.dumps([
        {"steps": 1000, "seconds": 10.0, "validation_success": 0.4},
        {"steps": 2000, "seconds": 20.0, "validation_success": 0.85},
        {"steps": 3000, "seconds": 30.0, "validation_success": 0.8},
    ]))
    out = tmp_path / "img" / "curves.png"
    result = curves_epuck.main(["--tree", str(whole_run), "--ppo", str(ppo), str(ppo), "--out", str(out)])
    assert out.is_file() and json.loads(out.with_suffix(".json").read_text())["reaching"] == result["reaching"]
    reached = {(r["learner"], r["threshold"]): r for r in result["reaching"]}
    assert reached["PPO", 0.5]["steps"] == [2000, 2000] and reached["PPO", 0.8]["seconds"] == [20.0, 20.0]
    assert reached["PPO", 0.9]["steps"] == [None, None]  # never reached: the table says so


def test_resume_after_sigkill_gives_the_uninterrupted_model(whole_run, tmp_path):
    out = tmp_path / "killed"
    process = subprocess.Popen(
        [sys.executable, str(SCRIPT), *TINY, "--out", str(out), "--no-log"], cwd=ROOT,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    checkpoint = out / "checkpoint.json"
    deadline = time.time() + 240
    while time.time() < deadline and process.poll() is None:
        if checkpoint.exists() and json.loads(checkpoint.read_text())["progress"]["call_iteration"] == 1:
            break
        time.sleep(0.01)
    process.send_signal(signal.SIGKILL)
    process.wait()
    # killed mid-run: the checkpoint is of an unfinished call (iteration 1, or 2 at the latest)
    assert json.loads(checkpoint.read_text())["progress"]["call_iteration"] in (1, 2)
    run_script("--out", str(out), "--resume", "--no-log")
    resumed = json.loads((out / "model.json").read_text())
    whole = json.loads((whole_run / "model.json").read_text())
    for key in ("tree", "q_table", "codebook"):
        assert resumed[key] == whole[key], key
    stamped = [entry["phase"] for entry in json.loads((out / "timeline.json").read_text())]
    assert stamped == [entry["phase"] for entry in json.loads((whole_run / "timeline.json").read_text())]


def test_keep_turning_diagnostic_repeats_a_turn_instead_of_undoing_it():
    from experiments.epuck import KeepTurning, ends_in_turn_cycle

    class Dithering:  # a greedy policy stuck in the two-step cycle
        def begin_episode(self):
            self.actions = iter([0, 1, 0, 1, 2, 1, 0])

        def act(self, observation):
            return next(self.actions)

    policy = KeepTurning(Dithering())
    policy.begin_episode()
    assert [policy.act(None) for _ in range(7)] == [0, 0, 0, 0, 2, 1, 1]
    assert ends_in_turn_cycle([2, 0, 1, 0, 1, 0, 1, 0, 1], length=8)
    assert not ends_in_turn_cycle([0, 1, 0, 1, 2, 1, 0, 1, 0], length=8)
    assert not ends_in_turn_cycle([0, 1], length=8)


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--eval-starts", "0"], "eval_starts"),
        (["--radius", "500"], "radius 500 cannot fit"),
        (["--turn-angle-deg", "-30"], "turn_angle_deg"),
        (["--step-reward", "0.5"], "step_reward"),
    ],
)
def test_bad_task_settings_fail_before_any_work(tmp_path, flags, message):
    out = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, str(SCRIPT), *flags, "--out", str(out), "--quiet"],
        capture_output=True, text=True, timeout=120, cwd=ROOT,
    )
    assert done.returncode != 0 and message in done.stderr
    assert "Traceback" not in done.stderr and not out.exists()
