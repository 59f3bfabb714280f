"""Candidate tests a leaf may split on (paper sections II.D, III.B; docs/algorithm.md, 'The tree').

Each leaf owns ``q`` candidate saccades plus ``2n`` history candidates (the
action and the state at lags ``1..n``). Saccades are drawn

- ``"random"``: uniformly over the centres that keep the FOA inside the image;
- ``"relative"``: around the end of the saccade that led to the leaf (the
  image centre at the root): ``q`` directions evenly spaced, with a random
  phase, at distance ``step`` pixels, clipped into the image.

With anchored saccades (``frame`` other than ``"image"``; paper section V,
:mod:`learner.anchor`) the same draws are made in offsets from the anchor
instead of pixels: within ``reach`` times half the image's width and height of
it, the anchor itself (offset 0) standing for the image centre at the root.

With ``n_past`` above 0 a leaf also gets that many FOAs of past percepts
(:class:`learner.tree.PastSaccadeTest`), drawn uniformly over the valid centres
and the lags ``1..past_lags``.

Every FOA along a root-to-leaf path is distinct (the paper's condition), and a
test already on the path is never offered again.
"""

from __future__ import annotations

import numpy as np

from learner.anchor import SACCADE_FRAMES
from learner.foa import valid_centre_ranges
from learner.tree import (
    AnchoredSaccadeTest,
    HistoryTest,
    PastSaccadeTest,
    SaccadeTest,
    saccade_of,
)

CANDIDATE_MODES = ("random", "relative")


class CandidateGenerator:
    """Draws the candidate tests of a new leaf."""

    def __init__(
        self,
        width: int,
        height: int,
        radius: int,
        n_saccades: int,
        mode: str = "random",
        history_depth: int = 0,
        step: int | None = None,
        frame: str = "image",
        reach: float = 0.5,
        sensors: tuple = (),
        n_past: int = 0,
        past_lags: int = 1,
    ):
        if mode not in CANDIDATE_MODES:
            raise ValueError(f"candidate mode must be one of {CANDIDATE_MODES}, got {mode!r}")
        if int(n_saccades) != n_saccades or n_saccades < 0:
            raise ValueError(f"the number of candidate saccades must be >= 0, got {n_saccades!r}")
        if frame not in SACCADE_FRAMES:
            raise ValueError(f"saccade frame must be one of {SACCADE_FRAMES}, got {frame!r}")
        self.frame = frame
        # Where saccades may go: FOA centres in the image, or offsets from the anchor.
        self.xs, self.ys = valid_centre_ranges(width, height, radius)
        self.image_xs, self.image_ys = self.xs, self.ys  # past FOAs are image-locked
        if frame != "image":
            if not 0 < reach <= 2:
                raise ValueError(f"the anchor reach must be in (0, 2], got {reach!r}")
            reach_x, reach_y = round(reach * width / 2), round(reach * height / 2)
            self.xs, self.ys = range(-reach_x, reach_x + 1), range(-reach_y, reach_y + 1)
        self.width, self.height, self.radius = width, height, radius
        self.n_saccades = int(n_saccades)
        self.mode = mode
        self.history_depth = int(history_depth)
        self.sensors = tuple(sensors)  # SensorTests offered at every leaf, like the history's
        if int(n_past) != n_past or n_past < 0 or int(past_lags) != past_lags or past_lags < 1:
            raise ValueError(
                f"past candidates need a count >= 0 and lags >= 1, got {n_past!r}, {past_lags!r}"
            )
        self.n_past, self.past_lags = int(n_past), int(past_lags)
        self.step = int(step) if step else 2 * radius
        if self.step <= 0:
            raise ValueError(f"the relative step must be positive, got {step!r}")

    def history_candidates(self) -> list[HistoryTest]:
        return [
            HistoryTest(lag, of)
            for lag in range(1, self.history_depth + 1)
            for of in ("action", "state")
        ]

    def draw(self, path_tests, rng: np.random.Generator) -> tuple:
        """Fresh candidates for a leaf whose root path holds ``path_tests`` (in order)."""
        used = set(path_tests)
        saccades_on_path = [s for s in map(saccade_of, path_tests) if s is not None]
        if self.mode == "random":
            centre = None
        elif not saccades_on_path:
            centre = (self.width // 2, self.height // 2) if self.frame == "image" else (0, 0)
        else:
            centre = self._point(saccades_on_path[-1])
        saccades = self._relative(centre, used, rng) if centre else []
        saccades += self._random(self.n_saccades - len(saccades), used | set(saccades), rng)
        past = self._past(used, rng)
        history = [t for t in self.history_candidates() if t not in used]
        sensors = [t for t in self.sensors if t not in used]
        return tuple(saccades + past + history + sensors)

    def _test(self, x: int, y: int):
        """The saccade to pixel ``(x, y)``, or to offset ``(x, y)`` from the anchor."""
        if self.frame == "image":
            return SaccadeTest(x, y)
        return AnchoredSaccadeTest(x, y, self.frame == "anchored-similarity")

    @staticmethod
    def _point(test) -> tuple[int, int]:
        return (test.x, test.y) if isinstance(test, SaccadeTest) else (test.dx, test.dy)

    def _relative(self, centre, used, rng) -> list:
        phase = rng.uniform(0, 2 * np.pi)
        found = []
        for k in range(self.n_saccades):
            angle = phase + 2 * np.pi * k / self.n_saccades
            x = int(
                np.clip(
                    round(centre[0] + self.step * np.cos(angle)), self.xs.start, self.xs.stop - 1
                )
            )
            y = int(
                np.clip(
                    round(centre[1] + self.step * np.sin(angle)), self.ys.start, self.ys.stop - 1
                )
            )
            test = self._test(x, y)
            if test not in used and test not in found:
                found.append(test)
        return found

    def _past(self, used, rng) -> list:
        """``n_past`` distinct FOAs of past percepts, none already on the path."""
        found: list = []
        for _ in range(100 * max(self.n_past, 1)):
            if len(found) >= self.n_past:
                break
            test = PastSaccadeTest(
                int(rng.integers(self.image_xs.start, self.image_xs.stop)),
                int(rng.integers(self.image_ys.start, self.image_ys.stop)),
                int(rng.integers(1, self.past_lags + 1)),
            )
            if test not in used and test not in found:
                found.append(test)
        return found

    def _random(self, count, used, rng) -> list:
        found: list = []
        capacity = len(self.xs) * len(self.ys) - len(used)
        for _ in range(100 * max(count, 1)):
            if len(found) >= min(count, capacity):
                break
            test = self._test(
                int(rng.integers(self.xs.start, self.xs.stop)),
                int(rng.integers(self.ys.start, self.ys.stop)),
            )
            if test not in used and test not in found:
                found.append(test)
        return found
