"""scripts/probe_epuck.py: the multi-way tree against hand-made data, the command CI-sized."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from experiments.probe_epuck import BinaryTree, Features, MultiwayTree
from learner.fitted import grid_points, grid_tests
from learner.tree import HistoryTest, PastSaccadeTest, SaccadeTest

ROOT = Path(__file__).resolve().parent.parent


def test_a_multiway_split_gives_every_value_its_child_and_unseen_values_the_commonest():
    # Column 1 tells the label (word 2 -> action 1, else 0); column 0 is noise.
    rng = np.random.default_rng(0)
    rows = np.column_stack([rng.integers(0, 4, 200), rng.integers(0, 4, 200)])
    labels = (rows[:, 1] == 2).astype(int)
    multi = MultiwayTree(max_leaves=10, n_classes=2).fit(rows, labels)
    assert multi.nodes[0].column == 1 and sorted(multi.nodes[0].children) == [0, 1, 2, 3]
    assert multi.n_leaves == 4  # pure after one split: nothing more gains
    assert [multi.predict_one([0, w]) for w in range(4)] == [0, 0, 1, 0]
    root = multi.nodes[0]  # the learner's grower's node: its children's sizes by value
    assert multi.predict_one([0, 9]) == multi.predict_one([0, max(root.counts, key=root.counts.get)])
    binary = BinaryTree(max_leaves=10, seed=0).fit(rows, labels)
    assert binary.n_leaves == 2  # "column 1 reads 2" or not
    assert [binary.predict_one([0, w]) for w in range(4)] == [0, 0, 1, 0]


def test_features_hold_the_previous_decision_as_asked():
    features = Features(lambda observation, info: tuple(observation), n_foas=2, n_actions=3)
    features.begin_episode()
    row, words = features.row((4, 5))
    assert row == [4, 5, -1, -1, 3]
    features.took(words, 1)
    row, _ = features.row((6, 7))
    assert row == [6, 7, 4, 5, 1]
    assert features.columns("none").tolist() == [0, 1]
    assert features.columns("action").tolist() == [0, 1, 4]
    assert features.columns("both").tolist() == [0, 1, 2, 3, 4]


def test_grid_foas_fit_the_image():
    foas = grid_points(320, 240, 20, 8, 6)
    assert len(foas) == 48 and foas[0] == (20, 20) and foas[-1] == (299, 219)


def test_the_learner_s_tests_read_the_feature_row_s_columns_in_order():
    foas = [(20, 20), (40, 20)]
    assert grid_tests(foas, past_lags=1, action_lags=1) == (
        SaccadeTest(20, 20), SaccadeTest(40, 20), PastSaccadeTest(20, 20, 1), PastSaccadeTest(40, 20, 1),
        HistoryTest(1, "action"),
    )  # fmt: skip
    assert len(grid_tests(foas, past_lags=1, action_lags=1)) == 2 * len(foas) + 1  # Features.row: now, previous image, action


def test_the_command_runs_and_refuses_bad_input(tmp_path):
    command = [sys.executable, str(ROOT / "scripts" / "probe_epuck.py")]
    done = subprocess.run(
        [*command, "--oracle-episodes", "3", "--episodes", "2", "--starts", "2", "--grid", "2x2",
         "--leaves", "4", "--memory", "none,both", "--labels", "oracle,fitted-q", "--fitted-lambda", "0.8",
         "--summary", str(tmp_path / "probe.json")],
        capture_output=True, text=True, timeout=300, check=True, cwd=ROOT,
    )  # fmt: skip
    summary = json.loads((tmp_path / "probe.json").read_text())
    assert [(r["memory"], r["labels"], r["splits"]) for r in summary["results"]] == [
        ("none", "oracle", "binary"), ("none", "oracle", "multiway"), ("none", "fitted-q", "multiway"),
        ("both", "oracle", "binary"), ("both", "oracle", "multiway"), ("both", "fitted-q", "multiway"),
    ]  # fmt: skip
    assert summary["starts"] == 2 and all(0 <= r["success_rate"] <= 1 for r in summary["results"])
    assert "memory both     oracle   multiway" in done.stdout
    assert "memory both     fitted-q multiway" in done.stdout
    bad = subprocess.run(
        [*command, "--grid", "8by6"], capture_output=True, text=True, timeout=60, cwd=ROOT
    )
    assert bad.returncode == 2 and "--grid" in bad.stderr
    bad = subprocess.run(
        [*command, "--fitted-lambda", "1.5"], capture_output=True, text=True, timeout=60, cwd=ROOT
    )
    assert bad.returncode == 2 and "--fitted-lambda" in bad.stderr
