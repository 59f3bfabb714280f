"""Fitted trees (``tree_fitting = "fitted-q"``, learner/fitted.py): the kept experience, the
regrown tree and its values, and learning with them, in this process and on workers."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.train_gridworld import GridworldTask
from learner import AgentConfig, SaccadeTreeAgent
from learner.fitted import Experience, fit, grid_points, grid_tests, leaves_of, targets
from learner.history import NULL
from learner.pool import WorkerPool
from learner.tree import HistoryTest, PastSaccadeTest, SaccadeTest
from tests.test_past_percepts import CueThenChoice, success_rate

FITTED = dict(
    extractor="colour", radius=4, n_codewords=3, n_candidates=2, max_episodes=60,
    max_iterations=4, codebook_images=12, seed=0, tree_fitting="fitted-q", fitted_grid=(2, 2),
    fitted_min_items=3,
)


def test_the_experience_pairs_each_decision_with_the_percept_it_led_to_and_keeps_the_newest():
    experience = Experience(n_tests=2, capacity=4)
    experience.add([[1, 1], [2, 2], [3, 3]], actions=[0, 1], rewards=[0.0, -1.0], terminated=False)
    assert experience.rows.tolist() == [[1, 1], [2, 2]]
    assert experience.next_rows.tolist() == [[2, 2], [3, 3]]  # truncated: it bootstraps
    assert experience.terminated.tolist() == [False, False]
    experience.add([[4, 4], [5, 5]], actions=[2, 0], rewards=[0.0, 1.0], terminated=True)
    assert len(experience) == 4 and experience.rows.tolist() == [[1, 1], [2, 2], [4, 4], [5, 5]]
    assert experience.terminated.tolist() == [False, False, False, True]
    assert experience.actions.tolist() == [0, 1, 2, 0]
    experience.add([[6, 6], [7, 7]], actions=[1], rewards=[0.5], terminated=False)
    assert len(experience) == 4 and experience.rows[0].tolist() == [2, 2]  # the oldest went
    again = Experience.from_dict(experience.to_dict())
    for name in ("rows", "next_rows", "actions", "rewards", "terminated"):
        assert np.array_equal(getattr(again, name), getattr(experience, name))
    with pytest.raises(ValueError, match="rows"):
        experience.add([[1, 1]], actions=[0], rewards=[0.0], terminated=False)


def test_lambda_returns_run_back_through_each_episode_and_bootstrap_where_it_was_cut():
    experience = Experience(n_tests=1, capacity=10)
    experience.add([[0], [1], [2]], actions=[0, 0, 0], rewards=[0.0, 0.0, 1.0], terminated=True)
    experience.add([[3], [4], [5]], actions=[1, 1], rewards=[0.0, 0.0], terminated=False)
    values = np.array([0.0, 0.0, 0.0, 0.4, 0.8])  # V(s') of each decision
    gamma = 0.5
    assert targets(experience, values, gamma).tolist() == pytest.approx([0, 0, 1, 0.2, 0.4])
    assert targets(experience, values, gamma, lam=1.0).tolist() == pytest.approx(
        [0.25, 0.5, 1, 0.2, 0.4]
    )  # the first episode's return; the cut one's last decision bootstraps on V(s') alone
    half = targets(experience, values, gamma, lam=0.5).tolist()
    assert half == pytest.approx([0.0625, 0.25, 1, 0.5 * (0.5 * 0.4 + 0.5 * 0.4), 0.4])


def test_grid_tests_are_the_grid_its_past_percepts_and_the_previous_actions():
    tests = grid_tests(grid_points(64, 48, 5, 2, 2), past_lags=1, action_lags=1)
    assert tests[:4] == (SaccadeTest(5, 5), SaccadeTest(58, 5), SaccadeTest(5, 42), SaccadeTest(58, 42))
    assert tests[4:8] == tuple(PastSaccadeTest(t.x, t.y, 1) for t in tests[:4])
    assert tests[8:] == (HistoryTest(1, "action"),)


def synthetic(n=600, seed=0):
    """Test 1 tells which action pays (+1 for action == value, -1 otherwise, terminal); test 0
    is noise; a few decisions read a rare value 2 of test 1, which pays like value 0."""
    rng = np.random.default_rng(seed)
    experience = Experience(n_tests=2, capacity=n)
    for _ in range(n):
        cue = int(rng.choice([0, 1, 2], p=[0.49, 0.49, 0.02]))
        action = int(rng.integers(2))
        reward = 1.0 if action == min(cue, 1) * (cue != 2) else -1.0
        experience.add([[int(rng.integers(3)), cue]], [action], [reward], terminated=True)
    return experience


def test_a_fit_splits_on_the_test_that_tells_the_action_and_routes_as_the_tree_traverses():
    experience = synthetic()
    tests = (SaccadeTest(1, 1), SaccadeTest(2, 2))
    tree, q_table = fit(experience, tests, n_actions=2, discount=0.9, max_leaves=2, min_items=20,
                        iterations=3)
    root = tree.nodes[tree.root]
    assert root.test == SaccadeTest(2, 2) and sorted(root.children) == [0, 1]  # rare 2: no edge
    assert q_table.greedy(root.children[0]) == 0 and q_table.greedy(root.children[1]) == 1
    assert q_table.row(root.children[0])[0] == pytest.approx(1.0)  # the mean target, terminal
    leaves = leaves_of(tree, tests, np.array([[0, 0], [0, 1], [1, 2], [2, NULL]]))
    commonest = max(root.children, key=root.visits.get)
    assert leaves.tolist() == [root.children[0], root.children[1], root.children[commonest], root.children[commonest]]


def test_targets_bootstrap_through_the_regrown_tree():
    # two steps: a first decision (test 0 reads 0) whose next percept (test 0 reads 1) pays
    # +1 for action 1 only: the first decision's value is the discounted best of the second
    experience = Experience(n_tests=1, capacity=400)
    rng = np.random.default_rng(1)
    for _ in range(200):
        second = int(rng.integers(2))
        experience.add([[0], [1]], [int(rng.integers(2)), second],
                       [0.0, 1.0 if second == 1 else 0.0], terminated=True)
    tree, q_table = fit(experience, (SaccadeTest(3, 3),), 2, discount=0.5, max_leaves=2,
                        min_items=5, iterations=4)
    first, second = (tree.nodes[tree.root].children[v] for v in (0, 1))
    assert q_table.row(second).tolist() == pytest.approx([0.0, 1.0])
    assert q_table.row(first).tolist() == pytest.approx([0.5, 0.5])


def test_a_fitted_tree_remembers_the_cue_and_only_its_memory_solves_the_task():
    env = CueThenChoice()
    remembering = SaccadeTreeAgent(n_past_candidates=1, **FITTED).learn(env)
    kinds = {n.test.kind for n in remembering.tree_.nodes.values() if n.test is not None}
    assert "past-saccade" in kinds and remembering.experience_ is None  # experience: one learn()
    assert success_rate(remembering, env) == 1.0
    memoryless = SaccadeTreeAgent(**FITTED).learn(env)
    assert success_rate(memoryless, env) < 0.8


def test_the_same_seed_gives_the_same_fitted_tree_and_a_checkpoint_carries_the_experience(tmp_path):
    env = CueThenChoice()
    first = SaccadeTreeAgent(n_past_candidates=1, **FITTED).learn(env, max_iterations=2)
    second = SaccadeTreeAgent(n_past_candidates=1, **FITTED).learn(env, max_iterations=2)
    assert first.to_dict()["tree"] == second.to_dict()["tree"]
    assert first.to_dict()["q_table"] == second.to_dict()["q_table"]
    checkpoints = []
    SaccadeTreeAgent(n_past_candidates=1, **FITTED).learn(
        env, max_iterations=2, on_iteration=lambda agent: checkpoints.append(agent.to_dict())
    )
    resumed = SaccadeTreeAgent.from_dict(checkpoints[0])
    assert len(resumed.experience_) == len(Experience.from_dict(checkpoints[0]["progress"]["experience"]))
    assert len(resumed.experience_) > 0
    resumed.learn(env, max_iterations=2, resume=True)
    assert resumed.to_dict()["tree"] == first.to_dict()["tree"]


def test_fitted_trees_learn_the_same_on_two_workers_twice():
    settings = dict(seed=1, max_episodes=12, max_iterations=2, tree_fitting="fitted-q",
                    fitted_grid=(3, 2), workers=2)
    with WorkerPool(2, GridworldTask().make_env) as pool:
        first, second = (
            SaccadeTreeAgent(**settings).learn(GridworldTask().make_env(), pool=pool) for _ in range(2)
        )
    assert first.to_dict()["tree"] == second.to_dict()["tree"] and first.tree_.n_leaves > 1
    assert first.to_dict()["q_table"] == second.to_dict()["q_table"]


def test_fitted_settings_are_checked():
    with pytest.raises(ValueError, match="tree_fitting"):
        AgentConfig(tree_fitting="greedy")
    with pytest.raises(ValueError, match="binary_splits=False"):
        AgentConfig(tree_fitting="fitted-q", binary_splits=True)
    with pytest.raises(ValueError, match="fitted_grid"):
        AgentConfig(fitted_grid=(3,))
    with pytest.raises(ValueError, match="fitted_leaves"):
        AgentConfig(fitted_leaves=0)


@pytest.mark.parametrize("fitting", ["fitted-q", "teacher-student"])
def test_a_fitted_tree_never_reads_the_pose_while_it_learns(fitting):
    """The e-puck's true pose is in ``info`` (for the audit's report); replacing it by noise
    while a fitted tree learns (or a teacher and its student) changes nothing of what is
    learned, nor what the teacher's own greedy policy does."""
    from experiments.epuck import EPUCK_AGENT_DEFAULTS, EpuckTask
    from learner.evaluation import greedy_rollout
    from learner.teacher import TeacherPolicy
    from tests.test_audit_epuck import NoisyPose

    settings = {
        **EPUCK_AGENT_DEFAULTS, "max_episodes": 3, "max_iterations": 2, "codebook_images": 10,
        "seed": 4, "tree_fitting": fitting, "root_on_previous_action": False,
        "n_past_candidates": 1, "fitted_grid": (3, 2), "fitted_min_items": 2, "fitted_lambda": 0.8,
        "teacher_trees": 5, "teacher_jobs": 1, "prune": False,
    }  # fmt: skip
    task = EpuckTask(max_episode_steps=12)
    true = SaccadeTreeAgent(**settings).learn(task.make_env())
    noisy_env = NoisyPose(task.make_env(), 0)
    noisy = SaccadeTreeAgent(**settings).learn(noisy_env)
    assert true.tree_.n_leaves > 1
    assert noisy.to_dict()["tree"] == true.to_dict()["tree"]
    assert noisy.to_dict()["q_table"] == true.to_dict()["q_table"]
    if fitting == "teacher-student":
        teachers = (TeacherPolicy(true, true.growth.teacher_), TeacherPolicy(noisy, noisy.growth.teacher_))
        acted = [greedy_rollout(teacher, env, seed=7).actions
                 for teacher, env in zip(teachers, (task.make_env(), noisy_env), strict=True)]
        assert acted[0] == acted[1]


def test_a_grid_row_is_what_each_of_the_grids_tests_reads():
    env = CueThenChoice()
    agent = SaccadeTreeAgent(n_past_candidates=1, **{**FITTED, "max_iterations": 1}).learn(env)
    for seed in range(3):
        observation, _ = env.reset(seed=seed)
        percept, traversal = agent.first_percept(observation, agent.history)
        rows = []
        for _ in range(2):
            rows.append(agent.grid_row(percept))
            assert rows[-1] == [test.read(percept) for test in agent.fitted_tests_]
            _, terminated, _, _, percept, traversal = agent.advance(
                env, agent.history, percept, traversal.leaf, 0
            )
            if terminated:
                break
        points = len(agent.fitted_points_)
        assert rows[0][points:2 * points] == [NULL] * points  # no past image at the start
        assert rows[1][points:2 * points] == rows[0][:points]  # the past image is the first one


def test_the_kept_experience_is_written_packed_and_earlier_lists_still_read():
    experience = Experience(n_tests=2, capacity=10)
    experience.add([[1, NULL], [2, 3], [4, 5]], actions=[0, 2], rewards=[0.25, -1.0], terminated=False)
    packed = experience.to_dict()
    assert packed["encoding"] == "zlib-base64" and isinstance(packed["rows"], str)
    listed = {**packed, **{name: getattr(experience, name).tolist() for name in
                           ("rows", "next_rows", "actions", "rewards", "terminated", "last")}}
    del listed["encoding"]
    for data in (packed, listed):
        read = Experience.from_dict(data)
        for name in ("rows", "next_rows", "actions", "rewards", "terminated", "last"):
            assert getattr(read, name).tobytes() == getattr(experience, name).tobytes(), name
    with pytest.raises(ValueError, match="zlib-base64"):
        Experience.from_dict({**packed, "rows": "not base64!"})
    with pytest.raises(ValueError, match="different numbers"):
        Experience.from_dict({**listed, "actions": listed["actions"] + [0]})


def test_on_workers_a_phases_validation_runs_beside_the_next_fit_as_if_it_ran_at_once():
    """The policy phase's ``evaluate`` gets that phase's model (before its record) in a second
    thread while the next fit runs; its record and event carry the figure, in phase order."""
    import threading

    from learner.events import Callback

    class Phases(Callback):
        def __init__(self):
            self.ends = []

        def on_phase_end(self, event):
            self.ends.append((event.phase, event.phase_kind, event.greedy_success))

    calls = []

    def evaluate(agent):
        calls.append((agent.phase_index_, len(agent.curve_), agent.tree_.n_leaves,
                      threading.current_thread() is threading.main_thread()))
        return agent.tree_.n_leaves / 1000

    settings = dict(seed=1, max_episodes=12, max_iterations=3, tree_fitting="fitted-q",
                    fitted_grid=(3, 2), workers=2)
    phases = Phases()
    with WorkerPool(2, GridworldTask().make_env) as pool:
        agent = SaccadeTreeAgent(**settings).learn(
            GridworldTask().make_env(), pool=pool, evaluate=evaluate, callbacks=[phases]
        )
    policy = [record for record in agent.curve_ if record["kind"] == "policy"]
    assert [(phase, records) for phase, records, _, _ in calls] == [(r["phase"], r["phase"]) for r in policy]
    assert [r["greedy_success"] for r in policy] == [r["n_states"] / 1000 for r in policy]
    assert [leaves for _, _, leaves, _ in calls] == [r["n_states"] for r in policy]
    assert not any(main for *_, main in calls)  # beside the fits, and beside nothing at the end
    assert phases.ends == [(r["phase"], r["kind"], r["greedy_success"]) for r in agent.curve_]
