"""Fig. 7b (paper III.E): recognition of 16 natural scenes with f1 and f2."""

from __future__ import annotations

from experiments import train_coil
from experiments.paper.common import agent_config, recognition_run
from experiments.paper.report import Report, mean_std
from experiments.paper.runner import Figure, Job

VARIANTS = ("f1", "f2")


def run(job: Job) -> dict:
    task = train_coil.RecognitionTask(
        image_source="scenes", n_objects=16, n_views=job.profile.scene_views
    )
    settings = job.profile.settings
    config = agent_config(
        job,
        **{
            **train_coil.RECOGNITION_DEFAULTS,
            "radius": 50,
            "n_codewords": 5,
            "extractor": job.variant,
            "max_episodes": settings["fig7b_episodes"],
            "max_iterations": settings["fig7b_iterations"],
        },
    )
    return recognition_run(task, config)


def report(results: Report) -> None:
    keys = ("n_states", "n_nodes", "phases", "accuracy", "sri")
    title = f"Fig. 7b: recognition of 16 scenes x {results.profile.scene_views} views"
    found = results.bar_figure("fig7b", VARIANTS, ["f1", "f2"], keys, title, "fig7b.png")
    rows = [
        (f"{v}: {k}", "bar chart" if k != "accuracy" else "n/a", mean_std(found[(v, k)]))
        for v in VARIANTS
        for k in keys
    ]
    results.table(
        "Fig. 7b: recognition of 16 scenes",
        rows,
        [
            "Paper: f2 gives fewer leaves, nodes and phases (more generalisation). Plot: `fig7b.png`."
        ],
    )


FIGURE = Figure(
    "fig7b",
    VARIANTS,
    cost=3,
    run=run,
    report=report,
    settings={
        "full": {"fig7b_episodes": 500, "fig7b_iterations": 30},
        "quick": {"fig7b_episodes": 20, "fig7b_iterations": 1},
    },
)
