"""Fig. 7a (paper III.E): invariance of f1, f2 and RLVC, navigation over natural scenes.

Beside the paper's variants, ``anchored``: f2 words at saccades anchored to the image's
salient point, section V's proposed cure (learner/anchor.py; docs/algorithm.md,
'Anchored saccades'); ``anchored-registered``: the same, anchored to the reference scene the
view's keypoints register to (``anchor_kind="registered"``)."""

from __future__ import annotations

import numpy as np

from experiments import train_gridworld
from experiments.paper.common import (
    ANCHORED_VARIANTS,
    Job,
    fig7_perception,
    gridworld_config,
    gridworld_run,
)
from experiments.paper.report import Report, mean_std
from experiments.paper.runner import Figure

VARIANTS = ("f1", "f2", "rlvc", "rlvc-own", "anchored", "anchored-registered")
RLVC_OWN_CODEWORDS = 50
"""The extra RLVC run (``rlvc-own``): with the paper's 5 codewords nearly every word occurs in
every 640x480 view, so presence tests cannot tell the cells apart; RLVC gets a codebook of its own."""
NAMES = {
    "f1": "f1",
    "f2": "f2",
    "rlvc": "RLVC",
    "rlvc-own": f"RLVC, {RLVC_OWN_CODEWORDS} codewords",
    "anchored": "f2, anchored saccades",
    "anchored-registered": "f2, registered anchor",
}
SACCADE_TREE_VARIANTS = ("f1", "f2", "anchored", "anchored-registered")
"""The variants that perceive through FOAs (RLVC's perception cost is compared with theirs)."""


def word_presence(agent, env, n_views: int) -> dict:
    """What RLVC's tests can see: how often each codeword occurs in the free cells' views."""
    grid = env.unwrapped
    bags = [
        agent.extractor_.bag_of_words(grid.cell_image(cell, view))
        for cell in grid.free_cells()
        for view in range(n_views)
    ]
    n_words = agent.codebook_.n_codewords
    return {
        "views": len(bags),
        "present_fraction": sum(len(bag) for bag in bags) / (len(bags) * n_words),
        "distinct_bags": len(set(bags)),
    }


def run(job: Job) -> dict:
    method = "rlvc" if job.variant.startswith("rlvc") else "saccade-tree"
    task = train_gridworld.GridworldTask(
        image_source="scenes", n_views=job.profile.scene_views, method=method
    )
    settings = job.profile.settings
    config = gridworld_config(
        job,
        radius=50,
        n_codewords=RLVC_OWN_CODEWORDS if job.variant == "rlvc-own" else 5,
        **fig7_perception(job.variant),
        max_episodes=settings["fig7a_episodes"],
        max_iterations=settings["fig7a_iterations"],
    )
    agent, env, summary = gridworld_run(task, config)
    if method == "rlvc":
        summary["word_presence"] = word_presence(agent, env, job.profile.scene_views)
    return summary


def variant_rows(results: Report, variant: str, found: dict, keys) -> list[tuple]:
    """The bar-chart measures of one variant, RLVC's word presence, greedy success."""
    name = NAMES[variant]
    rows = [(f"{name}: {key}", "bar chart", mean_std(found[(variant, key)])) for key in keys]
    if variant.startswith("rlvc"):
        presence = results.values("fig7a", variant, "word_presence.present_fraction")
        bags = results.values("fig7a", variant, "word_presence.distinct_bags")
        views = results.values("fig7a", variant, "word_presence.views")
        rows.append(
            (
                f"{name}: words present in a view / distinct bags of words",
                "n/a",
                f"{mean_std(presence)} of the codewords / {mean_std(bags)} bags over "
                f"{int(views[0]) if views else 0} views",
            )
        )
    solved = results.values("fig7a", variant, "greedy_success_rate")
    optimal = results.values("fig7a", variant, "policy_optimal_fraction")
    rows.append(
        (
            f"{name}: greedy success / optimal policy",
            "solves the task in all cases",
            f"{mean_std(solved)} / {mean_std(optimal)}; "
            f"{sum(s == 1.0 for s in solved)} of {len(solved)} runs reach the goal from every start",
        )
    )
    return rows


def perception_rows(results: Report) -> list[tuple]:
    """RLVC's perception cost per decision over each Saccade-Tree variant's, and each one's own."""
    measure = "greedy_perception_per_decision"
    pixels = {v: results.values("fig7a", v, f"{measure}.pixels") for v in VARIANTS}
    seconds = {v: results.values("fig7a", v, f"{measure}.seconds") for v in VARIANTS}
    rows = []
    for rlvc in ("rlvc", "rlvc-own"):
        # A one-leaf RLVC tree perceives nothing; compare the runs whose tree tests something.
        testing = [i for i, p in enumerate(pixels[rlvc]) if p > 0]
        rlvc_pixels = np.mean([pixels[rlvc][i] for i in testing]) if testing else 0.0
        rlvc_seconds = np.mean([seconds[rlvc][i] for i in testing]) if testing else 0.0
        for variant in SACCADE_TREE_VARIANTS:
            if pixels[variant] and testing:
                rows.append(
                    (
                        f"perception cost per decision, {NAMES[rlvc]} / {variant}",
                        "RLVC costs more",
                        f"pixels x{rlvc_pixels / np.mean(pixels[variant]):.3g}, SIFT seconds "
                        f"x{rlvc_seconds / np.mean(seconds[variant]):.3g} (RLVC: the "
                        f"{len(testing)} of {len(pixels[rlvc])} runs whose tree has a test)",
                    )
                )
    for variant in SACCADE_TREE_VARIANTS:
        foas = results.values("fig7a", variant, f"{measure}.extractions")
        anchor = " and 1 anchor" if variant in ANCHORED_VARIANTS else ""
        if pixels[variant]:
            rows.append(
                (
                    f"{NAMES[variant]}: perception cost per decision",
                    "n/a",
                    f"{mean_std(pixels[variant])} pixels, {mean_std(foas)} FOAs{anchor}, "
                    f"{mean_std([1e3 * s for s in seconds[variant]])} ms of SIFT"
                    + (" and anchor" if anchor else ""),
                )
            )
    return rows


def report(results: Report) -> None:
    keys = ("sri", "n_states", "avg_depth")
    title = f"Fig. 7a: 4x4 grid of natural scenes, {results.profile.scene_views} views, r = 50, 5 codewords"
    # Short enough for six bars side by side.
    short = {
        "rlvc-own": f"RLVC-{RLVC_OWN_CODEWORDS}",
        "anchored": "f2\nanchored",
        "anchored-registered": "f2\nregistered",
    }
    labels = [short.get(v, NAMES[v]) for v in VARIANTS]
    found = results.bar_figure("fig7a", VARIANTS, labels, keys, title, "fig7a.png")
    rows = [row for variant in VARIANTS for row in variant_rows(results, variant, found, keys)]
    rows += [
        (
            f"{NAMES[variant]} minus f2: sri, paired by seed",
            "n/a",
            results.difference("fig7a", variant, "f2", "sri"),
        )
        for variant in ANCHORED_VARIANTS
    ]
    results.table(
        "Fig. 7a: invariance, navigation over natural scenes",
        rows + perception_rows(results),
        [
            "Paper: f2 more invariant (lower SRI) than f1, RLVC lowest SRI at more computation, "
            "depths nearly equal. SRI over the free cells' views; perception cost measured "
            "with the word cache off, one greedy decision per view. Plot: `fig7a.png`. "
            f"`RLVC, {RLVC_OWN_CODEWORDS} codewords` is not in the paper: with 5 codewords nearly "
            "every word occurs somewhere in every view, so RLVC's presence tests cannot tell "
            f"the cells apart; with a codebook of {RLVC_OWN_CODEWORDS} words of its own they can. "
            "`f2, anchored saccades` is not in the paper either: section V's proposal, f2 words "
            "at FOAs placed at offsets from each view's salient anchor instead of fixed pixels "
            "(docs/algorithm.md, 'Anchored saccades'); its perception cost includes the anchor's. "
            "`f2, registered anchor`: the same, the anchor that of the reference scene the view's "
            "keypoints register to (references from the codebook's images)."
        ],
    )


FIGURE = Figure(
    "fig7a",
    VARIANTS,
    cost=4,
    run=run,
    report=report,
    settings={
        "full": {"fig7a_episodes": 100, "fig7a_iterations": 20},
        "quick": {"fig7a_episodes": 5, "fig7a_iterations": 1},
    },
)
