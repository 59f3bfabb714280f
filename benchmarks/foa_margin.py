"""What the FOA crop's margin buys and costs: speed against fidelity of the word.

:class:`learner.foa.FoaExtractor` cuts ``r + margin`` pixels around the FOA
centre and runs SIFT on that crop only. SIFT needs context: it skips a border
of each pyramid level and builds its descriptor from a window around the
keypoint, so with a small margin keypoints near the circle's edge go missing and
descriptors lose part of their window. This section measures, side by side at
320x240 with r = 10, for several margins:

- the time of one FOA against one full-image SIFT pass (the ratio that
  docs/performance.md checks is this over the FOAs of a decision);
- the pixels SIFT processes per FOA;
- **agreement**: the fraction of FOAs whose word equals the word SIFT gives when
  it sees the whole image (keypoints and descriptors from the full pass, the
  same f2 choice among the keypoints within r of the centre).
"""

from __future__ import annotations

import cv2
import numpy as np

from benchmarks import batch, compare, row
from benchmarks.perception import RADIUS, SCENES, fit_codebook
from learner.codebook import to_gray
from learner.foa import FoaExtractor, valid_centre_ranges
from sim.scenes import load_scene

MARGINS = (0, 2, 4, 8, 12)
SIZE = (320, 240)


def full_image_word(codebook, keypoints, descriptors, x: int, y: int) -> int:
    """The f2 word at (x, y) from a full-image SIFT pass: the strongest keypoint within r."""
    if not keypoints:
        return codebook.empty
    points = np.array([kp.pt for kp in keypoints])
    inside = np.flatnonzero(np.hypot(points[:, 0] - x, points[:, 1] - y) <= RADIUS)
    if inside.size == 0:
        return codebook.empty
    chosen = inside[np.argmax([keypoints[i].response for i in inside])]
    return int(codebook.predict(descriptors[chosen])[0])


def run(quick: bool = False, seed: int = 2) -> dict:
    """Rows for :mod:`benchmarks.run`: per margin, time ratio, pixels and agreement."""
    rng = np.random.default_rng(seed)
    codebook = fit_codebook(SCENES)
    scenes = SCENES[:2] if quick else SCENES
    per_scene = 50 if quick else 200
    sift = cv2.SIFT_create()
    xs, ys = valid_centre_ranges(*SIZE, RADIUS)
    images, foas, reference = [], [], []
    for name in scenes:
        image = load_scene(name, SIZE)
        images.append(image)
        keypoints, descriptors = sift.detectAndCompute(to_gray(image), None)
        for _ in range(per_scene):
            x, y = int(rng.integers(xs.start, xs.stop)), int(rng.integers(ys.start, ys.stop))
            foas.append((image, x, y))
            reference.append(full_image_word(codebook, keypoints, descriptors, x, y))
    extractors = {
        margin: FoaExtractor(codebook, RADIUS, margin=margin, cache_size=0) for margin in MARGINS
    }
    batches = {
        "full pass": batch(
            [lambda image=image: extractors[0].bag_of_words(image) for image in images]
        )
    }
    agreement, pixels = {}, {}
    for margin, extractor in extractors.items():
        calls = [lambda foa=foa, e=extractor: e.word(*foa) for foa in foas]
        batches[f"margin {margin}"] = batch(calls)
        extractor.reset_counters()
        words = [call() for call in calls]
        pixels[margin] = extractor.pixels_processed / len(foas)
        agreement[margin] = float(np.mean(np.array(words) == np.array(reference)))
    timings = compare(batches, 3 if quick else 5)
    full = timings["full pass"]["best"]
    rows = [
        row(
            "foa-margin",
            f"full SIFT pass, {SIZE[0]}x{SIZE[1]}",
            full * 1e3,
            "ms",
            f"{len(foas)} FOAs on {len(scenes)} scenes, r={RADIUS}",
        )
    ]
    data = {"full_pass_seconds": full, "margins": {}}
    for margin in MARGINS:
        seconds = timings[f"margin {margin}"]["best"]
        data["margins"][margin] = {
            "seconds": seconds,
            "pixels": pixels[margin],
            "agreement": agreement[margin],
        }
        rows.append(
            row(
                "foa-margin",
                f"one FOA, margin {margin} px",
                seconds * 1e3,
                "ms",
                f"{pixels[margin]:.0f} px; full pass / FOA {full / seconds:.0f}x; "
                f"word = full-image word for {agreement[margin]:.0%} of FOAs",
            )
        )
    return {"data": data, "rows": rows, "checks": []}
