"""scripts/epuck_baselines.py: the pose binning, the state wrapper, and a tiny run of both baselines."""

import math

import numpy as np
import pytest

from experiments import epuck_baselines
from experiments.epuck import EpuckTask
from learner.tabular import TabularQAgent


def test_pose_cells_bin_position_and_heading():
    state_of = epuck_baselines.pose_cells(cell=0.1, headings=12)
    assert state_of(None, {"pose": np.array([-0.34, -0.34, 0.0])}) == (0, 0, 0)
    assert state_of(None, {"pose": np.array([0.34, 0.05, math.pi / 2])}) == (6, 3, 3)
    # -pi and +pi are one heading; positions on the walls stay in the outer cells
    assert state_of(None, {"pose": np.array([0.0, 0.0, math.pi])}) == state_of(
        None, {"pose": np.array([0.0, 0.0, -math.pi])}
    )
    assert state_of(None, {"pose": np.array([0.36, -0.36, 0.0])})[:2] == (6, 0)


def test_foa_list_must_come_in_pairs():
    assert epuck_baselines.parse_foas("1,2,3,4") == ((1, 2), (3, 4))
    with pytest.raises(Exception, match="pairs"):
        epuck_baselines.parse_foas("1,2,3")


def test_unknown_state_kind_is_refused(capsys):
    with pytest.raises(SystemExit) as stopped:
        epuck_baselines.main(["--states", "pixels"])
    assert stopped.value.code == 2 and "--states takes" in capsys.readouterr().err


def test_both_baselines_learn_and_evaluate(tmp_path):
    summary = tmp_path / "baselines.json"
    results = epuck_baselines.main(["--episodes", "3", "--starts", "2", "--summary", str(summary)])
    assert [r["states"] for r in results] == ["pose", "words"]
    for result in results:
        assert result["n_states"] >= 1
        assert 0.0 <= result["success_rate"] <= 1.0
        assert result["success_rate"] + result["collision_rate"] + result[
            "timeout_rate"
        ] == pytest.approx(1.0)
    words = results[1]
    assert words["n_states"] > 1, "the words at three FOAs should vary over three episodes"
    assert 0.0 <= words["empty_word_fraction"] <= 1.0
    assert summary.exists()


def test_save_writes_the_table_and_what_its_states_are(tmp_path):
    saved = tmp_path / "oracle.json"
    epuck_baselines.main(["--states", "pose", "--episodes", "3", "--starts", "1", "--save", str(saved)])
    table = TabularQAgent.load(saved)
    assert table.context_["states"] == "pose"
    assert (table.context_["cell"], table.context_["headings"]) == (0.1, 12)
    assert EpuckTask(**table.context_["task"]) == EpuckTask(eval_starts=1)
    assert table.n_episodes == 3 and len(table.curve_) == 3
    assert all(isinstance(state, tuple) and len(state) == 3 for state in table.q_table_.rows)


def test_save_takes_one_kind(tmp_path, capsys):
    with pytest.raises(SystemExit) as stopped:
        epuck_baselines.main(["--save", str(tmp_path / "both.json")])
    assert stopped.value.code == 2 and "one --states kind" in capsys.readouterr().err
    assert not (tmp_path / "both.json").exists()
