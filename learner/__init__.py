"""Saccade-Tree: learning where to look and what to do (Borji et al.).

The algorithm only; it knows nothing of MuJoCo, the environments or logging.
"""

from learner.agent import NotFittedError, SaccadeTreeAgent
from learner.anchor import Anchor, find_anchor
from learner.codebook import Codebook
from learner.config import AgentConfig
from learner.events import Callback, EpisodeEvent, PhaseEvent, StepEvent
from learner.foa import FoaExtractor
from learner.history import NULL, History
from learner.qtable import QTable
from learner.rlvc import RLVCAgent
from learner.tree import (
    AnchoredSaccadeTest,
    EqualsTest,
    HistoryTest,
    PresenceTest,
    SaccadeTest,
    SaccadeTree,
)

__all__ = [
    "NULL",
    "AgentConfig",
    "Anchor",
    "AnchoredSaccadeTest",
    "Callback",
    "Codebook",
    "EpisodeEvent",
    "EqualsTest",
    "FoaExtractor",
    "History",
    "HistoryTest",
    "NotFittedError",
    "PhaseEvent",
    "PresenceTest",
    "QTable",
    "RLVCAgent",
    "SaccadeTest",
    "SaccadeTree",
    "SaccadeTreeAgent",
    "StepEvent",
    "find_anchor",
]
