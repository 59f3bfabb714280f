"""Candidate tests a leaf may split on (paper section II.D, III.B; SPEC.md 2).

Each leaf owns ``q`` candidate saccades plus ``2n`` history candidates (the
action and the state at lags ``1..n``). Saccades are drawn

- ``"random"``: uniformly over the centres that keep the FOA inside the image;
- ``"relative"``: around the end of the saccade that led to the leaf (the
  image centre at the root): ``q`` directions evenly spaced, with a random
  phase, at distance ``step`` pixels, clipped into the image.

Every FOA along a root-to-leaf path is distinct (the paper's condition), and a
test already on the path is never offered again.
"""

from __future__ import annotations

import numpy as np

from learner.foa import valid_centre_ranges
from learner.tree import HistoryTest, SaccadeTest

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
    ):
        if mode not in CANDIDATE_MODES:
            raise ValueError(f"candidate mode must be one of {CANDIDATE_MODES}, got {mode!r}")
        if int(n_saccades) != n_saccades or n_saccades < 0:
            raise ValueError(f"the number of candidate saccades must be >= 0, got {n_saccades!r}")
        self.xs, self.ys = valid_centre_ranges(width, height, radius)
        self.width, self.height, self.radius = width, height, radius
        self.n_saccades = int(n_saccades)
        self.mode = mode
        self.history_depth = int(history_depth)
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
        saccades_on_path = [t for t in path_tests if isinstance(t, SaccadeTest)]
        if self.mode == "random" or not saccades_on_path:
            centre = None if self.mode == "random" else (self.width // 2, self.height // 2)
        else:
            centre = (saccades_on_path[-1].x, saccades_on_path[-1].y)
        saccades = self._relative(centre, used, rng) if centre else []
        saccades += self._random(self.n_saccades - len(saccades), used | set(saccades), rng)
        history = [t for t in self.history_candidates() if t not in used]
        return tuple(saccades + history)

    def _relative(self, centre, used, rng) -> list[SaccadeTest]:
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
            test = SaccadeTest(x, y)
            if test not in used and test not in found:
                found.append(test)
        return found

    def _random(self, count, used, rng) -> list[SaccadeTest]:
        found: list[SaccadeTest] = []
        capacity = len(self.xs) * len(self.ys) - len(used)
        for _ in range(100 * max(count, 1)):
            if len(found) >= min(count, capacity):
                break
            test = SaccadeTest(
                int(rng.integers(self.xs.start, self.xs.stop)),
                int(rng.integers(self.ys.start, self.ys.stop)),
            )
            if test not in used and test not in found:
                found.append(test)
        return found
