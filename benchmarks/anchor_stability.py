"""How stable the saccade anchor is under the views of Fig. 7 (paper section V; docs/algorithm.md,
'Anchored saccades').

    python -m benchmarks.anchor_stability             # 16 scenes x 10 views, ~10 s of CPU
    python -m benchmarks.anchor_stability --scenes 4  # the first 4 scenes only

Each of the 16 Fig. 7 scenes (:data:`sim.image_sources.N_SOURCE_SCENES`, 640 x 480) gets
2 x 5 views drawn as :func:`sim.image_sources.load_source_images` draws them for image seeds
0 and 1 (:func:`sim.scenes.view_transforms` with ``default_rng((seed, k))`` for scene ``k``).
A view's anchor is judged against the original's anchor carried through the view's
transform: whether the view's anchor lands on the same scene content. The table gives, per
method, the share of the views within 10 and 25 pixels of it and beyond 50 (a jump to
another point), per scene and over all, and the pixels read and CPU milliseconds per image
(this process's CPU time, not the wall clock's, so that a loaded machine does not inflate it).

Methods, measured side by side on the same views in one run:

- ``maximum``: :func:`learner.anchor.find_anchor`, the saliency map's maximum (today's);
- ``re-identified``: the most salient :data:`CANDIDATES` peaks of the same map, each
  described by :func:`ring_descriptor`, the one nearest the references chosen; the
  references are the 16 originals' maxima, described alike (what a reference learned from
  the training images would hold);
- ``registered``: :func:`learner.anchor.registered_anchor`, SIFT keypoints of a 160 x 120
  sample matched to those of the references (:class:`learner.anchor.AnchorReferences` of the
  16 originals, each anchored at its maximum), the matched reference's anchor carried
  through the similarity transform the matches agree on;
- ``best of top 10``: not a method but a bound: the one of the :data:`BOUND_PEAKS` most
  salient peaks nearest the carried anchor, what any choice among saliency peaks can reach.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import cv2
import numpy as np

from learner.anchor import Anchor, AnchorReferences, find_anchor, registered_anchor, saliency_map
from sim.image_sources import N_SOURCE_SCENES
from sim.scenes import list_scenes, load_scene, view_transforms

SIZE = (640, 480)
IMAGE_SEEDS = (0, 1)
VIEWS_PER_SEED = 5
CANDIDATES = 3
"""Peaks the re-identified anchor chooses among."""
BOUND_PEAKS = 10
PEAK_SEPARATION = 5
"""Peaks are local maxima of the saliency map over (2 x this + 1)^2 map samples."""
RING_EDGES = (0, 4, 8, 13, 19, 26, 34)
"""Ring radii (pixels) of :func:`ring_descriptor`."""
RING_STRIDE = 2
NEAR, FAR = (10.0, 25.0), 50.0


def salient_peaks(image: np.ndarray, count: int) -> tuple[list[tuple[float, float]], int]:
    """The ``count`` most salient local maxima of the saliency map, in pixels, and the pixels read."""
    saliency, step = saliency_map(image)
    size = 2 * PEAK_SEPARATION + 1
    peaks = (saliency == cv2.dilate(saliency, np.ones((size, size), np.uint8))) & (saliency > 0)
    rows, columns = np.nonzero(peaks)
    order = np.argsort(-saliency[rows, columns], kind="stable")[:count]
    points = [(step // 2 + columns[i] * step, step // 2 + rows[i] * step) for i in order]
    return [(float(x), float(y)) for x, y in points], int(saliency.size)


def ring_descriptor(image: np.ndarray, x: float, y: float) -> tuple[np.ndarray, int]:
    """A rotation-invariant description of the disc around ``(x, y)``: per ring of
    :data:`RING_EDGES`, the means of intensity and of the two colour opponencies and the
    intensity's spread, from samples every :data:`RING_STRIDE` pixels; and the pixels read."""
    offsets = np.arange(-RING_EDGES[-1], RING_EDGES[-1] + 1, RING_STRIDE)
    columns = np.clip(np.round(x + offsets).astype(int), 0, image.shape[1] - 1)
    rows = np.clip(np.round(y + offsets).astype(int), 0, image.shape[0] - 1)
    patch = image[np.ix_(rows, columns)].astype(np.float32)
    red, green, blue = patch[..., 0], patch[..., 1], patch[..., 2]
    channels = np.stack([(red + green + blue) / 3, red - green, blue - (red + green) / 2], -1)
    radius = np.hypot(*np.meshgrid(offsets, offsets, indexing="ij"))
    values = []
    for inner, outer in zip(RING_EDGES[:-1], RING_EDGES[1:], strict=True):
        ring = channels[(radius >= inner) & (radius < outer)]
        values += [*ring.mean(axis=0), ring[:, 0].std()]
    return np.array(values), int(patch.shape[0] * patch.shape[1])


def re_identified(image: np.ndarray, references: np.ndarray) -> Anchor:
    """Of the :data:`CANDIDATES` most salient peaks, the one whose descriptor is nearest a
    reference (``references``: one descriptor a row)."""
    peaks, pixels = salient_peaks(image, CANDIDATES)
    described = [ring_descriptor(image, x, y) for x, y in peaks]
    distances = [np.linalg.norm(references - values, axis=1).min() for values, _ in described]
    x, y = peaks[int(np.argmin(distances))]
    return Anchor(x, y, pixels=pixels + sum(read for _, read in described))


def scene_views(index: int) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
    """Scene ``index`` and its views with their matrices, as the Fig. 7 gridworld draws them."""
    image = load_scene(list_scenes()[index], SIZE)
    views = []
    for seed in IMAGE_SEEDS:
        rng = np.random.default_rng((seed, index))
        for matrix in view_transforms(SIZE, VIEWS_PER_SEED, rng):
            warped = cv2.warpAffine(
                image, matrix, SIZE, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT
            )
            views.append((warped, matrix))
    return image, views


def carried(matrix: np.ndarray, anchor: Anchor) -> np.ndarray:
    """Where the original's anchor went in the view."""
    return matrix[:, :2] @ np.array([anchor.x, anchor.y]) + matrix[:, 2]


def measure(n_scenes: int = N_SOURCE_SCENES) -> dict:
    """Per method: ``{"distances": {scene: [pixels off, one per view]}, "pixels", "ms"}``, the
    mean pixels read and the median CPU milliseconds (this process's) per view."""
    scenes = [scene_views(index) for index in range(n_scenes)]
    references = np.stack(
        [ring_descriptor(image, (a := find_anchor(image)).x, a.y)[0] for image, _ in scenes]
    )
    registered = AnchorReferences.from_images([image for image, _ in scenes])
    methods: dict[str, Callable[[np.ndarray], Anchor]] = {
        "maximum": find_anchor,
        "re-identified": lambda image: re_identified(image, references),
        "registered": lambda image: registered_anchor(image, registered),
    }
    results = {name: {"distances": {}, "pixels": [], "seconds": []} for name in methods}
    bound: dict[str, list[float]] = {}
    for index, (image, views) in enumerate(scenes):
        name = list_scenes()[index]
        for method, find in methods.items():
            original = find(image)
            found = results[method]
            found["distances"][name] = []
            for view, matrix in views:
                started = time.process_time()
                anchor = find(view)
                found["seconds"].append(time.process_time() - started)
                found["pixels"].append(anchor.pixels)
                target = carried(matrix, anchor=original)
                off = float(np.hypot(anchor.x - target[0], anchor.y - target[1]))
                found["distances"][name].append(off)
        target_of = [carried(matrix, find_anchor(image)) for _, matrix in views]
        bound[name] = [
            min(float(np.hypot(x - t[0], y - t[1])) for x, y in salient_peaks(view, BOUND_PEAKS)[0])
            for (view, _), t in zip(views, target_of, strict=True)
        ]
    summary = {
        method: {
            "distances": found["distances"],
            "pixels": float(np.mean(found["pixels"])),
            "ms": 1e3 * float(np.median(found["seconds"])),
        }
        for method, found in results.items()
    }
    nothing = float("nan")
    summary[f"best of top {BOUND_PEAKS}"] = {"distances": bound, "pixels": nothing, "ms": nothing}
    return summary


def shares(distances: list[float]) -> str:
    """``within 10 / within 25 / beyond 50`` as percentages."""
    values = np.asarray(distances)
    parts = [np.mean(values <= limit) for limit in NEAR] + [np.mean(values > FAR)]
    return " / ".join(f"{100 * share:3.0f}" for share in parts)


def print_table(summary: dict) -> None:
    methods = list(summary)
    scenes = list(summary[methods[0]]["distances"])
    width = max(len(name) for name in scenes + ["all"])
    print(f"% of views within {NEAR[0]:.0f} / {NEAR[1]:.0f} px, beyond {FAR:.0f} px")
    print(f"{'scene':<{width}}  " + "  ".join(f"{m:>16}" for m in methods))
    for scene in scenes:
        cells = (shares(summary[m]["distances"][scene]) for m in methods)
        print(f"{scene:<{width}}  " + "  ".join(f"{cell:>16}" for cell in cells))
    every = {m: [d for ds in summary[m]["distances"].values() for d in ds] for m in methods}
    print(f"{'all':<{width}}  " + "  ".join(f"{shares(every[m]):>16}" for m in methods))
    for label, key, form in (("pixels/image", "pixels", ".0f"), ("CPU ms/image", "ms", ".2f")):
        print(f"{label:<{width}}  " + "  ".join(f"{summary[m][key]:>16{form}}" for m in methods))
    print(f"({len(every[methods[0]])} views; CPU ms: this process's, median over the views)")


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, default=N_SOURCE_SCENES, help="first N scenes")
    args = parser.parse_args(argv)
    if not 1 <= args.scenes <= N_SOURCE_SCENES:
        parser.error(f"--scenes must be in 1..{N_SOURCE_SCENES}")
    summary = measure(args.scenes)
    print_table(summary)
    return summary


if __name__ == "__main__":
    main()
