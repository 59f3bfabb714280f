"""What several figures share: a mode's settings (:class:`Profile`), one run of a figure
(:class:`Job`) and the training helpers."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field

from experiments import train_coil, train_gridworld
from experiments.training import learn_task
from learner import AgentConfig


@dataclass(frozen=True)
class Profile:
    """Episode counts and sizes of one mode (full: the paper's settings; quick: a smoke run).

    The fields are the ones several figures read; ``settings`` holds each figure's own
    (its ``Figure.settings`` for this mode), under names unique across figures.
    """

    seeds: tuple
    gridworld_episodes: int
    gridworld_iterations: int
    scene_views: int
    codebook_images: int = 0
    """Images for the codebook's k-means; 0: each task's default (gridworld 40, recognition 100)."""
    settings: Mapping[str, int] = field(default_factory=dict)
    """Each figure's own settings, e.g. ``fig3_episodes``, ``recognition_objects``."""

    def to_json(self) -> dict:
        """The profile as results.json holds it: every setting at the top level."""
        shared = asdict(self)
        del shared["settings"]
        return {**shared, **self.settings}


PROFILES = {
    "full": Profile(
        seeds=(0, 1, 2, 3, 4), gridworld_episodes=100, gridworld_iterations=30, scene_views=5
    ),
    "quick": Profile(
        seeds=(0, 1),
        gridworld_episodes=20,
        gridworld_iterations=3,
        scene_views=2,
        codebook_images=10,
    ),
}
"""The shared part of each mode; the runner adds the figures' own settings."""


@dataclass(frozen=True)
class Job:
    """One run: an experiment's variant at one seed."""

    experiment: str
    variant: str
    seed: int
    profile: Profile
    out: str


def agent_config(job: Job, **settings) -> AgentConfig:
    """The job's seed and the profile's codebook size over the given settings."""
    if job.profile.codebook_images:
        settings["codebook_images"] = job.profile.codebook_images
    return AgentConfig(seed=job.seed, **settings)


ANCHORED_VARIANTS = ("anchored", "anchored-registered")
"""Fig. 7's variants whose FOAs are anchored to the view: to its saliency maximum, or to the
reference scene its keypoints register to (docs/algorithm.md, 'Anchored saccades')."""


def fig7_perception(variant: str) -> dict:
    """The word and saccade frame of a Fig. 7 variant: ``f1`` and ``f2`` words at image-locked
    FOAs; the anchored variants (and RLVC's words) f2."""
    return {
        "extractor": variant if variant in ("f1", "f2") else "f2",
        "saccade_frame": "anchored" if variant in ANCHORED_VARIANTS else "image",
        "anchor_kind": "registered" if variant == "anchored-registered" else "maximum",
    }


def gridworld_config(job: Job, **settings) -> AgentConfig:
    """:func:`agent_config` with the mode's gridworld episodes and iterations as defaults."""
    profile = job.profile
    settings.setdefault("max_episodes", profile.gridworld_episodes)
    settings.setdefault("max_iterations", profile.gridworld_iterations)
    return agent_config(job, **settings)


def gridworld_run(task, config) -> tuple:
    """Learn ``task``: the agent, its environment and the evaluation summary with the wall time."""
    agent, env, wall = learn_task(task, config)
    return agent, env, {**train_gridworld.evaluate(agent, env), "wall_seconds": wall}


def recognition_run(task, config) -> dict:
    """Learn the recognition ``task``: the evaluation summary with the wall time."""
    agent, env, wall = learn_task(task, config)
    return {**train_coil.evaluate(agent, env), "wall_seconds": wall}
