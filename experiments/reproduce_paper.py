#!/usr/bin/env python
"""Every experiment of the paper's section III but the e-puck, over several seeds, in parallel.

Figures 2-7 and the 100-object recognition of III.C; each run is one process
job (a pure function of its experiment, variant and seed, so the numbers are
the same whatever ``--jobs``). The output folder gets one plot per figure, the
Fig. 5 and Fig. 6 trees, ``results.json`` (every run's numbers) and
``results.md`` (for each figure the paper's number beside ours, mean ± std
over seeds).

Examples::

    python scripts/reproduce_paper.py --jobs 2                     # everything, 5 seeds
    python scripts/reproduce_paper.py --quick --out /tmp/paper     # a small end-to-end check (CI)
    python scripts/reproduce_paper.py --only fig2,fig5 --seeds 0,1,2

Where the paper is silent (the Fig. 3 obstacle layout, the episodes of
recognition, which image replaces cell 15 in Fig. 6) the choices are the
constants below and are written into results.md.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from experiments import train_coil, train_gridworld
from experiments.plots import draw_tree
from learner import AgentConfig
from learner.evaluation import policy_optimality
from learner.jsonable import to_jsonable
from learner.tabular import TabularQAgent
from sim.gridworld import VisualGridworldEnv

EXPERIMENTS = ("fig2", "fig3", "fig4", "fig5", "fig6", "fig7a", "fig7b", "recognition")

FIG3_OBSTACLES = (
    13,
    14,
    15,
    24,
    36,
    37,
    38,
    42,
    52,
    55,
    56,
    63,
    68,
    69,
    72,
    77,
    84,
    85,
    88,
    91,
    96,
)
"""Our 10 x 10 layout for Fig. 3 (the paper shows a picture, not the cells): 21 obstacles in
short walls, goal 100, every free cell reaches it, the farthest in 18 steps."""
FIG3_GOAL = 100
FIG5_SHARED_CELLS = (2, 5, 12, 15)
"""Cells with different best actions that show one object (paper III.B)."""
FIG6_CELL = 15
"""The cell whose image is replaced after convergence (paper III.D)."""

RLVC_OWN_CODEWORDS = 50
"""Fig. 7a's extra RLVC run: with the paper's 5 codewords nearly every word occurs in every
640x480 view, so presence tests cannot tell the cells apart; RLVC gets a codebook of its own."""


@dataclass(frozen=True)
class Profile:
    """Episode counts and sizes of one mode (full: the paper's settings; quick: a smoke run)."""

    seeds: tuple
    gridworld_episodes: int
    gridworld_iterations: int
    fig3_episodes: int
    fig3_iterations: int
    tabular_episodes: int
    scene_views: int
    fig7a_episodes: int
    fig7a_iterations: int
    fig7b_episodes: int
    fig7b_iterations: int
    recognition_objects: int
    recognition_episodes: int
    recognition_iterations: int
    codebook_images: int = 0
    """Images for the codebook's k-means; 0: each task's default (gridworld 40, recognition 100)."""


PROFILES = {
    "full": Profile(
        seeds=(0, 1, 2, 3, 4),
        gridworld_episodes=100,
        gridworld_iterations=30,
        fig3_episodes=400,
        fig3_iterations=30,
        tabular_episodes=100,
        scene_views=5,
        fig7a_episodes=100,
        fig7a_iterations=20,
        fig7b_episodes=500,
        fig7b_iterations=30,
        recognition_objects=100,
        recognition_episodes=train_coil.RECOGNITION_DEFAULTS["max_episodes"],
        recognition_iterations=30,
    ),
    "quick": Profile(
        seeds=(0, 1),
        gridworld_episodes=20,
        gridworld_iterations=3,
        fig3_episodes=10,
        fig3_iterations=1,
        tabular_episodes=30,
        scene_views=2,
        fig7a_episodes=5,
        fig7a_iterations=1,
        fig7b_episodes=20,
        fig7b_iterations=1,
        recognition_objects=5,
        recognition_episodes=60,
        recognition_iterations=3,
        codebook_images=10,
    ),
}


@dataclass(frozen=True)
class Job:
    """One run: an experiment's variant at one seed."""

    experiment: str
    variant: str
    seed: int
    profile: Profile
    out: str


# ----------------------------------------------------------------------------- jobs


def agent_config(job: Job, **settings) -> AgentConfig:
    """The job's seed and the profile's codebook size over the given settings."""
    if job.profile.codebook_images:
        settings["codebook_images"] = job.profile.codebook_images
    return AgentConfig(seed=job.seed, **settings)


def gridworld_config(job: Job, **settings) -> AgentConfig:
    profile = job.profile
    settings.setdefault("max_episodes", profile.gridworld_episodes)
    settings.setdefault("max_iterations", profile.gridworld_iterations)
    return agent_config(job, **settings)


def gridworld_run(task, config) -> tuple:
    agent, env, wall = train_gridworld.learn(task, config)
    return agent, env, {**train_gridworld.evaluate(agent, env), "wall_seconds": wall}


def policy_curve(agent) -> list[list[float]]:
    """(episodes so far, mean return) at the end of each policy (tree-fixed) phase, Fig. 4b."""
    episodes = agent.config.max_episodes
    return [
        [(index + 1) * episodes, record["mean_return"]]
        for index, record in enumerate(agent.curve_)
        if record["kind"] == "policy"
    ]


def tabular_greedy_return(agent, env) -> dict:
    """Greedy rollouts of the tabular agent from every free cell (it reads the position)."""
    grid = env.unwrapped
    returns, successes = [], 0
    for cell in grid.free_cells():
        _, info = env.reset(options={"cell": cell})
        total, terminated, truncated = 0.0, False, False
        while not (terminated or truncated):
            _, reward, terminated, truncated, info = env.step(agent.act(info))
            total += float(reward)
        returns.append(total)
        successes += bool(terminated and total > 0)
    optimal = sum(agent.act({"cell": c}) in grid.optimal_actions(c) for c in grid.free_cells())
    return {
        "mean_greedy_return": float(np.mean(returns)),
        "greedy_success_rate": successes / len(returns),
        "policy_optimal_fraction": optimal / len(grid.free_cells()),
    }


def leaves_reached_at(agent, env, cell: int) -> set[int]:
    """Leaves the agent's greedy rollouts (from every start) reach while standing on ``cell``."""
    grid = env.unwrapped
    found = set()
    for start in grid.free_cells():
        observation, info = env.reset(options={"cell": start})
        agent.begin_episode()
        for _ in range(100):
            traversal, action = agent.decide(observation)
            if info["cell"] == cell:
                found.add(traversal.leaf)
            observation, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
    return found


def leaves_by_cell(agent, env) -> dict[int, set[int]]:
    grid = env.unwrapped
    return {cell: leaves_reached_at(agent, env, cell) for cell in grid.free_cells()}


def unseen_object(env) -> np.ndarray:
    """The lowest-numbered generated object that no cell shows (Fig. 6's new image)."""
    from sim.objects import N_OBJECTS, object_image

    used = {index for index in env.unwrapped.cell_to_image_index.values() if index is not None}
    return object_image(min(set(range(N_OBJECTS)) - used))


def run_fig2(job: Job) -> dict:
    task = train_gridworld.GridworldTask(condition=int(job.variant))
    return gridworld_run(task, gridworld_config(job))[2]


def run_fig3(job: Job) -> dict:
    task = train_gridworld.GridworldTask(size=10, obstacles=FIG3_OBSTACLES, goal=FIG3_GOAL)
    config = gridworld_config(
        job,
        max_episodes=job.profile.fig3_episodes,
        max_iterations=job.profile.fig3_iterations,
        extractor="f2",
    )
    return gridworld_run(task, config)[2]


def run_fig4(job: Job) -> dict:
    # The Fig. 1 grid: 11 distinct objects (condition 2), as in the paper's Fig. 4 comparison.
    task = train_gridworld.GridworldTask(condition=2)
    config = gridworld_config(job)
    agent, _, summary = gridworld_run(task, config)
    tabular = TabularQAgent(
        config.learning_rate,
        config.discount,
        config.epsilon,
        job.profile.tabular_episodes,
        job.seed,
    )
    env = task.make_env()
    tabular.learn(env)
    return {
        "saccade_tree": {**summary, "policy_curve": policy_curve(agent)},
        "tabular": {
            **tabular.summary(),
            **tabular_greedy_return(tabular, env),
            "grid_cells": env.unwrapped.size**2,
            "curve": tabular.curve_,
        },
    }


def fig5_config(job: Job, history: bool) -> AgentConfig:
    """Fig. 5's settings: history depth 1 with candidates relative to the last FOA (its caption)."""
    if history:
        return gridworld_config(job, history_depth=1, candidate_mode="relative")
    return gridworld_config(job)


def run_fig5(job: Job) -> dict:
    task = train_gridworld.GridworldTask(shared_cells=FIG5_SHARED_CELLS)
    history = job.variant != "no-history"
    agent, env, summary = gridworld_run(task, fig5_config(job, history))
    if history and job.seed == job.profile.seeds[0]:
        draw_tree(
            agent,
            Path(job.out) / f"fig5_tree_seed{job.seed}.png",
            train_gridworld.cell_labels(agent, env),
            title=f"Fig. 5, seed {job.seed}: history depth 1, relative candidates",
        )
    return summary


def run_fig6(job: Job) -> dict:
    """Fig. 5's history grid; after learning, cell 15 shows an unseen object; learning goes on."""
    task = train_gridworld.GridworldTask(shared_cells=FIG5_SHARED_CELLS)
    config = fig5_config(job, history=True)
    agent, env, before = gridworld_run(task, config)
    leaves_before = set(agent.tree_.leaves())
    reached_before = leaves_by_cell(agent, env)
    only_old_image = reached_before[FIG6_CELL] - set().union(
        *(leaves for cell, leaves in reached_before.items() if cell != FIG6_CELL)
    )
    out = Path(job.out)
    labels = train_gridworld.cell_labels(agent, env)
    draw_tree(agent, out / f"fig6_before_seed{job.seed}.png", labels, title="before the change")
    env.unwrapped.set_cell_image(FIG6_CELL, unseen_object(env))
    started = time.perf_counter()
    agent.learn(env)
    wall = time.perf_counter() - started
    after = policy_optimality(agent, env)
    leaves_after = set(agent.tree_.leaves())
    kept = [leaf for leaf in sorted(only_old_image) if leaf in leaves_after]
    reached_after = set().union(*leaves_by_cell(agent, env).values())
    labels = train_gridworld.cell_labels(agent, env)
    draw_tree(agent, out / f"fig6_after_seed{job.seed}.png", labels, title="after the change")
    return {
        "before": before,
        "after_policy_optimal_fraction": after["rollout_after_first"],
        "after_mean_greedy_return": after["mean_return"],
        "after_summary": agent.summary(),
        "new_leaves": len(leaves_after - leaves_before),
        "old_only_leaves": sorted(only_old_image),
        "old_only_leaves_removed": sum(leaf not in leaves_after for leaf in only_old_image),
        # why pruning kept the others: the relearning reached them (visits), or greedy rollouts still do
        "old_only_leaves_kept_visited": [leaf for leaf in kept if agent.visits_.get(leaf, 0) > 0],
        "old_only_leaves_kept_reached_greedy": [leaf for leaf in kept if leaf in reached_after],
        "cell15_leaves_after": sorted(leaves_reached_at(agent, env, FIG6_CELL)),
        "relearn_wall_seconds": wall,
    }


def run_fig7a(job: Job) -> dict:
    method = "rlvc" if job.variant.startswith("rlvc") else "saccade-tree"
    task = train_gridworld.GridworldTask(
        image_source="scenes", n_views=job.profile.scene_views, method=method
    )
    config = gridworld_config(
        job,
        radius=50,
        n_codewords=RLVC_OWN_CODEWORDS if job.variant == "rlvc-own" else 5,
        extractor="f2" if method == "rlvc" else job.variant,
        max_episodes=job.profile.fig7a_episodes,
        max_iterations=job.profile.fig7a_iterations,
    )
    agent, env, summary = gridworld_run(task, config)
    if method == "rlvc":
        summary["word_presence"] = word_presence(agent, env, job.profile.scene_views)
    return summary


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


def recognition_run(task, config) -> dict:
    agent, env, wall = train_coil.learn(task, config)
    return {**train_coil.evaluate(agent, env), "wall_seconds": wall}


def run_fig7b(job: Job) -> dict:
    task = train_coil.RecognitionTask(
        image_source="scenes", n_objects=16, n_views=job.profile.scene_views
    )
    config = agent_config(
        job,
        **{
            **train_coil.RECOGNITION_DEFAULTS,
            "radius": 50,
            "n_codewords": 5,
            "extractor": job.variant,
            "max_episodes": job.profile.fig7b_episodes,
            "max_iterations": job.profile.fig7b_iterations,
        },
    )
    return recognition_run(task, config)


def run_recognition(job: Job) -> dict:
    profile = job.profile
    task = train_coil.RecognitionTask(n_objects=profile.recognition_objects)
    config = agent_config(
        job,
        **{
            **train_coil.RECOGNITION_DEFAULTS,
            "max_episodes": profile.recognition_episodes,
            "max_iterations": profile.recognition_iterations,
        },
    )
    return recognition_run(task, config)


RUNNERS = {
    "fig2": run_fig2,
    "fig3": run_fig3,
    "fig4": run_fig4,
    "fig5": run_fig5,
    "fig6": run_fig6,
    "fig7a": run_fig7a,
    "fig7b": run_fig7b,
    "recognition": run_recognition,
}
VARIANTS = {
    "fig2": ("1", "2", "3", "4"),
    "fig3": ("",),
    "fig4": ("",),
    "fig5": ("no-history", "history"),
    "fig6": ("",),
    "fig7a": ("f1", "f2", "rlvc", "rlvc-own"),
    "fig7b": ("f1", "f2"),
    "recognition": ("",),
}


def run_job(job: Job) -> dict:
    """One job in a worker process: its numbers, JSON-ready, and its wall time."""
    started = time.perf_counter()
    result = RUNNERS[job.experiment](job)
    return {
        "experiment": job.experiment,
        "variant": job.variant,
        "seed": job.seed,
        "result": to_jsonable(result),
        "job_seconds": time.perf_counter() - started,
    }


def run_jobs(jobs: list[Job], n_workers: int) -> list[dict]:
    """Run every job, in ``n_workers`` processes (1: in this one); results in job order."""
    if n_workers <= 1:
        return [_report(run_job(job), index, len(jobs)) for index, job in enumerate(jobs)]
    # Longest first (a 100-object recognition takes the longest), so the pool ends together.
    order = sorted(range(len(jobs)), key=lambda i: -_expected_cost(jobs[i]))
    results: list[dict | None] = [None] * len(jobs)
    # "spawn": a forked child of a process that already ran OpenCV can deadlock in its thread pool.
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=n_workers, mp_context=context) as pool:
        futures = {pool.submit(run_job, jobs[i]): i for i in order}
        for done, future in enumerate(as_completed(futures)):
            results[futures[future]] = _report(future.result(), done, len(jobs))
    return results


def _expected_cost(job: Job) -> int:
    return {"recognition": 6, "fig3": 5, "fig7a": 4, "fig7b": 3, "fig6": 2}.get(job.experiment, 1)


def _report(record: dict, index: int, total: int) -> dict:
    print(
        f"[{index + 1}/{total}] {record['experiment']} {record['variant'] or '-'} "
        f"seed {record['seed']}: {record['job_seconds']:.0f} s",
        flush=True,
    )
    return record


# ------------------------------------------------------------------- figures and table


def values(records, experiment, variant, key):
    """``key`` (dotted path) of every seed's result of one experiment's variant."""
    found = []
    for record in records:
        if record["experiment"] == experiment and record["variant"] == variant:
            value = record["result"]
            for part in key.split("."):
                value = value[part]
            found.append(float(value))
    return found


def mean_std(numbers) -> str:
    if not numbers:
        return "n/a"
    array = np.asarray(numbers, dtype=np.float64)
    return f"{array.mean():.3g} ± {array.std():.2g}"


def bars(axes, labels, series, ylabel, paper=None):
    """Mean ± std bars (std over seeds), each seed's value as a dot, the paper's value as a tick."""
    positions = np.arange(len(labels))
    means = [np.mean(s) if s else np.nan for s in series]
    spreads = [np.std(s) if s else 0.0 for s in series]
    axes.bar(positions, means, yerr=spreads, capsize=4, color="tab:blue", alpha=0.6)
    for position, numbers in zip(positions, series, strict=True):
        axes.scatter([position] * len(numbers), numbers, color="k", s=8, zorder=3)
    if paper is not None:
        for position, value in zip(positions, paper, strict=True):
            if value is not None:
                axes.scatter([position], [value], marker="_", s=400, color="tab:red", zorder=4)
    axes.set_xticks(positions, labels)
    axes.set_ylabel(ylabel)


def save(figure, path: Path) -> None:
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


class Report:
    """Collects results.md's sections and draws the figures into the output folder."""

    def __init__(self, records, out: Path, profile_name: str, profile: Profile):
        self.records, self.out, self.profile = records, out, profile
        self.lines = [
            "# Saccade-Tree: the paper's section III reproduced",
            "",
            f"Mode `{profile_name}`, seeds {', '.join(map(str, profile.seeds))}; "
            "mean ± std (population) "
            "over seeds. Images: the project's generated COIL-100 stand-in objects and the "
            "scikit-image natural scenes (SPEC.md 6), not the paper's own images.",
            "",
        ]

    def done(self, experiment) -> bool:
        return any(r["experiment"] == experiment for r in self.records)

    def bar_figure(self, experiment, labels, keys, title, name):
        """Three bar panels (one per key) of ``experiment``'s variants; returns the values found."""
        variants = VARIANTS[experiment]
        found = {(v, k): values(self.records, experiment, v, k) for v in variants for k in keys}
        figure, axes = plt.subplots(1, 3, figsize=(10, 3.2))
        for panel, key in zip(axes, keys[:3], strict=True):
            bars(panel, labels, [found[(v, key)] for v in variants], key)
        figure.suptitle(title)
        save(figure, self.out / name)
        return found

    def table(self, title, rows, notes=()):
        self.lines += [f"## {title}", "", "| measure | paper | ours |", "|---|---|---|"]
        self.lines += [f"| {name} | {paper} | {ours} |" for name, paper, ours in rows]
        self.lines += ["", *notes, ""] if notes else [""]

    def fig2(self):
        conditions = VARIANTS["fig2"]
        states = [values(self.records, "fig2", c, "n_states") for c in conditions]
        depth = [values(self.records, "fig2", c, "avg_depth") for c in conditions]
        optimal = [values(self.records, "fig2", c, "policy_optimal_fraction") for c in conditions]
        figure, (top, bottom) = plt.subplots(2, 1, figsize=(5, 6), sharex=True)
        labels = [f"condition {c}" for c in conditions]
        bars(top, labels, states, "states (leaves)", paper=[None, None, None, 2])
        bars(bottom, labels, depth, "average depth", paper=[None, None, None, 1])
        top.set_title("Fig. 2: 4x4 grid, obstacles 6, 11, goal 16")
        save(figure, self.out / "fig2.png")
        rows = []
        for index, condition in enumerate(conditions):
            paper_states, paper_depth = (
                ("2", "1") if condition == "4" else ("bar chart", "bar chart")
            )
            rows += [
                (f"condition {condition}: states", paper_states, mean_std(states[index])),
                (f"condition {condition}: average depth", paper_depth, mean_std(depth[index])),
                (
                    f"condition {condition}: optimal policy",
                    "1 (all cases)",
                    mean_std(optimal[index]),
                ),
            ]
        self.table(
            "Fig. 2: sharing conditions",
            rows,
            ["Plot: `fig2.png`. The paper gives condition 4's numbers in the text only."],
        )

    def fig3(self):
        keys = ("phases", "n_states", "avg_depth", "policy_optimal_fraction")
        found = {key: values(self.records, "fig3", "", key) for key in keys}
        paper = {"phases": 9, "n_states": 68, "avg_depth": 3.6, "policy_optimal_fraction": 1}
        figure, axes = plt.subplots(1, 4, figsize=(10, 3))
        for panel, key in zip(axes, keys, strict=True):
            bars(panel, ["ours"], [found[key]], key, paper=[paper[key]])
        figure.suptitle("Fig. 3: 10x10 grid, max_episodes 400, f2 (red: paper)")
        save(figure, self.out / "fig3.png")
        grid = VisualGridworldEnv(10, FIG3_OBSTACLES, FIG3_GOAL, render_mode="rgb_array")
        grid.reset(seed=0)
        plt.imsave(self.out / "fig3_grid.png", grid.render())
        names = {
            "phases": "phases",
            "n_states": "states",
            "avg_depth": "average depth",
            "policy_optimal_fraction": "optimal policy",
        }
        self.table(
            "Fig. 3: 10x10 grid",
            [(names[k], str(paper[k]), mean_std(found[k])) for k in keys],
            [
                f"Our layout (`fig3_grid.png`): obstacles {', '.join(map(str, FIG3_OBSTACLES))}, "
                f"goal {FIG3_GOAL}. Plot: `fig3.png`."
            ],
        )

    def fig4(self):
        records = [r for r in self.records if r["experiment"] == "fig4"]
        figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
        curves = np.array([r["result"]["tabular"]["curve"] for r in records])
        mean_curve = curves.mean(axis=0)
        window = min(10, len(mean_curve))
        smooth = np.convolve(mean_curve, np.ones(window) / window, mode="valid")
        left.plot(np.arange(1, len(mean_curve) + 1), mean_curve, color="0.7", label="return")
        left.plot(np.arange(window, len(mean_curve) + 1), smooth, "k", label=f"mean of {window}")
        reference = float(np.mean(curves[:, -window:]))
        left.axhline(reference, color="tab:red", lw=1, label="final average")
        left.set_xlabel("episode")
        left.set_ylabel("return (mean over seeds)")
        left.set_title("a) tabular Q-learning on the position")
        left.legend(fontsize=8)
        for record in records:
            points = np.array(record["result"]["saccade_tree"]["policy_curve"])
            right.plot(
                points[:, 0], points[:, 1], "o-", ms=3, alpha=0.7, label=f"seed {record['seed']}"
            )
        right.axhline(reference, color="tab:red", lw=1, label="tabular final average")
        right.set_xlabel("episodes (end of each tree-fixed phase)")
        right.set_ylabel("mean return in the phase")
        right.set_title("b) Saccade-Tree, tree-fixed phases")
        right.legend(fontsize=7)
        save(figure, self.out / "fig4.png")
        st = "saccade_tree"
        rows = [
            (
                "Saccade-Tree states",
                "8",
                mean_std(values(self.records, "fig4", "", f"{st}.n_states")),
            ),
            (
                "tabular states",
                "16 (all cells)",
                f"{mean_std(values(self.records, 'fig4', '', 'tabular.n_states'))} visited "
                f"(of {records[0]['result']['tabular']['grid_cells']} cells)",
            ),
            (
                "Saccade-Tree greedy mean return",
                "same as tabular",
                mean_std(values(self.records, "fig4", "", f"{st}.mean_greedy_return")),
            ),
            (
                "tabular greedy mean return",
                "same as Saccade-Tree",
                mean_std(values(self.records, "fig4", "", "tabular.mean_greedy_return")),
            ),
            (
                "Saccade-Tree optimal policy",
                "1",
                mean_std(values(self.records, "fig4", "", f"{st}.policy_optimal_fraction")),
            ),
            (
                "tabular optimal policy",
                "solves the task",
                mean_std(values(self.records, "fig4", "", "tabular.policy_optimal_fraction")),
            ),
        ]
        self.table(
            "Fig. 4: Saccade-Tree against tabular Q-learning on the position",
            rows,
            [
                "The Fig. 1 grid (condition 2, 11 distinct objects). Greedy returns are from every "
                "free start cell. The tabular agent has a Q row for each of the 13 cells where it "
                "decides; the paper counts all 16 cells. Plot: `fig4.png`."
            ],
        )

    def fig5(self):
        keys = ("policy_optimal_fraction", "n_states", "avg_depth")
        found = self.bar_figure(
            "fig5", ["no history", "history 1"], keys, "Fig. 5: cells 2, 5, 12, 15 share one object", "fig5.png"
        )
        history_tests = values(self.records, "fig5", "history", "has_history_test")
        converged = values(self.records, "fig5", "no-history", "converged")
        rows = [
            (
                "no history: optimal policy",
                "not optimal (does not converge)",
                mean_std(found[("no-history", "policy_optimal_fraction")]),
            ),
            ("no history: converged", "no", f"{int(sum(converged))} of {len(converged)} runs"),
            (
                "history 1: optimal policy (decisions after the first)",
                "optimal",
                mean_std(found[("history", "policy_optimal_fraction")]),
            ),
            (
                "history 1: first decision optimal",
                "n/a",
                mean_std(values(self.records, "fig5", "history", "policy_optimal_first_step")),
            ),
            (
                "history 1: has a history test",
                "yes (previous action)",
                f"{int(sum(history_tests))} of {len(history_tests)} runs",
            ),
            ("history 1: states", "tree of Fig. 5", mean_std(found[("history", "n_states")])),
            (
                "history 1: average depth",
                "tree of Fig. 5",
                mean_std(found[("history", "avg_depth")]),
            ),
        ]
        seed = min(int(r["seed"]) for r in self.records if r["experiment"] == "fig5")
        self.table(
            "Fig. 5: history (POMDP)",
            rows,
            [
                "History depth 1 with candidates relative to the end of the saccade "
                "(`candidate_mode=relative`, as the Fig. 5 caption says); without history the "
                f"paper's default random candidates. Plot: `fig5.png`; tree: `fig5_tree_seed{seed}.png`."
            ],
        )

    def fig6(self):
        records = [r for r in self.records if r["experiment"] == "fig6"]
        removed = sum(
            r["result"]["old_only_leaves_removed"] == len(r["result"]["old_only_leaves"])
            for r in records
        )
        with_old_only = sum(bool(r["result"]["old_only_leaves"]) for r in records)
        visited = sum(len(r["result"].get("old_only_leaves_kept_visited", [])) for r in records)
        greedy = sum(len(r["result"].get("old_only_leaves_kept_reached_greedy", [])) for r in records)
        rows = [
            (
                "optimal before the change",
                "optimal",
                mean_std(values(self.records, "fig6", "", "before.policy_optimal_fraction")),
            ),
            (
                "optimal after relearning",
                "optimal",
                mean_std(values(self.records, "fig6", "", "after_policy_optimal_fraction")),
            ),
            ("new leaves", "3", mean_std(values(self.records, "fig6", "", "new_leaves"))),
            (
                "leaves only the old cell-15 image reached, removed by pruning",
                "node 4 removed",
                f"all removed in {removed} of {len(records)} runs ({with_old_only} runs had such a leaf); "
                f"the {visited} kept were reached while relearning, {greedy} of them still by greedy rollouts after it",
            ),
            (
                "states before -> after",
                "n/a",
                f"{mean_std(values(self.records, 'fig6', '', 'before.n_states'))} -> "
                f"{mean_std(values(self.records, 'fig6', '', 'after_summary.n_states'))}",
            ),
        ]
        self.table(
            "Fig. 6: perturbation of cell 15",
            rows,
            [
                "The Fig. 5 history grid; after learning, cell 15 shows the lowest-numbered "
                "object no cell uses, and `learn` is called again on the same agent. Trees: "
                "`fig6_before_seed<N>.png`, `fig6_after_seed<N>.png`."
            ],
        )

    def fig7a(self):
        variants = VARIANTS["fig7a"]
        keys = ("sri", "n_states", "avg_depth")
        title = f"Fig. 7a: 4x4 grid of natural scenes, {self.profile.scene_views} views, r = 50, 5 codewords"
        names = {"f1": "f1", "f2": "f2", "rlvc": "RLVC", "rlvc-own": f"RLVC, {RLVC_OWN_CODEWORDS} codewords"}
        labels = [names[v].replace(", ", "\n") for v in variants]
        found = self.bar_figure("fig7a", labels, keys, title, "fig7a.png")
        rows = []
        for variant in variants:
            name = names[variant]
            rows += [
                (f"{name}: {key}", "bar chart", mean_std(found[(variant, key)])) for key in keys
            ]
            if variant.startswith("rlvc"):
                presence = values(self.records, "fig7a", variant, "word_presence.present_fraction")
                bags = values(self.records, "fig7a", variant, "word_presence.distinct_bags")
                views = values(self.records, "fig7a", variant, "word_presence.views")
                rows.append(
                    (
                        f"{name}: words present in a view / distinct bags of words",
                        "n/a",
                        f"{mean_std(presence)} of the codewords / {mean_std(bags)} bags over "
                        f"{int(views[0]) if views else 0} views",
                    )
                )
            solved = values(self.records, "fig7a", variant, "greedy_success_rate")
            optimal = values(self.records, "fig7a", variant, "policy_optimal_fraction")
            rows.append(
                (
                    f"{name}: greedy success / optimal policy",
                    "solves the task in all cases",
                    f"{mean_std(solved)} / {mean_std(optimal)}; "
                    f"{sum(s == 1.0 for s in solved)} of {len(solved)} runs reach the goal from every start",
                )
            )
        pixels = {
            v: values(self.records, "fig7a", v, "greedy_perception_per_decision.pixels")
            for v in variants
        }
        seconds = {
            v: values(self.records, "fig7a", v, "greedy_perception_per_decision.seconds")
            for v in variants
        }
        for rlvc in ("rlvc", "rlvc-own"):
            # A one-leaf RLVC tree perceives nothing; compare the runs whose tree tests something.
            testing = [i for i, p in enumerate(pixels[rlvc]) if p > 0]
            rlvc_pixels = np.mean([pixels[rlvc][i] for i in testing]) if testing else 0.0
            rlvc_seconds = np.mean([seconds[rlvc][i] for i in testing]) if testing else 0.0
            for variant in ("f1", "f2"):
                if pixels[variant] and testing:
                    rows.append(
                        (
                            f"perception cost per decision, {names[rlvc]} / {variant}",
                            "RLVC costs more",
                            f"pixels x{rlvc_pixels / np.mean(pixels[variant]):.3g}, SIFT seconds "
                            f"x{rlvc_seconds / np.mean(seconds[variant]):.3g} (RLVC: the "
                            f"{len(testing)} of {len(pixels[rlvc])} runs whose tree has a test)",
                        )
                    )
        self.table(
            "Fig. 7a: invariance, navigation over natural scenes",
            rows,
            [
                "Paper: f2 more invariant (lower SRI) than f1, RLVC lowest SRI at more computation, "
                "depths nearly equal. SRI over the free cells' views; perception cost measured "
                "with the word cache off, one greedy decision per view. Plot: `fig7a.png`. "
                f"`RLVC, {RLVC_OWN_CODEWORDS} codewords` is not in the paper: with 5 codewords nearly "
                "every word occurs somewhere in every view, so RLVC's presence tests cannot tell "
                f"the cells apart; with a codebook of {RLVC_OWN_CODEWORDS} words of its own they can."
            ],
        )

    def fig7b(self):
        variants = VARIANTS["fig7b"]
        keys = ("n_states", "n_nodes", "phases", "accuracy", "sri")
        title = f"Fig. 7b: recognition of 16 scenes x {self.profile.scene_views} views"
        found = self.bar_figure("fig7b", ["f1", "f2"], keys, title, "fig7b.png")
        rows = [
            (f"{v}: {k}", "bar chart" if k != "accuracy" else "n/a", mean_std(found[(v, k)]))
            for v in variants
            for k in keys
        ]
        self.table(
            "Fig. 7b: recognition of 16 scenes",
            rows,
            [
                "Paper: f2 gives fewer leaves, nodes and phases (more generalisation). Plot: `fig7b.png`."
            ],
        )

    def recognition(self):
        keys = ("accuracy", "n_states", "n_nodes", "avg_depth", "phases", "wall_seconds")
        n_classes = values(self.records, "recognition", "", "n_classes")
        rows = [
            (
                k,
                {"accuracy": "1 (all 100 classified)"}.get(k, "n/a"),
                mean_std(values(self.records, "recognition", "", k)),
            )
            for k in keys
        ]
        self.table(
            f"III.C: recognition of {int(n_classes[0])} objects",
            rows,
            [
                "One image per object, q = 8, 5 codewords, r = 10; accuracy is greedy, over every image."
            ],
        )

    def write(self, wall: float) -> Path:
        self.lines += [f"Total wall time: {wall:.0f} s.", ""]
        path = self.out / "results.md"
        path.write_text("\n".join(self.lines))
        return path


# --------------------------------------------------------------------------------- main


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="few seeds, few episodes (CI)")
    parser.add_argument(
        "--seeds",
        type=lambda text: tuple(int(p) for p in text.split(",") if p.strip()),
        default=None,
        help="comma-separated seeds (default: 0,1,2,3,4; with --quick 0,1)",
    )
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (default: 1)")
    parser.add_argument(
        "--only",
        type=lambda text: tuple(p.strip() for p in text.split(",") if p.strip()),
        default=EXPERIMENTS,
        help=f"comma-separated experiments among {','.join(EXPERIMENTS)} (default: all)",
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="output folder (default: runs/paper-<time>)"
    )
    return parser


def main(argv=None) -> Path:
    args = build_parser().parse_args(argv)
    unknown = sorted(set(args.only) - set(EXPERIMENTS))
    if unknown:
        raise SystemExit(f"error: unknown experiments {unknown}; choose among {list(EXPERIMENTS)}")
    if args.jobs < 1:
        raise SystemExit(f"error: --jobs must be at least 1, got {args.jobs}")
    profile_name = "quick" if args.quick else "full"
    profile = PROFILES[profile_name]
    if args.seeds:
        profile = replace(profile, seeds=args.seeds)
    out = args.out or Path("runs") / f"paper-{time.strftime('%Y%m%d-%H%M%S')}"
    out.mkdir(parents=True, exist_ok=True)
    jobs = [
        Job(experiment, variant, seed, profile, str(out))
        for experiment in EXPERIMENTS
        if experiment in args.only
        for variant in VARIANTS[experiment]
        for seed in profile.seeds
    ]
    print(f"{len(jobs)} runs in {args.jobs} process(es); output in {out}", flush=True)
    started = time.perf_counter()
    records = run_jobs(jobs, args.jobs)
    (out / "results.json").write_text(
        json.dumps({"profile": asdict(profile), "runs": records}, indent=1)
    )
    report = Report(records, out, profile_name, profile)
    for experiment in EXPERIMENTS:
        if report.done(experiment):
            getattr(report, experiment)()
    path = report.write(time.perf_counter() - started)
    print(f"results: {path}")
    return path


if __name__ == "__main__":
    main()
