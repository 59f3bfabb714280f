"""The RLVC baseline (Jodogne and Piater; paper section I and Fig. 7a; docs/algorithm.md, 'RLVC').

Reinforcement Learning of Visual Classes tests "does codeword ``w`` occur
anywhere in the image", which needs a full-image SIFT pass per decision, and
splits a leaf into two children (absent 0, present 1). Everything else — the
TD-error memories, Table II, eq. 6, the two-phase loop, pruning — is
Saccade-Tree's own code, so that only the perception differs.
"""

from __future__ import annotations

from learner.agent import SaccadeTreeAgent
from learner.tree import PresenceTest


class PresenceCandidates:
    """Every codeword not yet tested on the path is a candidate (RLVC has no saccades, no history)."""

    def __init__(self, n_codewords: int):
        self.tests = tuple(PresenceTest(word) for word in range(n_codewords))

    def draw(self, path_tests, rng) -> tuple:
        used = set(path_tests)
        return tuple(test for test in self.tests if test not in used)


class RLVCAgent(SaccadeTreeAgent):
    """RLVC: the same learner over binary "codeword present anywhere" tests."""

    method = "rlvc"

    def _build_perception(self) -> None:
        super()._build_perception()
        self.candidates_ = PresenceCandidates(self.codebook_.n_codewords)
