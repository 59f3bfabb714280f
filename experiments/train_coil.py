#!/usr/bin/env python
"""Saccade-Tree (or RLVC) object recognition: paper section III.C and Fig. 7b.

Class labels take the place of physical actions: one image per one-step
episode, +1 for the right label and -1 for any other (the n x n reward matrix of III.C).

Examples::

    python scripts/train_coil.py                          # III.C: 100 objects, one view, q = 8, |T| = 5, r = 10
    python scripts/train_coil.py --image-source coil --coil-dir ~/coil-100   # the real COIL-100
    python scripts/train_coil.py --image-source scenes --n-objects 16 --radius 50 --max-episodes 500  # Fig. 7b
    python scripts/train_coil.py --method rlvc --n-objects 20

The run folder holds config.json, model.json, summary.json, tree.png, tree.html,
learning_curve.png and log.mcap. ``accuracy`` in the summary is the greedy
answer's hit rate over every image of every class.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from experiments import runkit
from experiments.training import run_training_command
from learner.measures import (
    leaf_numbers_per_class,
    perception_cost_per_decision,
    state_reduction_index,
)
from learner.methods import agent_class
from sim.recognition import ObjectRecognitionEnv

RECOGNITION_DEFAULTS = {"max_episodes": 2000, "codebook_images": 100}
"""Agent settings that differ from the gridworld's for recognition (ours; the paper gives none).

Episodes are one step long, and a leaf holding one class must try labels until it
finds the right one (about n / 2 tries for n classes), so a phase needs far more
episodes than in the gridworld: with 100 objects, 2000 episodes per phase reached
accuracy 1.0 in about 70-110 s on 2 cores (1000 gave 0.96). 100 codebook images
sample most classes for k-means."""


@dataclass(frozen=True)
class RecognitionTask:
    """The recognition task and the method run on it."""

    n_objects: int = 100
    """Classes: objects for --image-source objects|coil (the paper's 100), scenes (at most 16) for scenes."""
    views: tuple = (0,)
    """Turntable views (5 degree steps) per object for objects|coil; the paper uses one."""
    image_source: str = "objects"
    """objects (generated COIL-100 stand-in), coil (a local COIL-100 folder) or scenes (natural 640x480)."""
    coil_dir: str = ""
    """COIL-100 folder for --image-source coil."""
    n_views: int = 5
    """Random transformed views per scene for --image-source scenes (Fig. 7b: 5)."""
    image_seed: int = 0
    """Seeds the scene views."""
    method: str = "saccade-tree"
    """saccade-tree or rlvc."""

    def __post_init__(self):
        agent_class(self.method)  # a ValueError naming the known methods

    def make_env(self) -> ObjectRecognitionEnv:
        if self.image_source == "scenes":
            return ObjectRecognitionEnv(
                image_source="scenes",
                n_scenes=self.n_objects,
                n_views=self.n_views,
                image_seed=self.image_seed,
            )
        return ObjectRecognitionEnv(
            image_source=self.image_source,
            n_objects=self.n_objects,
            views=self.views,
            coil_dir=self.coil_dir or None,
        )


def class_images(env) -> list[list]:
    """Every view of every class, class by class."""
    recognition = env.unwrapped
    return [list(recognition.class_images(label)) for label in range(recognition.n_classes)]



def evaluate(agent, env) -> dict:
    """Greedy accuracy over every class image, the tree's size, the SRI (eq. 9) and perception cost."""
    classes = class_images(env)
    hits = 0
    for label, images in enumerate(classes):
        for image in images:
            agent.begin_episode()
            hits += agent.act(image) == label
    leaves_of_class = leaf_numbers_per_class(agent, classes)
    n_images = sum(len(images) for images in classes)
    cost = agent.perception_cost()
    decisions = sum(r["steps"] for r in agent.curve_)
    return {
        **agent.summary(),
        "accuracy": hits / n_images,
        "n_classes": len(classes),
        "n_images": n_images,
        "sri": state_reduction_index(leaves_of_class),
        "decisions": decisions,
        "perception_pixels_per_decision": cost["pixels_processed"] / max(decisions, 1),
        "greedy_perception_per_decision": perception_cost_per_decision(
            agent, [image for images in classes for image in images]
        ),
        "seed": agent.config.seed,
    }


def class_labels(agent, env) -> dict[int, str]:
    """Leaf id -> the classes whose first image ends there."""
    found: dict[int, list[int]] = {}
    for label, images in enumerate(class_images(env)):
        agent.begin_episode()
        found.setdefault(agent.decide(images[0])[0].leaf, []).append(label)
    return {leaf: ",".join(map(str, labels)) for leaf, labels in found.items()}



def build_parser() -> argparse.ArgumentParser:
    parser = runkit.training_parser(__doc__, RecognitionTask, RECOGNITION_DEFAULTS)
    # One-step episodes come by the thousand: record fewer of them in full than the gridworld.
    parser.set_defaults(log_every=100)
    return parser


def main(argv=None) -> dict:
    keys = ("accuracy", "n_states", "n_nodes", "avg_depth", "phases", "sri", "wall_seconds")
    return run_training_command(
        build_parser(), RecognitionTask, "recognition", evaluate, class_labels, lambda task: tuple(f"class {k}" for k in range(task.n_objects)), keys, argv
    )


if __name__ == "__main__":
    main()
