"""scripts/reproduce_paper.py --quick end to end, per-seed results that do not depend on --jobs,
and the figure modules the runner finds."""

import inspect
import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import experiments.paper
from experiments import reproduce_paper
from experiments.paper import runner

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"

PLOTS = ("fig2", "fig3", "fig3_grid", "fig4", "fig5", "fig5_tree_seed0", "fig7a", "fig7b")
PLOTS += ("fig6_before_seed0", "fig6_after_seed0")

SHARED_MODULES = {"runner", "common", "report"}
"""The modules of experiments.paper that are not figures."""


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    subprocess.run(
        [sys.executable, str(SCRIPTS / "reproduce_paper.py"), "--quick", "--seeds", "0"]
        + ["--jobs", "2", "--out", str(out)],
        check=True,
        timeout=600,
    )
    return out


@pytest.mark.slow
def test_quick_mode_writes_every_plot_and_section(quick_run):
    for name in PLOTS:
        path = quick_run / f"{name}.png"
        assert path.is_file() and path.stat().st_size > 1000, name
    text = (quick_run / "results.md").read_text()
    for title in ("Fig. 2", "Fig. 3", "Fig. 4", "Fig. 5", "Fig. 6", "Fig. 7a", "Fig. 7b", "III.C"):
        assert f"## {title}" in text, title
    assert "| condition 4: states | 2 |" in text
    assert "nan" not in text


@pytest.mark.slow
def test_quick_numbers_are_sane(quick_run):
    output = json.loads((quick_run / "results.json").read_text())
    assert output["profile"] == json.loads(json.dumps(runner.profile_for("quick", (0,)).to_json()))
    runs = output["runs"]
    experiments = {(r["experiment"], r["variant"]) for r in runs}
    expected = {(name, v) for name, figure in runner.figures().items() for v in figure.variants}
    assert experiments == expected
    for run in runs:
        result = run["result"]
        summaries = [result[k] for k in ("saccade_tree", "before") if k in result] or [result]
        for summary in summaries:
            assert summary["n_states"] >= 1
            assert summary["avg_depth"] >= 0
            assert summary["sri"] >= 0
            if "policy_optimal_fraction" in summary:
                assert 0 <= summary["policy_optimal_fraction"] <= 1
            if "accuracy" in summary:
                assert 0 <= summary["accuracy"] <= 1
    by_name = {(r["experiment"], r["variant"]): r["result"] for r in runs}
    # Two images for 13 cells of two best actions: two leaves under one test (paper III.A).
    assert by_name[("fig2", "4")]["n_states"] == 2
    assert by_name[("fig4", "")]["tabular"]["n_states"] == 13
    assert not by_name[("fig5", "no-history")]["converged"]
    assert by_name[("fig5", "history")]["has_history_test"]


def without_timings(value):
    if isinstance(value, dict):
        return {k: without_timings(v) for k, v in value.items() if "seconds" not in k}
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value


@pytest.mark.slow
def test_results_do_not_depend_on_the_number_of_processes(tmp_path):
    profile = runner.profile_for("quick", (0, 1))
    jobs = [job for job in runner.jobs_for(["fig2"], profile, tmp_path) if job.variant == "4"]
    assert [(job.experiment, job.seed) for job in jobs] == [("fig2", 0), ("fig2", 1)]
    alone = runner.run_jobs(jobs, 1)
    pooled = runner.run_jobs(jobs, 2)
    assert [without_timings(r) for r in alone] == [without_timings(r) for r in pooled]
    assert [r["seed"] for r in pooled] == [0, 1]


def test_every_figure_module_gives_the_runner_what_it_needs():
    found = runner.figures()
    modules = {module.name for module in pkgutil.iter_modules(experiments.paper.__path__)}
    # A module that is neither shared nor found lacks its FIGURE and would be skipped silently.
    assert set(found) == modules - SHARED_MODULES
    assert {"fig2", "fig3", "fig4", "fig5", "fig6", "fig7a", "fig7b", "recognition"} <= set(found)
    assert list(found)[:2] == ["fig2", "fig3"] and list(found)[-1] == "recognition"
    for name, figure in found.items():
        assert isinstance(figure, runner.Figure), name
        assert figure.name == name
        assert figure.variants and all(isinstance(v, str) for v in figure.variants), name
        assert len(set(figure.variants)) == len(figure.variants), name
        assert isinstance(figure.cost, int) and figure.cost >= 1, name
        assert list(inspect.signature(figure.run).parameters) == ["job"], name
        assert len(inspect.signature(figure.report).parameters) == 1, name
        assert set(figure.settings) <= set(runner.PROFILES), name
    for mode in runner.PROFILES:
        settings = runner.profile_for(mode).settings
        assert len(settings) == sum(len(f.settings.get(mode, {})) for f in found.values())


def test_the_command_runs_the_runner():
    assert reproduce_paper.main is runner.main


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--only", "fig9"], "unknown experiments ['fig9']"),
        (["--seeds", ","], "--seeds names no seed"),
        (["--seeds", "-1"], "--seeds must be whole numbers >= 0"),
        (["--jobs", "0"], "--jobs must be at least 1"),
        (["--address", "auto"], "--address is the Ray cluster"),
        (["--out", "afile"], "--out afile is a file"),
    ],
)
def test_bad_flags_are_one_line_exit_2_before_any_work(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("not a folder")
    with pytest.raises(SystemExit) as stop:
        reproduce_paper.main(argv)
    assert stop.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0]
    assert sorted(path.name for path in tmp_path.iterdir()) == ["afile"]


def test_the_ray_flags_are_checked_before_any_work(tmp_path, monkeypatch, capsys):
    out = tmp_path / "paper"
    monkeypatch.setitem(sys.modules, "ray", None)  # as where the cluster extra is not installed
    with pytest.raises(SystemExit) as stop:
        reproduce_paper.main(["--backend", "ray", "--out", str(out)])
    assert stop.value.code == 2
    assert capsys.readouterr().err.strip() == (
        'error: --backend ray needs Ray: pip install -e ".[cluster]" (docs/cluster.md)'
    )
    assert not out.exists()
