"""scripts/audit_epuck.py, CI-sized: every figure of the report, the bound policy's history,
a saved oracle, bad input, and that the pose reaches only the report, never the learner."""

import json
import math
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path

import gymnasium
import numpy as np
import pytest

from experiments import audit_epuck
from experiments.epuck import EpuckTask, rates, training_task
from learner import SaccadeTreeAgent
from learner.evaluation import greedy_rollout
from learner.jsonable import to_jsonable
from learner.qtable import QTable
from learner.tabular import TabularQAgent

ROOT = Path(__file__).resolve().parent.parent
TINY = [
    "--max-episodes", "3", "--max-iterations", "2", "--max-episode-steps", "12",
    "--eval-starts", "1", "--phase-eval-starts", "0", "--codebook-images", "10",
    "--no-log", "--quiet", "--seed", "4", "--mem-threshold", "2", "--aliasing-threshold", "0",
]  # fmt: skip
AUDIT = ["--starts", "2", "--oracle-episodes", "3"]


@pytest.fixture(scope="module")
def model(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("audit") / "run"
    subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "train_epuck.py"), *TINY, "--out", str(out)],
        capture_output=True, text=True, timeout=240, check=True, cwd=ROOT,
    )  # fmt: skip
    return out / "model.json"


@pytest.fixture(scope="module")
def audited(model, tmp_path_factory):
    """One audit with an oracle trained on demand and saved: (figures, stdout, folder)."""
    folder = tmp_path_factory.mktemp("audited")
    command = [sys.executable, str(ROOT / "scripts" / "audit_epuck.py"), "--model", str(model)]
    done = subprocess.run(
        [*command, *AUDIT, "--save-oracle", str(folder / "oracle.json"),
         "--summary", str(folder / "audit.json")],
        capture_output=True, text=True, timeout=240, check=True, cwd=ROOT,
    )  # fmt: skip
    return json.loads((folder / "audit.json").read_text()), done.stdout, folder


def test_report_has_every_figure(audited):
    figures, stdout, _ = audited
    for line in ("agreement with the oracle:", "purity (visit-weighted): leaves", "below 0.6:",
                 "busiest leaves:", "forward: the oracle", "oracle: pose-tabular Q"):  # fmt: skip
        assert line in stdout, line
    bound = [line for line in stdout.splitlines() if line.startswith("partition bound:")]
    assert len(bound) == 1 and "collisions" in bound[0] and "the model" in bound[0]
    assert figures["decisions"] >= figures["starts"] == 2
    assert set(figures["purity"]) == {
        "leaf", "one_state", "previous_action", "position_cell", "heading_sector"
    }  # fmt: skip
    shares = [figures["agreement"], figures["low_purity_share"], figures["oracle_unseen_share"],
              *figures["purity"].values(), *figures["forward_share"].values(),
              *figures["partition_bound"].values(), *figures["model"].values()]  # fmt: skip
    assert all(0.0 <= share <= 1.0 for share in shares)
    # a coarser grouping is never purer: one state <= any grouping
    assert all(figures["purity"]["one_state"] <= value for value in figures["purity"].values())
    busiest = figures["busiest_leaves"]
    assert 1 <= len(busiest) <= audit_epuck.BUSIEST and busiest[0]["visits"] <= figures["decisions"]
    assert all(0.0 <= leaf["purity"] <= 1.0 and leaf["x_std"] >= 0 for leaf in busiest)


def test_summary_round_trips_and_a_saved_oracle_gives_the_same_audit(audited, model):
    figures, _, folder = audited
    again = audit_epuck.main(["--model", str(model), *AUDIT, "--oracle", str(folder / "oracle.json")])
    assert json.loads(json.dumps(to_jsonable(again)))["oracle"]["file"] == str(folder / "oracle.json")
    for key in ("agreement", "purity", "busiest_leaves", "partition_bound", "model", "forward_share"):
        assert to_jsonable(again[key]) == figures[key], key


def test_bound_policy_history_records_the_actions_it_took(model):
    agent = SaccadeTreeAgent.load(model)
    env = training_task(model).make_env()
    # every leaf takes an action other than the model's greedy one
    other = {leaf: (agent.q_table_.greedy(leaf) + 1) % 3 for leaf in agent.tree_.leaves()}
    recorded = []

    class Watched(audit_epuck.LeafPolicy):
        def act(self, observation):
            action = super().act(observation)
            recorded.append(self.agent.history.action(1))  # the last action the history holds
            return action

    policy = Watched(agent, other)
    rollout = greedy_rollout(policy, env, seed=1000, max_steps=12)
    assert list(rollout.actions) == recorded == [other[leaf] for leaf in policy.leaves]
    assert all(g != a for g, a in zip(policy.greedy, rollout.actions, strict=True))


class NoisyPose(gymnasium.Wrapper):
    """Replaces the true pose in ``info`` by noise."""

    def __init__(self, env, seed):
        super().__init__(env)
        self.rng = np.random.default_rng(seed)

    def _noisy(self, info):
        return {**info, "pose": self.rng.uniform(-0.3, 0.3, size=3)}

    def reset(self, **kwargs):
        observation, info = self.env.reset(**kwargs)
        return observation, self._noisy(info)

    def step(self, action):
        *rest, info = self.env.step(action)
        return *rest, self._noisy(info)


def test_the_pose_never_reaches_the_learner(model):
    agent = SaccadeTreeAgent.load(model)
    task = training_task(model)
    assert "pose" not in task.make_env().observation_space.spaces  # the learner sees observations only
    true = audit_epuck.roll_out(audit_epuck.LeafPolicy(agent), task.make_env(), 2, 1000, "true")
    noisy = audit_epuck.roll_out(
        audit_epuck.LeafPolicy(agent), NoisyPose(task.make_env(), 0), 2, 1000, "noisy"
    )
    assert (noisy.leaves, noisy.greedy, noisy.taken) == (true.leaves, true.greedy, true.taken)
    assert not np.allclose(noisy.poses, true.poses)
    # the model's own figures are the evaluation's (eval_epuck.py) from the same starts
    evaluated = rates(agent, task.make_env(), 2, 1000)
    assert (true.success_rate, true.collision_rate) == (
        evaluated["success_rate"], evaluated["collision_rate"]
    )  # fmt: skip


def test_purity_and_heading_spread():
    assert audit_epuck.purity(["a", "a", "b"], [0, 0, 1]) == 1.0
    assert audit_epuck.purity([0, 0, 0, 0], [0, 0, 1, 2]) == 0.5
    assert audit_epuck.heading_spread_deg(np.array([0.3, 0.3])) == pytest.approx(0.0, abs=1e-4)
    # headings either side of +-pi are close, not 360 degrees apart
    assert audit_epuck.heading_spread_deg(np.array([math.pi - 0.05, -math.pi + 0.05])) < 5


def write_table(path, context):
    table = TabularQAgent(n_episodes=1, state_key="state")
    table.q_table_, table.curve_, table.steps_ = QTable(3), [0.0], [1]
    return table.save(path, context)


@pytest.mark.parametrize(
    ("case", "message"),
    [
        ("missing model", "no model file"),
        ("not a model", "not a readable saccade-tree model"),
        ("words oracle", "needs a pose oracle"),
        ("model as oracle", "not a readable tabular Q table"),
        ("oracle of another task", "another task"),
        ("no starts", "--starts"),
    ],
)
def test_bad_input_is_refused(case, message, model, tmp_path, capsys):
    arguments = ["--model", str(model), "--starts", "2", "--summary", str(tmp_path / "audit.json")]
    if case == "missing model":
        arguments[1] = str(tmp_path / "nothing.json")
    elif case == "not a model":
        arguments[1] = str(write_table(tmp_path / "table.json", {"states": "pose"}))
    elif case == "words oracle":
        arguments += ["--oracle", str(write_table(tmp_path / "words.json", {"states": "words"}))]
    elif case == "model as oracle":
        arguments += ["--oracle", str(model)]
    elif case == "oracle of another task":
        other = {"states": "pose", "cell": 0.1, "headings": 12, "task": asdict(EpuckTask(turn_angle_deg=45.0))}
        arguments += ["--oracle", str(write_table(tmp_path / "other.json", other))]
    else:
        arguments[3] = "0"
    with pytest.raises(SystemExit) as stopped:
        audit_epuck.main(arguments)
    error = capsys.readouterr().err
    assert stopped.value.code == 2 and message in error and error.count("\n") == 1
    assert not (tmp_path / "audit.json").exists()
