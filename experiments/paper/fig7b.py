"""Fig. 7b (paper III.E): recognition of 16 natural scenes with f1 and f2.

Beside them, ``anchored``: f2 words at saccades anchored to each image's salient point,
section V's proposed cure (learner/anchor.py; docs/algorithm.md, 'Anchored saccades'), and
``anchored-registered``: the same, anchored to the reference scene the view's keypoints
register to (``anchor_kind="registered"``)."""

from __future__ import annotations

from experiments import train_coil
from experiments.paper.common import (
    ANCHORED_VARIANTS,
    Job,
    agent_config,
    fig7_perception,
    recognition_run,
)
from experiments.paper.report import Report, mean_std
from experiments.paper.runner import Figure

VARIANTS = ("f1", "f2", "anchored", "anchored-registered")
LABELS = ("f1", "f2", "f2, anchored", "f2, registered anchor")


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
            **fig7_perception(job.variant),
            "max_episodes": settings["fig7b_episodes"],
            "max_iterations": settings["fig7b_iterations"],
        },
    )
    return recognition_run(task, config)


def report(results: Report) -> None:
    keys = ("n_states", "n_nodes", "phases", "accuracy", "sri")
    title = f"Fig. 7b: recognition of 16 scenes x {results.profile.scene_views} views"
    labels = [label.replace(", ", "\n") for label in LABELS]
    found = results.bar_figure("fig7b", VARIANTS, labels, keys, title, "fig7b.png")
    rows = []
    for variant, label in zip(VARIANTS, LABELS, strict=True):
        rows += [
            (
                f"{label}: {k}",
                "bar chart" if k != "accuracy" else "n/a",
                mean_std(found[(variant, k)]),
            )
            for k in keys
        ]
        pixels = results.values("fig7b", variant, "greedy_perception_per_decision.pixels")
        foas = results.values("fig7b", variant, "greedy_perception_per_decision.extractions")
        if pixels:
            rows.append(
                (
                    f"{label}: perception cost per decision",
                    "n/a",
                    f"{mean_std(pixels)} pixels, {mean_std(foas)} FOAs"
                    + (" and 1 anchor" if variant in ANCHORED_VARIANTS else ""),
                )
            )
    rows += [
        (f"{LABELS[VARIANTS.index(variant)]} minus f2: {key}, paired by seed", "n/a",
         results.difference("fig7b", variant, "f2", key))
        for variant in ANCHORED_VARIANTS
        for key in ("sri", "accuracy")
    ]
    results.table(
        "Fig. 7b: recognition of 16 scenes",
        rows,
        [
            "Paper: f2 gives fewer leaves, nodes and phases (more generalisation). "
            "Plot: `fig7b.png`. "
            "`f2, anchored` is not in the paper: section V's proposal, f2 words at FOAs placed "
            "at offsets from each view's salient anchor (docs/algorithm.md, 'Anchored saccades'), "
            "`f2, registered anchor` the same with the anchor of the reference scene the view "
            "registers to; "
            "perception cost with the word cache off, one greedy decision per view."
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
