"""The agent end to end on a small real gridworld: learning, determinism, persistence, errors."""

import json

import numpy as np
import pytest

from learner import AgentConfig, HistoryTest, NotFittedError, RLVCAgent, SaccadeTreeAgent
from sim.gridworld import VisualGridworldEnv


@pytest.fixture
def grid(textured_images):
    return VisualGridworldEnv(images=textured_images)


def optimal_fraction(agent, env):
    hits = 0
    for cell in env.free_cells():
        agent.begin_episode()
        hits += agent.act(env.cell_image(cell)) in env.optimal_actions(cell)
    return hits / len(env.free_cells())


@pytest.fixture(scope="module")
def learned(request):
    from tests.conftest import textured_image

    env = VisualGridworldEnv(images=np.stack([textured_image(s) for s in range(16)]))
    return env, SaccadeTreeAgent(seed=3, max_episodes=60).learn(env)


def test_learns_the_optimal_policy_on_the_paper_grid(learned):
    env, agent = learned
    assert agent.converged_
    assert optimal_fraction(agent, env) == 1.0
    assert 2 <= agent.tree_.n_leaves <= 13


def test_same_seed_same_tree(learned, textured_images):
    env, agent = learned
    again = SaccadeTreeAgent(seed=3, max_episodes=60).learn(VisualGridworldEnv(images=textured_images))
    assert again.to_dict()["tree"] == agent.to_dict()["tree"]
    assert again.to_dict()["q_table"] == agent.to_dict()["q_table"]


def test_save_load_decides_identically(learned, tmp_path):
    env, agent = learned
    path = agent.save(tmp_path / "model.json")
    loaded = SaccadeTreeAgent.load(path)
    assert loaded.to_dict() == agent.to_dict()
    for cell in env.free_cells():
        agent.begin_episode()
        loaded.begin_episode()
        first, second = agent.decide(env.cell_image(cell)), loaded.decide(env.cell_image(cell))
        assert first[0] == second[0] and first[1] == second[1]


def test_a_model_of_another_version_is_refused_in_one_line_and_an_old_one_reads(learned, tmp_path):
    from learner.agent import MODEL_VERSION

    _, agent = learned
    data = agent.to_dict()
    future = tmp_path / "future.json"
    future.write_text(json.dumps({**data, "version": MODEL_VERSION + 1}))
    with pytest.raises(ValueError, match=f"model version {MODEL_VERSION + 1}, this saccade-tree reads versions 1 to {MODEL_VERSION}"):
        SaccadeTreeAgent.load(future)
    # a version-1 file: written before the teacher-student settings existed
    old = {**data, "version": 1}
    old["config"] = {key: value for key, value in data["config"].items()
                     if not key.startswith(("teacher_", "student_"))}
    (tmp_path / "old.json").write_text(json.dumps(old))
    assert SaccadeTreeAgent.load(tmp_path / "old.json").to_dict()["tree"] == data["tree"]


def test_acting_before_learning_raises():
    with pytest.raises(NotFittedError, match="call learn"):
        SaccadeTreeAgent().act(np.zeros((64, 64, 3), np.uint8))


def test_corrupt_or_missing_model_files_raise_clear_errors(learned, tmp_path):
    _, agent = learned
    path = agent.save(tmp_path / "model.json")
    path.write_text(path.read_text()[:500])
    with pytest.raises(ValueError, match="not a readable saccade-tree model"):
        SaccadeTreeAgent.load(path)
    data = agent.to_dict()
    data["format"] = "something-else"
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="format"):
        SaccadeTreeAgent.load(path)
    with pytest.raises(FileNotFoundError, match="no model file"):
        SaccadeTreeAgent.load(tmp_path / "missing.json")


def test_observation_of_the_wrong_shape_is_refused(learned):
    _, agent = learned
    agent.begin_episode()
    with pytest.raises(ValueError, match="shape"):
        agent.act(np.zeros((32, 32, 3), np.uint8))


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"radius": 0}, "radius"),
        ({"n_codewords": 0}, "n_codewords"),
        ({"extractor": "f9"}, "extractor"),
        ({"selection": "greedy"}, "selection"),
        ({"n_candidates": 0, "history_depth": 0}, "candidates"),
        ({"discount": 1.5}, "discount"),
    ],
)
def test_bad_configurations_name_the_value(settings, message):
    with pytest.raises(ValueError, match=message):
        AgentConfig(**settings)


def test_radius_too_large_for_the_image_is_refused(grid):
    with pytest.raises(ValueError, match="cannot fit"):
        SaccadeTreeAgent(radius=40, max_episodes=2, max_iterations=1).learn(grid)


def test_unknown_setting_is_refused():
    with pytest.raises(ValueError, match="unknown agent settings"):
        AgentConfig.from_dict({"radius": 5, "radius_px": 3})


def test_history_resolves_the_fig5_aliasing(textured_images):
    # Cells 2, 5, 12 and 15 show one image (Fig. 5); only the previous action tells them apart.
    env = VisualGridworldEnv(images=textured_images, shared_cells=(2, 5, 12, 15))
    agent = SaccadeTreeAgent(seed=0, history_depth=1, max_episodes=60).learn(env)
    assert any(isinstance(n.test, HistoryTest) for n in agent.tree_.nodes.values())
    hits = decisions = 0
    for start in env.free_cells():
        observation, info = env.reset(options={"cell": start})
        agent.begin_episode()
        for step in range(20):
            action = agent.act(observation)
            if step > 0:
                decisions += 1
                hits += action in env.optimal_actions(info["cell"])
            observation, _, terminated, _, info = env.step(action)
            if terminated:
                break
    assert hits == decisions


def test_rlvc_learns_with_presence_tests(textured_images):
    env = VisualGridworldEnv(images=textured_images)
    agent = RLVCAgent(seed=0, max_episodes=40, max_iterations=4).learn(env)
    tests = [n.test for n in agent.tree_.nodes.values() if n.test is not None]
    assert tests and all(t.kind == "presence" for t in tests)
    assert all(set(n.children) <= {0, 1} for n in agent.tree_.nodes.values())


@pytest.mark.parametrize("kept_items", [0, 30])  # with a kept memory (docs/algorithm.md) too
def test_a_run_resumed_from_a_checkpoint_ends_exactly_like_an_uninterrupted_one(
    textured_images, tmp_path, kept_items
):
    settings = {"seed": 5, "max_episodes": 15, "max_iterations": 4, "kept_items": kept_items}
    whole = SaccadeTreeAgent(**settings).learn(VisualGridworldEnv(images=textured_images))

    class Crash(Exception):
        pass

    def checkpoint_then_crash(agent):
        assert all(len(memory) <= kept_items for memory in agent.memories_.values())
        agent.save(tmp_path / "checkpoint.json")
        if agent.call_iteration_ == 2:
            raise Crash

    with pytest.raises(Crash):
        SaccadeTreeAgent(**settings).learn(
            VisualGridworldEnv(images=textured_images), on_iteration=checkpoint_then_crash
        )
    resumed = SaccadeTreeAgent.load(tmp_path / "checkpoint.json")
    assert resumed.call_iteration_ == 2
    assert bool(resumed.memories_) == bool(kept_items)  # the checkpoint carries a kept memory
    resumed.learn(VisualGridworldEnv(images=textured_images), resume=True)
    assert resumed.to_dict() == whole.to_dict()


def test_evaluating_after_every_policy_phase_is_recorded_and_changes_nothing(learned, textured_images):
    from learner.evaluation import greedy_rollout

    env, agent = learned
    seen = []

    def evaluate(learning_agent):
        rollouts = [greedy_rollout(learning_agent, env, seed=900 + i, max_steps=20) for i in range(3)]
        seen.append(sum(r.success for r in rollouts) / 3)
        return seen[-1]

    watched = SaccadeTreeAgent(seed=3, max_episodes=60).learn(
        VisualGridworldEnv(images=textured_images), evaluate=evaluate
    )
    assert watched.to_dict()["tree"] == agent.to_dict()["tree"]
    assert watched.to_dict()["q_table"] == agent.to_dict()["q_table"]
    policy = [r for r in watched.curve_ if r["kind"] == "policy"]
    assert [r["greedy_success"] for r in policy] == seen and len(seen) >= 2
    assert all(r["greedy_success"] is None for r in watched.curve_ if r["kind"] != "policy")


def test_the_tree_can_start_from_the_previous_action(textured_images):
    env = VisualGridworldEnv(images=textured_images)
    agent = SaccadeTreeAgent(
        seed=1, max_episodes=20, max_iterations=2, root_on_previous_action=True, prune=False
    ).learn(env)
    root = agent.tree_.nodes[agent.tree_.root]
    assert root.test == HistoryTest(1, "action")
    assert sorted(root.children) == [-1, 0, 1, 2, 3]  # NULL and the four actions
    # No leaf below is offered the root's test again; the first decision takes the NULL edge.
    for leaf in agent.tree_.leaves():
        assert HistoryTest(1, "action") not in agent.tree_.nodes[leaf].candidates
    agent.begin_episode()
    traversal, _ = agent.decide(env.reset(seed=0)[0])
    assert traversal.nodes[1] == root.children[-1]


@pytest.mark.parametrize(
    "image",
    [
        np.zeros((64, 64, 3), np.float32),
        np.zeros((64, 64, 3), np.int64),
        np.zeros((64, 64, 3), bool),
        np.full((64, 64, 3), np.nan),
        [[0] * 64] * 64,
        None,
        "image.png",
    ],
    ids=["float", "int64", "bool", "nan", "list", "none", "str"],
)
def test_acting_on_what_is_not_a_uint8_image_names_the_problem(learned, image):
    _, agent = learned
    agent.begin_episode()
    with pytest.raises(ValueError, match="images must be uint8"):
        agent.act(image)


@pytest.mark.parametrize("text", ["[1, 2]", "null", "3"])
def test_json_that_is_not_a_model_object_is_refused(tmp_path, text):
    path = tmp_path / "model.json"
    path.write_text(text)
    with pytest.raises(ValueError, match="model.json is not a readable saccade-tree model .*holds a JSON .*, not an object"):
        SaccadeTreeAgent.load(path)


def test_saving_onto_a_folder_is_refused_and_leaves_nothing(learned, tmp_path):
    _, agent = learned
    folder = tmp_path / "runs"
    folder.mkdir()
    with pytest.raises(ValueError, match="is a folder"):
        agent.save(folder)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs"]


def test_update_epsilon_explores_only_the_tree_update_phases(grid):
    settings = dict(seed=0, max_episodes=10, max_iterations=2)
    same = SaccadeTreeAgent(**settings).learn(grid).to_dict()
    named = SaccadeTreeAgent(update_epsilon=0.2, **settings).learn(grid).to_dict()
    assert named["tree"] == same["tree"] and named["q_table"] == same["q_table"]
    wider = SaccadeTreeAgent(update_epsilon=1.0, **settings).learn(grid).to_dict()
    assert wider["tree"] != same["tree"]
    with pytest.raises(ValueError, match="update_epsilon"):
        AgentConfig(update_epsilon=1.5)
