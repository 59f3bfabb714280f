"""Tabular Q-learning on the true position: the paper's "traditional RL" baseline (Fig. 4).

The agent is told where it is (``info["cell"]`` of the visual gridworld, or any
other hashable entry of ``info`` named by ``state_key``) and never looks at
the image. Its states are the positions, one Q row each, learned by eq. 2
with the same :class:`learner.qtable.QTable` and epsilon-greedy selection as
Saccade-Tree, so that the two differ only in where their states come from
(docs/algorithm.md, 'Tabular Q-learning'). :meth:`TabularQAgent.save` writes the
learned table as JSON so that another experiment can reuse it (the e-puck audit's
pose oracle, experiments/audit_epuck.py).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from learner.agent import NotFittedError
from learner.jsonable import to_jsonable, write_atomically
from learner.qtable import QTable

TABULAR_FORMAT = "saccade-tree-tabular"
TABULAR_VERSION = 1


class TabularQAgent:
    """Q-learning with the true position as the state (paper III.A, Fig. 4a).

    Parameters
    ----------
    learning_rate : float
        ``alpha`` of eq. 2, in (0, 1].
    discount : float
        ``gamma`` of eq. 2, in [0, 1].
    epsilon : float
        Exploration rate of epsilon-greedy selection, in [0, 1].
    n_episodes : int
        Episodes of learning (the paper's Fig. 4a shows 30).
    seed : int
        Seeds exploration and the environment's first reset.
    state_key : str
        The ``info`` entry that holds the position (``"cell"`` in the gridworld).

    Learned attributes (after :meth:`learn` or :meth:`load`): ``q_table_`` (a
    :class:`learner.qtable.QTable` keyed by position), ``curve_`` (the return
    of each episode, in order), ``steps_`` (the steps of each episode);
    ``context_`` (after :meth:`load`): what :meth:`save` was told the states are.
    """

    method = "tabular"

    def __init__(
        self,
        learning_rate: float = 0.5,
        discount: float = 0.9,
        epsilon: float = 0.2,
        n_episodes: int = 100,
        seed: int = 0,
        state_key: str = "cell",
    ):
        if not 0 < learning_rate <= 1:
            raise ValueError(f"learning_rate must be in (0, 1], got {learning_rate!r}")
        if not 0 <= discount <= 1:
            raise ValueError(f"discount must be in [0, 1], got {discount!r}")
        if not 0 <= epsilon <= 1:
            raise ValueError(f"epsilon must be in [0, 1], got {epsilon!r}")
        if isinstance(n_episodes, bool) or int(n_episodes) != n_episodes or n_episodes < 1:
            raise ValueError(f"n_episodes must be a whole number >= 1, got {n_episodes!r}")
        self.learning_rate = learning_rate
        self.discount = discount
        self.epsilon = epsilon
        self.n_episodes = int(n_episodes)
        self.seed = seed
        self.state_key = state_key
        self.q_table_: QTable | None = None

    @property
    def is_fitted(self) -> bool:
        return self.q_table_ is not None

    def learn(self, env) -> TabularQAgent:
        """Run ``n_episodes`` episodes of epsilon-greedy Q-learning (eq. 2) on ``env``.

        ``env`` must report the position in ``info[state_key]`` after ``reset``
        and every ``step``, and should be time-limited (a ``TimeLimit``).
        """
        space = env.action_space
        if not hasattr(space, "n"):
            raise ValueError(f"tabular Q-learning needs a discrete action space, got {space}")
        rng = np.random.default_rng(self.seed)
        self.q_table_ = QTable(int(space.n))
        self.curve_: list[float] = []
        self.steps_: list[int] = []
        seed = int(rng.integers(2**31 - 1))
        for episode in range(self.n_episodes):
            _, info = env.reset(seed=seed if episode == 0 else None)
            state = self._state(info)
            total, steps = 0.0, 0
            while True:
                action = self.q_table_.select(state, rng, "epsilon-greedy", self.epsilon)
                _, reward, terminated, truncated, info = env.step(action)
                next_state = self._state(info)
                self.q_table_.update(
                    state,
                    action,
                    float(reward),
                    next_state,
                    terminated,
                    self.learning_rate,
                    self.discount,
                )
                total += float(reward)
                steps += 1
                state = next_state
                if terminated or truncated:
                    break
            self.curve_.append(total)
            self.steps_.append(steps)
        return self

    def act(self, info: dict) -> int:
        """The greedy action at the position ``info[state_key]`` (ties: lowest action)."""
        self._require_fitted()
        return self.q_table_.greedy(self._state(info))

    def summary(self) -> dict:
        """States (positions where the agent chose an action; the terminal goal never gets a row)."""
        self._require_fitted()
        return {
            "method": self.method,
            "n_states": len(self.q_table_.rows),
            "episodes": self.n_episodes,
            "last_return": self.curve_[-1],
        }

    def save(self, path, context: dict | None = None) -> Path:
        """Write the settings, the Q-table and the curve as JSON, atomically.

        ``context`` (plain JSON values) says what the states are, e.g. how an experiment
        binned the pose; :meth:`load` gives it back as ``context_``.
        """
        self._require_fitted()
        path = Path(path)
        if path.is_dir():
            raise ValueError(f"{path} is a folder; give the table a file name, e.g. {path / 'oracle.json'}")
        data = {
            "format": TABULAR_FORMAT,
            "version": TABULAR_VERSION,
            "method": self.method,
            "settings": {
                "learning_rate": self.learning_rate,
                "discount": self.discount,
                "epsilon": self.epsilon,
                "n_episodes": self.n_episodes,
                "seed": self.seed,
                "state_key": self.state_key,
            },
            "context": context or {},
            "q_table": self.q_table_.to_dict(),
            "curve": self.curve_,
            "steps": self.steps_,
        }
        path.parent.mkdir(parents=True, exist_ok=True)
        return write_atomically(path, json.dumps(to_jsonable(data), allow_nan=False))

    @classmethod
    def load(cls, path) -> TabularQAgent:
        """Read a table written by :meth:`save`; a file of another kind raises ``ValueError`` naming it."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no tabular Q file at {path}; check the path")
        try:
            data = json.loads(path.read_text())
            if not isinstance(data, dict) or data.get("format") != TABULAR_FORMAT:
                found = data.get("format") if isinstance(data, dict) else type(data).__name__
                raise ValueError(f"format is {found!r}, not {TABULAR_FORMAT!r}")
            agent = cls(**data["settings"])
            agent.q_table_ = QTable.from_dict(data["q_table"], state=_hashable)
            agent.curve_ = [float(value) for value in data["curve"]]
            agent.steps_ = [int(value) for value in data["steps"]]
            agent.context_ = dict(data["context"])
            return agent
        except (ValueError, KeyError, TypeError) as error:
            raise ValueError(
                f"{path} is not a readable tabular Q table ({type(error).__name__}: {error})"
            ) from error

    def _require_fitted(self) -> None:
        if not self.is_fitted:
            raise NotFittedError(
                f"this {type(self).__name__} has not learned yet: call learn(env) first"
            )

    def _state(self, info: dict):
        if self.state_key not in info:
            raise ValueError(
                f"info has no {self.state_key!r} entry (keys: {sorted(info)}); the tabular "
                "baseline needs the true position there; set state_key"
            )
        return info[self.state_key]


def _hashable(state):
    """A state read back from JSON: lists (written from tuples) become tuples again."""
    return tuple(_hashable(item) for item in state) if isinstance(state, list) else state
