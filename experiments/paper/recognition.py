"""Paper III.C: recognition of 100 objects, one image each."""

from __future__ import annotations

from experiments import train_coil
from experiments.paper.common import Job, agent_config, recognition_run
from experiments.paper.report import Report
from experiments.paper.runner import Figure

KEYS = ("accuracy", "n_states", "n_nodes", "avg_depth", "phases", "wall_seconds")
PAPER = {"accuracy": "1 (all 100 classified)"}
"""The numbers the paper gives; the other measures it does not."""


def run(job: Job) -> dict:
    settings = job.profile.settings
    task = train_coil.RecognitionTask(n_objects=settings["recognition_objects"])
    config = agent_config(
        job,
        **{
            **train_coil.RECOGNITION_DEFAULTS,
            "max_episodes": settings["recognition_episodes"],
            "max_iterations": settings["recognition_iterations"],
        },
    )
    return recognition_run(task, config)


def report(results: Report) -> None:
    n_classes = results.values("recognition", "", "n_classes")
    rows = [(k, PAPER.get(k, "n/a"), results.mean_std("recognition", "", k)) for k in KEYS]
    results.table(
        f"III.C: recognition of {int(n_classes[0])} objects",
        rows,
        ["One image per object, q = 8, 5 codewords, r = 10; accuracy is greedy, over every image."],
    )


FIGURE = Figure(
    "recognition",
    ("",),
    cost=6,
    run=run,
    report=report,
    settings={
        "full": {
            "recognition_objects": 100,
            "recognition_episodes": train_coil.RECOGNITION_DEFAULTS["max_episodes"],
            "recognition_iterations": 30,
        },
        "quick": {
            "recognition_objects": 5,
            "recognition_episodes": 60,
            "recognition_iterations": 3,
        },
    },
)
