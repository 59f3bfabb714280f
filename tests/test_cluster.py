"""Ray, CI-sized, on one local instance (2 CPUs, no dashboard): reproduction jobs as Ray tasks
and a two-trial e-puck sweep through Ray Tune give the local backend's numbers."""

import csv
import json

import pytest

pytest.importorskip("ray")
pytest.importorskip("ray.tune")

from experiments import sweep_epuck, train_epuck  # noqa: E402
from experiments.cluster import ray_session  # noqa: E402
from experiments.paper import runner  # noqa: E402

TINY = [
    "--max-episodes", "2", "--max-iterations", "1", "--max-episode-steps", "10",
    "--eval-starts", "2", "--phase-eval-starts", "0", "--codebook-images", "5",
]
#: What a run measures of its machine, not of its learning: times and memory.
TIMINGS = ("seconds", "per_second", "rss_bytes")


def without_timings(value):
    if isinstance(value, dict):
        return {k: without_timings(v) for k, v in value.items() if not any(t in k for t in TIMINGS)}
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value


@pytest.fixture(scope="module")
def local_ray():
    with ray_session(num_cpus=2) as ray:
        yield ray
    assert not ray.is_initialized()


def test_reproduction_jobs_as_ray_tasks_give_the_local_results(local_ray, tmp_path):
    profile = runner.profile_for("quick", (0,))

    def jobs(out):  # the cheapest job, and one that draws a picture (the Fig. 5 tree)
        return [job for job in runner.jobs_for(["fig2", "fig5"], profile, out)
                if job.variant in ("4", "history")]

    (tmp_path / "local").mkdir()
    (tmp_path / "ray").mkdir()
    local = runner.run_jobs(jobs(tmp_path / "local"), 1)
    remote = runner.run_jobs_on_ray(jobs(tmp_path / "ray"))
    assert [(r["experiment"], r["variant"]) for r in remote] == [("fig2", "4"), ("fig5", "history")]
    assert without_timings(remote) == without_timings(local)
    picture = "fig5_tree_seed0.png"  # drawn on the worker, written here by the driver
    assert (tmp_path / "ray" / picture).read_bytes() == (tmp_path / "local" / picture).read_bytes()
    assert local_ray.is_initialized()  # the test's instance, left running


@pytest.fixture(scope="module")
def sweep(local_ray, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "sweep"
    argv = ["--grid", "radius=15,20", "--seeds", "3", "--out", str(out), "--", *TINY]
    return out, sweep_epuck.main(argv)


def test_a_sweep_trial_is_the_train_epuck_run_of_its_settings(sweep, tmp_path):
    out, result = sweep
    assert [(t["radius"], t["seed"]) for t in result["trials"]] == [(15, 3), (20, 3)]
    for trial in result["trials"]:
        assert trial["error"] is None
        config = {"radius": trial["radius"], "seed": trial["seed"]}
        folder = out / "runs" / sweep_epuck.trial_name(config)
        assert trial["run_folder"] == str(folder)
        alone = tmp_path / sweep_epuck.trial_name(config)
        summary = train_epuck.main(sweep_epuck.trial_argv(config, TINY, alone))
        assert trial["success_rate"] == summary["success_rate"]
        swept = json.loads((folder / "summary.json").read_text())
        assert without_timings(swept) == without_timings(json.loads(json.dumps(summary)))
        for key in ("tree", "q_table", "codebook"):
            assert json.loads((folder / "model.json").read_text())[key] == \
                json.loads((alone / "model.json").read_text())[key], key
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert [row["radius"] for row in rows] == ["15", "20"]
    best = result["best"]
    assert best["mean_success_rate"] == max(t["success_rate"] for t in result["trials"])
    assert "**Best configuration:**" in (out / "results.md").read_text()


def test_the_sweep_resumes_from_tunes_state_without_rerunning(sweep):
    out, result = sweep
    summaries = sorted((out / "runs").glob("*/summary.json"))
    stamps = [path.stat().st_mtime_ns for path in summaries]
    again = sweep_epuck.main(["--out", str(out), "--resume"])
    assert without_timings(again["trials"]) == without_timings(result["trials"])
    assert [path.stat().st_mtime_ns for path in summaries] == stamps


def test_bad_sweep_flags_fail_in_one_line_before_any_work(tmp_path, capsys):
    for argv in (["--grid", "radius=abc"], ["--grid", "radiuss=15"], ["--grid", "radius=500"],
                 ["--", "--out", "x"], ["--out", str(tmp_path / "none"), "--resume"]):
        with pytest.raises(SystemExit) as stop:
            sweep_epuck.main(argv)
        assert stop.value.code == 2, argv
        assert len(capsys.readouterr().err.strip().splitlines()) == 1, argv
    assert list(tmp_path.iterdir()) == []


def test_the_dry_run_prints_the_default_grid(capsys):
    planned = sweep_epuck.main(["--dry-run"])
    n = len(sweep_epuck.DEFAULT_SEEDS)
    for values in sweep_epuck.DEFAULT_GRID.values():
        n *= len(values)
    assert len(planned["trials"]) == n
    assert capsys.readouterr().out.startswith(f"{n} trials")
