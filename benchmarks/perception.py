"""Perception per decision: Saccade-Tree's local FOAs against RLVC's full-image pass (section IV).

The paper claims Saccade-Tree perceives in ``O(k' pi r^2)`` (``k'`` FOAs of
radius ``r`` per decision) where RLVC needs ``O(k n^2)`` (a SIFT pass over the
whole ``n x n`` image). Both are measured on the same natural scenes
(:func:`sim.scenes.load_scene`) at 160x120 to 1280x960, with the word cache off
(``cache_size=0``) so that every FOA and every full pass is really computed:

- (a) one FOA (``r = 10``) against one full-image SIFT pass with codebook lookup;
- (b) one decision of a tree of depth :data:`TREE_DEPTH`: a Saccade-Tree whose
  every internal node looks at a random FOA and has a child for every word
  (so each decision reads exactly ``TREE_DEPTH`` FOAs), against an RLVC tree of
  the same depth of presence tests (one full pass per decision). The
  Saccade-Tree decides on the scenes and on :data:`VIEWS` transformed views of
  each, so that its cost is averaged over many scanpaths. A Saccade-Tree
  learned on a 4x4 gridworld of 320x240 scenes is timed alongside, and so is
  the same kind of tree of **anchored** saccades (random offsets from the
  image's salient anchor, paper section V, :mod:`learner.anchor`), whose
  decisions also find the anchor once per image.

:func:`foa_lower_bound` compares the project's FOA extraction with OpenCV's
SIFT ``detectAndCompute`` on the same pre-cut grey crops, with OpenCV's default
thread count and with one thread.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from benchmarks import batch, check, compare, row
from learner.codebook import Codebook, to_gray
from learner.foa import FoaExtractor, valid_centre_ranges
from learner.history import History
from learner.percept import Percept
from learner.tree import AnchoredSaccadeTest, PresenceTest, SaccadeTest, SaccadeTree
from sim.scenes import load_scene, transformed_views

SIZES = ((160, 120), (320, 240), (640, 480), (1280, 960))
SCENES = ("astronaut", "chelsea", "coffee", "brick")
RADIUS = 10
N_CODEWORDS = 5
TREE_DEPTH = 3
LEARNED_SIZE = (320, 240)
FOAS_PER_IMAGE = 20
VIEWS = 5
#: Targets (docs/performance.md). The full SIFT pass against one FOA at 320x240: 20x.
TARGET_RATIO_320 = 20.0
#: RLVC's decision against Saccade-Tree's at 320x240: at least this share of its bound, the
#: full pass over one FOA divided by the FOAs the decision reads (a fixed 20x was above what
#: a decision reading 2-3 FOAs can reach).
TARGET_SHARE_OF_BOUND = 0.9
#: RLVC's decision against an anchored Saccade-Tree's at 640x480 (docs/results.md, Fig. 7a).
TARGET_RATIO_ANCHORED_640 = 5.0
TARGET_SCALE_GROWTH = 0.20
TARGET_BOUND_RATIO = 1.5


def fit_codebook(scenes: tuple[str, ...]) -> Codebook:
    """A ``N_CODEWORDS`` codebook of the scenes at 320x240 (its content does not change the costs)."""
    return Codebook(N_CODEWORDS, seed=0).fit([load_scene(name, (320, 240)) for name in scenes])


def random_saccade_tree(
    width: int, height: int, depth: int, n_values: int, rng: np.random.Generator,
    anchored: bool = False,
) -> SaccadeTree:
    """A complete Saccade-Tree of ``depth`` levels of saccades to random FOAs, a child per word;
    ``anchored``: to random offsets within half the image's half-size from its anchor."""
    xs, ys = valid_centre_ranges(width, height, RADIUS)
    if anchored:
        xs, ys = range(-width // 4, width // 4 + 1), range(-height // 4, height // 4 + 1)
    kind = AnchoredSaccadeTest if anchored else SaccadeTest
    tree, frontier = SaccadeTree(), [0]
    for _ in range(depth):
        grown = []
        for leaf in frontier:
            test = kind(int(rng.integers(xs.start, xs.stop)), int(rng.integers(ys.start, ys.stop)))
            grown += tree.split(leaf, test, dict.fromkeys(range(n_values), 1))
        frontier = grown
    return tree


def presence_tree(depth: int, n_codewords: int, rng: np.random.Generator) -> SaccadeTree:
    """A complete RLVC tree of ``depth`` levels, each testing the presence of a different word."""
    words = rng.permutation(n_codewords)[:depth]
    tree, frontier = SaccadeTree(), [0]
    for word in words:
        grown = []
        for leaf in frontier:
            grown += tree.split(leaf, PresenceTest(int(word)), {0: 1, 1: 1})
        frontier = grown
    return tree


def _decisions(tree: SaccadeTree, extractor: FoaExtractor, images: list[np.ndarray]) -> list:
    history = History(0)
    return [lambda image=image: tree.traverse(Percept(image, extractor, history)) for image in images]


def _pixels_per_call(extractor: FoaExtractor, calls: list) -> tuple[float, float]:
    """Pixels SIFT processed and extractions run per call, counted over one pass of ``calls``."""
    extractor.reset_counters()
    for call in calls:
        call()
    pixels, extractions = extractor.pixels_processed, extractor.n_extractions
    extractor.reset_counters()
    return pixels / len(calls), extractions / len(calls)


def learned_saccade_tree(quick: bool, seed: int = 0):
    """A Saccade-Tree learned (paper defaults) on a 4x4 gridworld whose cells show 320x240 scenes.

    Every cell shows its own scene, the first 16 of :func:`sim.scenes.list_scenes`
    at :data:`LEARNED_SIZE`. Returns the agent, the free cells' images and what
    learning took.
    """
    from gymnasium.wrappers import TimeLimit

    from learner import SaccadeTreeAgent
    from sim.gridworld import VisualGridworldEnv
    from sim.scenes import list_scenes

    images = np.stack([load_scene(name, LEARNED_SIZE) for name in list_scenes()[:16]])
    env = TimeLimit(VisualGridworldEnv(images=images), max_episode_steps=100)
    started = time.perf_counter()
    agent = SaccadeTreeAgent(seed=seed, max_episodes=20 if quick else 100).learn(env)
    grid = env.unwrapped
    cells = [grid.cell_image(cell) for cell in grid.free_cells()]
    return agent, cells, {**agent.summary(), "learn_seconds": time.perf_counter() - started}


def perception_per_decision(codebook: Codebook, scenes: tuple[str, ...], rounds: int, quick: bool,
                            seed: int = 0) -> dict:
    """Sections (a) and (b) at every size of :data:`SIZES`, all timed side by side in one :func:`compare`."""
    from learner.measures import perception_cost_per_decision

    rng = np.random.default_rng(seed)
    extractor = FoaExtractor(codebook, RADIUS, cache_size=0)
    batches, pixels = {}, {}
    for width, height in SIZES:
        originals = [load_scene(name, (width, height)) for name in scenes]
        views = originals + [view for image in originals for view in transformed_views(image, VIEWS, rng)]
        xs, ys = valid_centre_ranges(width, height, RADIUS)
        foas = [
            (image, int(rng.integers(xs.start, xs.stop)), int(rng.integers(ys.start, ys.stop)))
            for image in originals
            for _ in range(FOAS_PER_IMAGE)
        ]
        saccade_tree = random_saccade_tree(width, height, TREE_DEPTH, N_CODEWORDS + 1, rng)
        calls = {
            "foa": [lambda foa=foa: extractor.word(*foa) for foa in foas],
            "full_pass": [lambda image=image: extractor.bag_of_words(image) for image in originals],
            # each view decided on a few times, so that the batch takes as long as the FOAs above
            "saccade_tree": _decisions(saccade_tree, extractor, views * max(1, FOAS_PER_IMAGE // (TREE_DEPTH * (1 + VIEWS)))),
            "rlvc_tree": _decisions(presence_tree(TREE_DEPTH, N_CODEWORDS, rng), extractor, originals),
        }
        anchored_tree = random_saccade_tree(width, height, TREE_DEPTH, N_CODEWORDS + 1, rng, anchored=True)
        calls["anchored_tree"] = _decisions(anchored_tree, extractor, views * max(1, FOAS_PER_IMAGE // (TREE_DEPTH * (1 + VIEWS))))
        for kind, kind_calls in calls.items():
            name = f"{kind}@{width}x{height}"
            batches[name] = batch(kind_calls)
            pixels[name] = _pixels_per_call(extractor, kind_calls)
    agent, cells, learned = learned_saccade_tree(quick, seed)
    batches["learned_saccade_tree"] = (lambda: perception_cost_per_decision(agent, cells), len(cells))
    cost = perception_cost_per_decision(agent, cells)
    pixels["learned_saccade_tree"] = (cost["pixels"], cost["extractions"])
    timings = compare(batches, rounds)
    measured = {
        name: {**timings[name], "pixels": pixels[name][0], "extractions": pixels[name][1]}
        for name in batches
    }
    measured["learned_saccade_tree"]["learned"] = learned
    return measured


def foa_lower_bound(codebook: Codebook, scenes: tuple[str, ...], rounds: int, seed: int = 1) -> dict:
    """The FOA extraction against bare ``cv2`` SIFT on the same pre-cut crops, 320x240, r = 10.

    The crops are what :class:`learner.foa.FoaExtractor` cuts (``r + margin``
    around the centre, clipped to the image), already grey and contiguous.
    Both are timed with OpenCV's default number of threads and with one.
    """
    rng = np.random.default_rng(seed)
    extractor = FoaExtractor(codebook, RADIUS, cache_size=0)
    reach = RADIUS + extractor.margin
    sift = cv2.SIFT_create()
    word_calls, sift_calls = [], []
    for name in scenes:
        image = load_scene(name, (320, 240))
        gray = to_gray(image)
        xs, ys = valid_centre_ranges(320, 240, RADIUS)
        for _ in range(FOAS_PER_IMAGE):
            x, y = int(rng.integers(xs.start, xs.stop)), int(rng.integers(ys.start, ys.stop))
            crop = np.ascontiguousarray(gray[max(0, y - reach) : y + reach + 1, max(0, x - reach) : x + reach + 1])
            word_calls.append(lambda image=image, x=x, y=y: extractor.word(image, x, y))
            sift_calls.append(lambda crop=crop: sift.detectAndCompute(crop, None))
    default_threads = cv2.getNumThreads()

    def with_threads(n_threads: int, calls: list):
        run, count = batch(calls)

        def threaded() -> None:
            cv2.setNumThreads(n_threads)
            run()

        return threaded, count

    batches = {}
    for n_threads, label in ((default_threads, "default threads"), (1, "1 thread")):
        batches[f"foa ({label})"] = with_threads(n_threads, word_calls)
        batches[f"sift crop ({label})"] = with_threads(n_threads, sift_calls)
    try:
        timings = compare(batches, rounds)
    finally:
        cv2.setNumThreads(default_threads)
    return {"default_threads": default_threads, "timings": timings}


def run(quick: bool = False, sections=("perception", "foa-bound")) -> dict:
    """The perception sections asked for; returns ``{"data", "rows", "checks"}`` for :mod:`benchmarks.run`."""
    scenes = SCENES[:2] if quick else SCENES[:3]
    rounds = 3 if quick else 7
    codebook = fit_codebook(SCENES)
    rows, checks, data = [], [], {"scenes": list(scenes), "rounds": rounds}
    if "perception" in sections:
        data["perception"] = measured = perception_per_decision(codebook, scenes, rounds, quick)
        rows += _perception_rows(measured)
        checks += _perception_checks(measured)
    if "foa-bound" in sections:
        data["foa_bound"] = bound = foa_lower_bound(codebook, scenes, rounds)
        timings, threads = bound["timings"], bound["default_threads"]
        for label in ("default threads", "1 thread"):
            shown = f"{label} ({threads})" if label == "default threads" else label
            for kind, title in (("foa", "FOA extraction (project code)"),
                                ("sift crop", "cv2 SIFT on the pre-cut crop")):
                timing = timings[f"{kind} ({label})"]
                rows.append(row("foa-bound", f"{title}, {shown}", timing["best"] * 1e3, "ms",
                                f"median {timing['median'] * 1e3:.3f} ms, cpu {timing['cpu_median'] * 1e3:.3f} ms"))
        ratio = timings["foa (default threads)"]["best"] / timings["sift crop (default threads)"]["best"]
        checks.append(check("FOA extraction / bare SIFT on the crop", ratio, f"<= {TARGET_BOUND_RATIO}",
                            ratio <= TARGET_BOUND_RATIO))
    return {"data": data, "rows": rows, "checks": checks}


def _perception_rows(measured: dict) -> list[dict]:
    rows = []
    for width, height in SIZES:
        size = f"{width}x{height}"
        foa, full, saccade, rlvc = (
            measured[f"{kind}@{size}"] for kind in ("foa", "full_pass", "saccade_tree", "rlvc_tree")
        )
        anchored = measured[f"anchored_tree@{size}"]
        rows += [
            row("perception", f"(a) one FOA, r={RADIUS}, {size}", foa["best"] * 1e3, "ms",
                f"{foa['pixels']:.0f} px, cpu {foa['cpu_median'] * 1e3:.2f} ms"),
            row("perception", f"(a) full SIFT pass + codebook, {size}", full["best"] * 1e3, "ms",
                f"{full['pixels']:.0f} px, cpu {full['cpu_median'] * 1e3:.1f} ms; "
                f"{full['best'] / foa['best']:.0f}x one FOA"),
            row("perception", f"(b) Saccade-Tree decision, depth {TREE_DEPTH}, {size}", saccade["best"] * 1e3,
                "ms", f"{saccade['pixels']:.0f} px in {saccade['extractions']:.0f} FOAs, "
                f"cpu {saccade['cpu_median'] * 1e3:.2f} ms"),
            row("perception", f"(b) RLVC decision, depth {TREE_DEPTH}, {size}", rlvc["best"] * 1e3, "ms",
                f"{rlvc['pixels']:.0f} px, cpu {rlvc['cpu_median'] * 1e3:.1f} ms; "
                f"{rlvc['best'] / saccade['best']:.1f}x Saccade-Tree"),
            row("perception", f"(b) anchored Saccade-Tree decision, depth {TREE_DEPTH}, {size}",
                anchored["best"] * 1e3, "ms",
                f"{anchored['pixels']:.0f} px in {anchored['extractions']:.0f} FOAs and one anchor, "
                f"cpu {anchored['cpu_median'] * 1e3:.2f} ms; RLVC is {rlvc['best'] / anchored['best']:.1f}x "
                f"in time, {rlvc['pixels'] / anchored['pixels']:.1f}x in pixels"),
        ]
    learned = measured["learned_saccade_tree"]
    found = learned["learned"]
    rows.append(row(
        "perception", "(b) learned Saccade-Tree decision, 4x4 gridworld of 320x240 scenes",
        learned["best"] * 1e3, "ms",
        f"{learned['pixels']:.0f} px in {learned['extractions']:.2f} FOAs, cpu {learned['cpu_median'] * 1e3:.2f} ms; "
        f"{found['n_states']} states, depth {found['avg_depth']:.2f}; RLVC's decision at 320x240 is "
        f"{measured['rlvc_tree@320x240']['best'] / learned['best']:.1f}x"))
    return rows


def _bound_check(name: str, ratio: float, bound: float, one_foa: float, foas: float) -> dict:
    """``ratio`` against ``TARGET_SHARE_OF_BOUND`` of its bound, the bound printed beside it."""
    target = TARGET_SHARE_OF_BOUND * bound
    return check(f"{name}; bound {bound:.1f}x = full pass / one FOA ({one_foa:.1f}x) / {foas:.2f} FOAs read",
                 ratio, f">= {TARGET_SHARE_OF_BOUND} x bound = {target:.1f}", ratio >= target)


def _perception_checks(measured: dict) -> list[dict]:
    ratio = measured["rlvc_tree@320x240"]["best"] / measured["saccade_tree@320x240"]["best"]
    one_foa = measured["full_pass@320x240"]["best"] / measured["foa@320x240"]["best"]
    growth = measured["saccade_tree@1280x960"]["best"] / measured["saccade_tree@160x120"]["best"] - 1
    learned_ratio = measured["rlvc_tree@320x240"]["best"] / measured["learned_saccade_tree"]["best"]
    bound = one_foa / measured["saccade_tree@320x240"]["extractions"]
    learned_bound = one_foa / measured["learned_saccade_tree"]["extractions"]
    rlvc_640, anchored_640 = measured["rlvc_tree@640x480"], measured["anchored_tree@640x480"]
    anchored_ratio = min(rlvc_640["best"] / anchored_640["best"], rlvc_640["pixels"] / anchored_640["pixels"])
    return [
        check(f"640x480: RLVC / anchored Saccade-Tree per decision, the lower of time and pixels "
              f"(trees of depth {TREE_DEPTH})", anchored_ratio, f">= {TARGET_RATIO_ANCHORED_640:.0f}",
              anchored_ratio >= TARGET_RATIO_ANCHORED_640),
        _bound_check("320x240: RLVC / learned Saccade-Tree time per decision", learned_ratio,
                     learned_bound, one_foa, measured["learned_saccade_tree"]["extractions"]),
        _bound_check(f"320x240: RLVC / Saccade-Tree time per decision (trees of depth {TREE_DEPTH})",
                     ratio, bound, one_foa, measured["saccade_tree@320x240"]["extractions"]),
        check("320x240: full SIFT pass / one FOA", one_foa, f">= {TARGET_RATIO_320:.0f}",
              one_foa >= TARGET_RATIO_320),
        check("Saccade-Tree decision time, 1280x960 relative to 160x120", growth,
              f"<= +{TARGET_SCALE_GROWTH:.2f}", growth <= TARGET_SCALE_GROWTH),
    ]
