"""scripts/tradeoff_epuck.py, CI-sized: one teacher, students of two sizes and both tests."""

import json

from experiments import tradeoff_epuck


def test_the_tradeoff_extracts_students_from_one_teacher_and_plots_them(tmp_path):
    result = tradeoff_epuck.main([
        "--max-iterations", "2", "--max-episodes", "4", "--leaves", "3,40", "--starts", "3",
        "--weightings", "uniform", "--workers", "1", "--out", str(tmp_path),
    ])  # fmt: skip
    written = json.loads((tmp_path / "tradeoff.json").read_text())
    assert written == json.loads(json.dumps(result))
    assert (tmp_path / "tradeoff.png").stat().st_size > 0
    kinds = [(p["kind"], p["leaves"]) for p in result["points"]]
    assert kinds[0][0] == "trained"
    assert kinds[1:] == [("multiway", 3), ("multiway", 40), ("binary", 3), ("binary", 40)]
    students = result["points"][1:]
    # a binary tree stops at its bound; a multiway split may pass it by its words but one
    # (8 words and NULL: at most 8 leaves over)
    assert all(p["n_states"] <= p["leaves"] for p in students if p["kind"] == "binary")
    assert all(p["n_states"] <= p["leaves"] + 8 for p in students if p["kind"] == "multiway")
    assert all(p["foas_per_decision"] >= p["image_foas_per_decision"] for p in students)
    assert result["teacher"]["grid_foas"] == 96  # 48 FOAs now, 48 of the previous image
    assert result["decisions"] > 0
