"""Measures of a learned tree: the state reduction index (eq. 9) and the perception cost.

The SRI of paper section III.E says how consistently the K views of one class
(a gridworld cell's scene, a recognition class) end in the same leaf:

    SRI = (1/N) sum_n var(V(n)) / mean(V(n)),

where ``V(n) = [v_1(n), ..., v_K(n)]`` are the numbers of the leaves that the
K views of class ``n`` reach, leaves being numbered ``1..|S|`` in level order
(:meth:`learner.tree.SaccadeTree.leaf_numbers`). 0 means every class's views
share one leaf; lower is more generalisation. The paper does not say which
variance; this is the **population** variance (divide by K, ``numpy.var``
with ``ddof=0``), so one view per class gives 0.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np


def state_reduction_index(leaf_numbers_per_class: Sequence[Sequence[int]]) -> float:
    """eq. 9: the mean over classes of the population variance over the mean of their leaf numbers.

    Parameters
    ----------
    leaf_numbers_per_class : sequence of sequences of int
        For each class ``n``, the level-order numbers (1..|S|) of the leaves its views reach.

    Returns
    -------
    float
        The SRI, >= 0.
    """
    if len(leaf_numbers_per_class) == 0:
        raise ValueError("the SRI needs at least one class of leaf numbers, got none")
    ratios = []
    for index, numbers in enumerate(leaf_numbers_per_class):
        values = np.asarray(numbers, dtype=np.float64)
        if values.ndim != 1 or values.size == 0:
            raise ValueError(
                f"class {index} must give a non-empty list of leaf numbers, got {numbers!r}"
            )
        if np.any(values < 1):
            raise ValueError(
                f"leaf numbers start at 1 (level order, eq. 9); class {index} has {numbers!r}"
            )
        ratios.append(values.var() / values.mean())
    return float(np.mean(ratios))


def leaf_numbers_per_class(agent, classes: Sequence[Sequence[np.ndarray]]) -> list[list[int]]:
    """The level-order leaf number each image of each class reaches (no history: one decision each).

    ``classes[n]`` holds the K images of class ``n``; each is traversed on its own
    after ``agent.begin_episode()``.
    """
    numbers = agent.tree_.leaf_numbers()
    found = []
    for images in classes:
        row = []
        for image in images:
            agent.begin_episode()
            row.append(numbers[agent.decide(image)[0].leaf])
        found.append(row)
    return found


def agent_state_reduction_index(agent, classes: Sequence[Sequence[np.ndarray]]) -> float:
    """eq. 9 for a learned agent: traverse every image of every class and compute the SRI."""
    return state_reduction_index(leaf_numbers_per_class(agent, classes))


def perception_cost_per_decision(agent, images: Sequence[np.ndarray]) -> dict:
    """What one greedy decision costs to perceive, word cache off (docs/algorithm.md, 'Measures').

    Each image is decided once after ``agent.begin_episode()``; the FOA
    extractor's cache is disabled meanwhile (and restored), so every FOA, or
    RLVC's full-image pass, is really computed. Returns the means per decision
    of ``pixels`` processed by SIFT, ``extractions`` (FOAs or full passes),
    ``anchors`` found (anchored saccades, :mod:`learner.anchor`; their pixels and
    seconds are in ``pixels`` and ``seconds``), ``seconds`` of SIFT and quantisation,
    and ``wall_seconds`` of the whole decision.
    """
    if len(images) == 0:
        raise ValueError("perception_cost_per_decision needs at least one image, got none")
    extractor = agent.extractor_
    saved = (
        extractor.cache_size,
        extractor.n_extractions,
        extractor.pixels_processed,
        extractor.seconds,
        extractor.cache_hits,
        extractor.words_read,
        extractor.empty_words,
        extractor.n_anchors,
    )
    extractor.cache_size = 0
    extractor.reset_counters()
    try:
        started = time.perf_counter()
        for image in images:
            agent.begin_episode()
            agent.decide(image)
        wall = time.perf_counter() - started
        cost = {
            "pixels": extractor.pixels_processed / len(images),
            "extractions": extractor.n_extractions / len(images),
            "anchors": extractor.n_anchors / len(images),
            "seconds": extractor.seconds / len(images),
            "wall_seconds": wall / len(images),
        }
    finally:
        (
            extractor.cache_size,
            extractor.n_extractions,
            extractor.pixels_processed,
            extractor.seconds,
            extractor.cache_hits,
            extractor.words_read,
            extractor.empty_words,
            extractor.n_anchors,
        ) = saved
    return cost
