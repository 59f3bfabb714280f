"""Values from an ensemble, one saccade tree to act (``tree_fitting = "teacher-student"``,
learner/teacher.py), and the strategies of learner/growth.py beside it."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from experiments.epuck import foas_per_decision
from experiments.train_gridworld import GridworldTask
from learner import AgentConfig, SaccadeTreeAgent
from learner.evaluation import greedy_rollout
from learner.fitted import LabelGrower, leaves_of
from learner.growth import GROWTHS, TeacherStudent
from learner.parallel import greedy_rollouts
from learner.pool import WorkerPool
from learner.teacher import EnsembleTeacher, TeacherPolicy, extract
from learner.tree import SaccadeTest
from tests.test_fitted_trees import FITTED, synthetic
from tests.test_past_percepts import CueThenChoice, success_rate

TAUGHT = {**FITTED, "tree_fitting": "teacher-student", "teacher_trees": 10, "teacher_jobs": 1}


def test_the_student_splits_where_the_label_changes_not_where_the_values_do():
    # test 0 moves the values of both actions alike (how much a state is worth); test 1
    # tells which action is the better one: a Gini split takes test 1
    rng = np.random.default_rng(0)
    worth, cue = rng.integers(4, size=800), rng.integers(2, size=800)
    labels = cue.copy()
    nodes = LabelGrower(np.stack([worth, cue], axis=1), labels, 2, max_leaves=2,
                        min_items=5).grow(np.ones(800))
    assert nodes[0].column == 1 and len(nodes) == 3
    assert {int(np.unique(labels[n.items]).size) for n in nodes[1:]} == {1}  # pure children


def test_q_gap_weights_leave_alone_the_decisions_where_the_action_does_not_matter():
    # test 0 tells the label only where the gap is zero (weight 0), test 1 where it matters
    rng = np.random.default_rng(1)
    rows = rng.integers(2, size=(1000, 2))
    matters = rng.random(1000) < 0.5
    labels = np.where(matters, rows[:, 1], rows[:, 0])
    uniform = LabelGrower(rows, labels, 2, max_leaves=2, min_items=5).grow(np.ones(1000))
    gapped = LabelGrower(rows, labels, 2, max_leaves=2, min_items=5).grow(matters * 1.0)
    assert gapped[0].column == 1
    assert uniform[0].column in (0, 1)  # either explains half: the weights decide


def test_the_teacher_learns_which_action_pays_and_the_student_acts_on_it():
    experience = synthetic()
    tests = (SaccadeTest(1, 1), SaccadeTest(2, 2))
    teacher = EnsembleTeacher(n_actions=2, discount=0.9, lam=0.0, n_trees=10, rounds=2, n_jobs=1)
    q = teacher.fit(experience, np.zeros(len(experience)), seed=0)
    cue = experience.rows[:, 1]
    right = np.where(cue == 1, 1, 0)
    assert (q.argmax(axis=1) == right).mean() > 0.95
    tree, q_table = extract(experience, q, tests, max_leaves=2, min_items=20)
    root = tree.nodes[tree.root]
    assert root.test == SaccadeTest(2, 2)
    assert q_table.greedy(root.children[0]) == 0 and q_table.greedy(root.children[1]) == 1
    leaf = leaves_of(tree, tests, experience.rows)  # a leaf's Q row: the teacher's mean Q there
    assert q_table.row(root.children[1]) == pytest.approx(q[leaf == root.children[1]].mean(axis=0))
    with pytest.raises(ValueError, match="weighting"):
        extract(experience, q, tests, 2, 20, weighting="gini")


def test_the_teachers_values_are_the_same_on_one_thread_and_on_two():
    experience = synthetic(n=1500)
    teacher = EnsembleTeacher(n_actions=2, discount=0.9, lam=0.0, n_trees=8, rounds=1, n_jobs=2)
    q = teacher.fit(experience, np.zeros(len(experience)), seed=3)
    again = EnsembleTeacher(n_actions=2, discount=0.9, lam=0.0, n_trees=8, rounds=1, n_jobs=1)
    assert np.array_equal(again.fit(experience, np.zeros(len(experience)), seed=3), q)
    assert np.array_equal(teacher.q_values(experience.rows), q)  # bit for bit, any threads
    assert teacher.q_values(experience.rows[:5]) == pytest.approx(q[:5])


def test_a_taught_tree_remembers_the_cue_and_the_teacher_policy_solves_it_too():
    env = CueThenChoice()
    agent = SaccadeTreeAgent(n_past_candidates=1, **TAUGHT).learn(env)
    kinds = {n.test.kind for n in agent.tree_.nodes.values() if n.test is not None}
    assert "past-saccade" in kinds
    assert success_rate(agent, env) == 1.0
    teacher = agent.growth.teacher_
    assert isinstance(agent.growth, TeacherStudent) and teacher is not None
    assert success_rate(TeacherPolicy(agent, teacher), env) == 1.0
    rollout = greedy_rollout(agent, env, seed=0)
    assert len(rollout.foas) == rollout.steps  # what each decision read
    assert foas_per_decision([rollout])["past_foas_per_decision"] > 0


def test_the_same_seed_gives_the_same_taught_tree_and_a_resumed_run_the_same_too():
    env = CueThenChoice()
    first = SaccadeTreeAgent(n_past_candidates=1, **TAUGHT).learn(env, max_iterations=2)
    second = SaccadeTreeAgent(n_past_candidates=1, **TAUGHT).learn(env, max_iterations=2)
    assert first.to_dict()["tree"] == second.to_dict()["tree"]
    assert first.to_dict()["q_table"] == second.to_dict()["q_table"]
    checkpoints = []
    SaccadeTreeAgent(n_past_candidates=1, **TAUGHT).learn(
        env, max_iterations=2, on_iteration=lambda agent: checkpoints.append(agent.to_dict())
    )
    resumed = SaccadeTreeAgent.from_dict(checkpoints[0])  # the teacher is not saved: its warm
    resumed.learn(env, max_iterations=2, resume=True)  # start is the acting tree's values
    assert resumed.to_dict()["tree"] == first.to_dict()["tree"]
    assert resumed.to_dict()["q_table"] == first.to_dict()["q_table"]


def test_taught_trees_learn_the_same_on_two_workers_and_the_teacher_acts_there_as_here():
    settings = dict(seed=1, max_episodes=40, max_iterations=2, tree_fitting="teacher-student",
                    fitted_grid=(4, 3), fitted_min_items=3, workers=2, teacher_trees=5, prune=False,
                    teacher_jobs=1)
    env = GridworldTask().make_env()
    with WorkerPool(2, GridworldTask().make_env) as pool:
        first, second = (SaccadeTreeAgent(**settings).learn(env, pool=pool) for _ in range(2))
        teacher = TeacherPolicy(first, first.growth.teacher_)
        there = greedy_rollouts(teacher, env, range(5), 30, pool)
    assert first.to_dict()["tree"] == second.to_dict()["tree"] and first.tree_.n_leaves > 1
    assert first.to_dict()["q_table"] == second.to_dict()["q_table"]
    here = greedy_rollouts(teacher, env, range(5), 30)
    assert [r.actions for r in there] == [r.actions for r in here]


def test_teacher_settings_are_checked():
    with pytest.raises(ValueError, match="teacher_trees"):
        AgentConfig(teacher_trees=0)
    with pytest.raises(ValueError, match="teacher_max_features"):
        AgentConfig(teacher_max_features=1.5)
    with pytest.raises(ValueError, match="student_weighting"):
        AgentConfig(student_weighting="gini")
    with pytest.raises(ValueError, match="binary_splits=False"):
        AgentConfig(tree_fitting="teacher-student", binary_splits=True)
    assert sorted(GROWTHS) == ["fitted-q", "incremental", "teacher-student"]


def model_digest(agent) -> str:
    data = agent.to_dict()
    learned = [data["tree"], data["q_table"], data["progress"]["curve"]]
    return hashlib.sha256(json.dumps(learned, sort_keys=True).encode()).hexdigest()[:16]


@pytest.mark.parametrize("fitting, digest", [
    ("incremental", "ce0897b1508b265c"), ("fitted-q", "0ec3c86c4f7a5851"),
])
def test_the_incremental_tree_and_fitted_q_learn_the_models_they_learned_before(fitting, digest):
    """The digests are those of the models learned before the strategies were split out of
    the agent (learner/growth.py): the same flags give the same tree, Q and curve."""
    settings = {key: value for key, value in FITTED.items() if key != "tree_fitting"}
    if fitting == "incremental":
        settings = {key: value for key, value in settings.items() if not key.startswith("fitted")}
    agent = SaccadeTreeAgent(n_past_candidates=1, tree_fitting=fitting, **settings)
    assert model_digest(agent.learn(CueThenChoice())) == digest
