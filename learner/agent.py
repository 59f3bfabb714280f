"""The Saccade-Tree agent: Table I, the main loop of the paper.

The agent keeps perception, the episode loop, the events and persistence; how the tree
grows between phases is the config's strategy (``tree_fitting``, learner/growth.py): the
paper's incremental refinement described below, or a tree refitted from the run's kept
experience (``fitted-q``, ``teacher-student``).

``SaccadeTreeAgent(**config)`` only stores its settings; :meth:`learn` builds
``codebook_``, ``tree_`` and ``q_table_`` by alternating

1. a **tree-update phase** (RL fixed, Table I lines 3-9): ``max_episodes``
   episodes with the current policy; at each step the TD error ``Delta_t``
   (eq. 3) is stored with the values of the leaf's candidate tests (eq. 5, 8);
2. **refinement** (lines 10-14): every leaf with more than ``mem_threshold``
   items that Table II finds aliased is split on the candidate of eq. 6 with
   the largest variance reduction; a leaf none of whose candidates reduces the
   variance keeps its place, draws fresh candidates and stays aliased; memories
   are then cleared (or, with ``kept_items``, kept across phases for the leaves not
   split: U-Tree's instances, docs/algorithm.md, 'Kept memory');
3. a **policy phase** (tree fixed, lines 15-20): ``max_episodes`` episodes of
   Q-learning (eq. 2).

until a tree-update phase finds no aliased leaf and Q has settled (extra policy
phases are run, up to ``max_settle_phases``, until every (leaf, action) a
tree-update phase tried has a mean |Delta| below ``settle_tolerance``;
docs/algorithm.md, 'Learning'), or ``max_iterations``. The tree is then post-pruned.
Calling :meth:`learn` again (on a changed environment, section III.D) keeps growing
the same tree.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from learner.anchor import AnchorReferences
from learner.candidates import CandidateGenerator
from learner.codebook import Codebook
from learner.config import AgentConfig
from learner.episodes import EpisodeRecord, PhaseStats, phase_stats
from learner.events import (
    POLICY,
    TREE_UPDATE,
    Callback,
    CallbackList,
    EpisodeEvent,
    PhaseEvent,
    StepEvent,
)
from learner.fitted import Experience, grid_points, grid_row, grid_tests
from learner.foa import FoaExtractor, codebook_from_dict, make_codebook
from learner.growth import GROWTHS
from learner.history import NULL, History
from learner.jsonable import read_json_file, write_atomically
from learner.memory import LeafMemory
from learner.parallel import run_phase
from learner.percept import Percept
from learner.pruning import prune
from learner.qtable import QTable
from learner.tree import HistoryTest, SaccadeTree, SensorTest, Traversal

MODEL_FORMAT = "saccade-tree-model"
#: The model file's version: 2 added the teacher-student settings (a version-1 file reads on).
MODEL_VERSION = 2
#: Simulated time per decision when the environment reports no clock of its own.
DEFAULT_STEP_SECONDS = 0.1


class NotFittedError(RuntimeError):
    """The agent was asked to act before it learned (or loaded) a model."""


class SaccadeTreeAgent:
    """Learns where to look and what to do (paper section II).

    Parameters are the fields of :class:`learner.config.AgentConfig`, given as
    keywords or as ``config=``.

    Learned attributes (after :meth:`learn` or :meth:`load`): ``codebook_``,
    ``tree_``, ``q_table_``, ``converged_``, ``curve_`` (one record per phase),
    ``unresolved_`` (aliased leaves no candidate could split).
    """

    method = "saccade-tree"

    def __init__(self, config: AgentConfig | None = None, **settings):
        if config is not None and settings:
            raise ValueError("give either config= or keyword settings, not both")
        self.config = config if config is not None else AgentConfig(**settings)
        self.growth = GROWTHS[self.config.tree_fitting]()  # how the tree grows (learner/growth.py)
        self.tree_: SaccadeTree | None = None
        self.anchor_references_: AnchorReferences | None = None
        self._pool = None  # the WorkerPool of the learn() call in progress, if workers > 1
        self._pending = None  # (model, clock) of a policy phase whose evaluation waits for a fit

    # -- public API ----------------------------------------------------------------
    @property
    def is_fitted(self) -> bool:
        return self.tree_ is not None

    def learn(
        self,
        env,
        callbacks=(),
        progress: bool = False,
        max_iterations: int | None = None,
        resume: bool = False,
        on_iteration=None,
        codebook: Codebook | None = None,
        evaluate=None,
        pool=None,
        experience: Experience | None = None,
    ) -> SaccadeTreeAgent:
        """Run Table I on ``env`` (a Gymnasium environment with a discrete action space).

        Parameters
        ----------
        callbacks : iterable of :class:`learner.events.Callback`
            Observers of every step, episode, phase and tree change.
        progress : bool
            Show a progress bar over iterations.
        max_iterations : int, optional
            Overrides ``config.max_iterations`` for this call.
        resume : bool
            Continue an interrupted call (from a checkpoint) instead of starting a
            new one: its iteration count and visit counts carry on.
        on_iteration : callable, optional
            ``on_iteration(agent)`` after each iteration, e.g. to save a checkpoint.
        codebook : Codebook, optional
            A fitted codebook to use instead of fitting one on images gathered from ``env``.
        evaluate : callable, optional
            ``evaluate(agent) -> float`` after every policy phase, e.g. the greedy success
            rate from fixed held-out starts; it is stored as ``greedy_success`` in the
            phase's record of ``curve_``, sent with its :class:`PhaseEvent` and shown in
            the progress bar. It must leave the agent's random generator alone (greedy
            rollouts do), so that it never changes what is learned. A fitted tree on
            workers is evaluated later, on a copy of the model of that phase, while the
            next fit runs (:meth:`_fit_phase`); ``evaluate`` then runs in a second thread.
        pool : learner.pool.WorkerPool, optional
            ``config.workers`` processes, each with its own env like ``env``: needed when
            ``workers > 1`` (learner/parallel.py says what runs where).
        experience : learner.fitted.Experience, optional
            A batch strategy's kept experience to start from instead of none: a trained
            model's own (its run's ``experience.json``), when learning goes on in a changed
            env (section III.D), so that the first fit there still knows what the old room
            taught; the newest ``fitted_experience`` decisions are kept as the new ones come.
        """
        callback = CallbackList(
            list(callbacks) if not isinstance(callbacks, Callback) else [callbacks]
        )
        if not self.is_fitted:
            self._initialize(env, codebook)
        else:
            self.check_env(env)
        if not resume or self.call_iteration_ is None:
            self.call_iteration_ = 0
            self.visits_ = Counter()
            self.settle_rounds_ = 0
            self.finished_ = False
            self.converged_ = False
            self.memories_ = {}
            self.experience_ = self._new_experience(experience)
        bound = self.config.max_iterations if max_iterations is None else int(max_iterations)
        self._pool = self._check_pool(pool)
        last = self.curve_[-1] if self.curve_ else None
        if resume and evaluate is not None and last is not None and last["kind"] == POLICY and (
            last.get("greedy_success") is None and self.batch
        ):  # resumed from a checkpoint written while its evaluation waited for the next fit
            self._pending = self._frozen()
        bar = tqdm(
            total=bound,
            initial=min(self.call_iteration_, bound),
            disable=not progress,
            desc="phases",
            unit="iter",
        )
        try:
            while self.call_iteration_ < bound and not self.finished_:
                self.call_iteration_ += 1
                # Each iteration reseeds the environment from the agent's own generator,
                # so a run resumed from a checkpoint continues exactly as it would have.
                self.iteration_seed_ = int(self.rng_.integers(2**31 - 1))
                self._iterate(env, callback, evaluate)
                if self.call_iteration_ >= bound or self.finished_:
                    with self._evaluating_beside(callback, evaluate):
                        pass  # the last policy phase's evaluation: no fit left to run beside it
                bar.update(1)
                shown = {"states": self.tree_.n_leaves, "depth": f"{self.tree_.average_depth():.2f}"}
                known = [r.get("greedy_success") for r in self.curve_ if r.get("greedy_success") is not None]
                if known:  # a fitted tree's on workers: the phase before's until the next fit
                    shown["greedy"] = f"{known[-1]:.0%}"
                bar.set_postfix(shown)
                if on_iteration is not None:
                    on_iteration(self)
        finally:
            bar.close()
            self._pool = self._pending = None
        self.memories_ = {}  # kept memory serves one learn() call (a changed env starts anew)
        self.experience_ = None  # so does a fitted tree's experience
        if self.config.prune:
            self.post_prune()
            callback.on_tree_change(self.clock_ns_, self.tree_.to_dict())
        self.call_iteration_ = None
        return self

    def post_prune(self) -> int:
        """Prune the tree (learner/pruning.py) so that no greedy action changes where the
        visit counts cover what the agent meets: both rules for the incremental tree, whose
        counts span the whole learn() call; only rule (2) for a batch strategy's tree, refitted
        every phase and so counted over one policy phase only. Returns the leaves removed."""
        return prune(self.tree_, self.q_table_, None if self.batch else self.visits_)

    def _check_pool(self, pool):
        """The pool to run episodes on: None for ``workers = 1``, else ``pool`` of that size."""
        workers = self.config.workers
        if pool is not None and len(pool) != workers:
            raise ValueError(f"the pool has {len(pool)} workers, the agent's config asks for {workers}")
        if workers > 1 and pool is None:
            raise ValueError(
                f"workers={workers} needs learn(env, pool=WorkerPool({workers}, env_factory)) "
                "(learner.pool): each worker builds its own env"
            )
        return pool if workers > 1 else None

    def check_env(self, env) -> None:
        """Refuse an env other than the kind the model was learned on: a ValueError naming
        both action sets (count and names) or both image shapes."""
        self._require_fitted()
        names = _action_names(env)
        if names != self.action_names_:
            raise ValueError(
                f"the model was learned on {len(self.action_names_)} actions {self.action_names_}, "
                f"this env has {len(names)}: {names}; use a model learned on this env"
            )
        space = env.observation_space
        if hasattr(space, "spaces"):
            space = space.spaces.get(self.config.observation_key)
        shape = tuple(getattr(space, "shape", None) or ())
        if shape and shape != self.image_shape_:
            raise ValueError(
                f"the model was learned on images of shape {self.image_shape_}, this env gives "
                f"{shape}; use a model learned on this env"
            )

    def begin_episode(self) -> None:
        """Forget the history: the next :meth:`act` starts an episode."""
        self._require_fitted()
        self.history.reset()

    def act(self, observation) -> int:
        """The greedy action for ``observation``, given this episode's history so far."""
        return self.decide(observation)[1]

    def decide(self, observation, choose=None) -> tuple[Traversal, int]:
        """Traverse the tree on ``observation`` (history included); return the traversal and the
        action taken, which the history records: the greedy one, or ``choose(traversal, greedy)``
        where given (another policy on the same leaves, e.g. experiments/audit_epuck.py's bound)."""
        self._require_fitted()
        percept = self.percept(observation)
        traversal = self.tree_.traverse(percept)
        action = self.q_table_.greedy(traversal.leaf)
        if choose is not None:
            action = int(choose(traversal, action))
        self.history.push(action, traversal.leaf, percept)
        return traversal, action

    def perception_cost(self) -> dict:
        """The FOA extractor's cost counters since the last reset (docs/algorithm.md, 'Measures')."""
        self._require_fitted()
        extractor = self.extractor_
        return {
            "extractions": extractor.n_extractions,
            "pixels_processed": extractor.pixels_processed,
            "seconds": extractor.seconds,
            "cache_hits": extractor.cache_hits,
            "words_read": extractor.words_read,
            "empty_fraction": extractor.empty_words / max(extractor.words_read, 1),
            "anchors": extractor.n_anchors,
        }

    def summary(self) -> dict:
        """States, depth, phases and convergence (docs/algorithm.md, 'Measures')."""
        self._require_fitted()
        return {
            "method": self.method,
            "n_states": self.tree_.n_leaves,
            "n_nodes": len(self.tree_.nodes),
            "avg_depth": self.tree_.average_depth(),
            "phases": sum(1 for record in self.curve_ if record["kind"] == TREE_UPDATE),
            "converged": bool(self.converged_),
            "unresolved_aliased_leaves": sorted(self.unresolved_),
        }

    # -- persistence ---------------------------------------------------------------
    def to_dict(self, memories: bool = True) -> dict:
        """The model as JSON-ready data; with ``memories`` the kept memory of a learn() call
        in progress too (a checkpoint needs it, a worker's copy does not)."""
        self._require_fitted()
        return {
            "format": MODEL_FORMAT,
            "version": MODEL_VERSION,
            "method": self.method,
            "config": self.config.to_dict(),
            "image_shape": list(self.image_shape_),
            "n_actions": self.q_table_.n_actions,
            "action_names": list(self.action_names_),
            "codebook": self.codebook_.to_dict(),
            "anchor_references": (
                None if self.anchor_references_ is None else self.anchor_references_.to_dict()
            ),
            "tree": self.tree_.to_dict(),
            "q_table": self.q_table_.to_dict(),
            "progress": {
                "rng_state": self.rng_.bit_generator.state,
                "call_iteration": self.call_iteration_,
                "visits": sorted(self.visits_.items()),
                "settle_rounds": self.settle_rounds_,
                "finished": self.finished_,
                "converged": self.converged_,
                "unresolved": sorted(self.unresolved_),
                "phase_index": self.phase_index_,
                "episode_index": self.episode_index_,
                "clock_ns": self.clock_ns_,
                "curve": self.curve_,
                "memories": [
                    [leaf, memory.to_dict()] for leaf, memory in sorted(self.memories_.items())
                ] if memories else [],
                "experience": (
                    self.experience_.to_dict()
                    if memories and getattr(self, "experience_", None) is not None else None
                ),
            },
        }

    def save(self, path) -> Path:
        """Write the whole model (codebook, tree, Q-table, learning state) as JSON, atomically."""
        path = Path(path)
        if path.is_dir():
            raise ValueError(f"{path} is a folder; give the model a file name, e.g. {path / 'model.json'}")
        path.parent.mkdir(parents=True, exist_ok=True)
        return write_atomically(path, json.dumps(self.to_dict()))

    @classmethod
    def load(cls, path) -> SaccadeTreeAgent:
        """Read a model written by :meth:`save`; a corrupt file raises ``ValueError`` naming it."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no model file at {path}; train one first or check the path")
        return read_json_file(path, "saccade-tree model", "re-train, or load an earlier checkpoint",
                              cls._checked_model)

    @classmethod
    def _checked_model(cls, data: dict) -> SaccadeTreeAgent:
        if data.get("format") != MODEL_FORMAT:
            raise ValueError(f"format is {data.get('format')!r}, not {MODEL_FORMAT!r}")
        version = data.get("version")
        if not isinstance(version, int) or not 1 <= version <= MODEL_VERSION:
            raise ValueError(
                f"it is model version {version!r}, this saccade-tree reads versions 1 to "
                f"{MODEL_VERSION}: load it with the release that wrote it"
            )
        return cls.from_dict(data)

    @classmethod
    def from_dict(cls, data: dict) -> SaccadeTreeAgent:
        method = data.get("method", "saccade-tree")
        agent_class = next((kind for kind in _with_subclasses(cls) if kind.method == method), None)
        if agent_class is None:
            raise ValueError(f"the model is a {method!r} model, not {cls.method!r}")
        agent = agent_class(AgentConfig.from_dict(data["config"]))
        agent.image_shape_ = tuple(data["image_shape"])
        agent.action_names_ = tuple(data["action_names"])
        agent.codebook_ = codebook_from_dict(data["codebook"])
        references = data.get("anchor_references")  # absent before registered anchors
        agent.anchor_references_ = None if references is None else AnchorReferences.from_dict(
            references
        )
        agent._build_perception()
        agent.tree_ = SaccadeTree.from_dict(data["tree"])
        agent.q_table_ = QTable.from_dict(data["q_table"])
        progress = data["progress"]
        agent.rng_ = np.random.default_rng()
        agent.rng_.bit_generator.state = progress["rng_state"]
        agent.call_iteration_ = progress["call_iteration"]
        agent.visits_ = Counter({int(k): int(v) for k, v in progress["visits"]})
        agent.settle_rounds_ = int(progress["settle_rounds"])
        agent.finished_ = bool(progress["finished"])
        agent.converged_ = bool(progress["converged"])
        agent.unresolved_ = set(progress["unresolved"])
        agent.phase_index_ = int(progress["phase_index"])
        agent.episode_index_ = int(progress["episode_index"])
        agent.clock_ns_ = int(progress["clock_ns"])
        agent.curve_ = list(progress["curve"])
        agent.memories_ = {
            int(leaf): LeafMemory.from_dict(agent.tree_.nodes[int(leaf)].candidates, items)
            for leaf, items in progress.get("memories", [])
        }
        experience = progress.get("experience")  # absent before fitted trees
        agent.experience_ = None if experience is None else Experience.from_dict(experience)
        return agent

    # -- set-up --------------------------------------------------------------------
    def _require_fitted(self) -> None:
        if not self.is_fitted:
            raise NotFittedError(
                f"this {type(self).__name__} has not learned yet: call learn(env) or load(path) first"
            )

    def _image(self, observation) -> np.ndarray:
        if isinstance(observation, dict):
            key = self.config.observation_key
            if key not in observation:
                raise ValueError(
                    f"observation has no {key!r} entry (keys: {sorted(observation)}); set observation_key"
                )
            return observation[key]
        return observation

    def _initialize(self, env, codebook: Codebook | None) -> None:
        names = _action_names(env)  # a ValueError for a non-discrete space, before any work
        config = self.config
        self.rng_ = np.random.default_rng(config.seed)
        images = self._gather_codebook_images(env)
        image = images[0]
        if codebook is None:
            codebook = make_codebook(config).fit(images)
        elif codebook.centers_ is None:
            raise ValueError("the codebook passed to learn() is not fitted")
        self.codebook_ = codebook
        self.anchor_references_ = (
            AnchorReferences.from_images(images)
            if config.anchor_kind == "registered" and config.saccade_frame != "image" else None
        )
        self.image_shape_ = tuple(image.shape)
        self.action_names_ = names
        self._build_perception()
        self.extractor_.check_image(image)
        self.tree_ = SaccadeTree()
        self.q_table_ = QTable(len(names))
        if config.root_on_previous_action:
            # Section III.B's history test, placed at the root before learning: every state
            # then knows the robot's last movement (docs/algorithm.md).
            values = {NULL: 1, **{action: 1 for action in range(len(names))}}
            leaves = self.tree_.split(self.tree_.root, HistoryTest(1, "action"), values)
        else:
            leaves = [self.tree_.root]
        for leaf in leaves:
            self.tree_.nodes[leaf].candidates = self.growth.draw_candidates(self, leaf)
        self.call_iteration_ = None
        self.experience_ = None
        self.unresolved_ = set()
        self.phase_index_ = 0
        self.episode_index_ = 0
        self.clock_ns_ = 0
        self.curve_ = []

    def _gather_codebook_images(self, env) -> list[np.ndarray]:
        """The random sample ``Q`` of section II.A: observations along random walks."""
        images = []
        observation, _ = env.reset(seed=int(self.rng_.integers(2**31 - 1)))
        while len(images) < self.config.codebook_images:
            images.append(self._image(observation))
            observation, _, terminated, truncated, _ = env.step(
                int(self.rng_.integers(env.action_space.n))
            )
            if terminated or truncated:
                observation, _ = env.reset()
        return images

    def _build_perception(self) -> None:
        config = self.config
        self.extractor_ = FoaExtractor(
            self.codebook_, config.radius, config.extractor, config.foa_margin, config.cache_size,
            self.anchor_references_,
        )
        height, width = self.image_shape_[:2]
        self.candidates_ = CandidateGenerator(
            width,
            height,
            config.radius,
            config.n_candidates,
            config.candidate_mode,
            config.history_depth,
            config.relative_step or None,
            config.saccade_frame,
            config.anchor_reach,
            sensors=tuple(SensorTest(i, tuple(config.sensor_bins_mm)) for i in config.sensor_indices),
            n_past=config.n_past_candidates,
            past_lags=config.past_lags,
        )
        self.history = History(self.history_length())
        self.fitted_points_, self.fitted_tests_, self.fitted_past_lags_ = [], (), 0
        if self.batch:
            self.fitted_points_ = grid_points(width, height, config.radius, *config.fitted_grid)
            self.fitted_past_lags_ = config.past_lags if config.n_past_candidates else 0
            self.fitted_tests_ = grid_tests(
                self.fitted_points_, self.fitted_past_lags_, config.history_depth,
                self.candidates_.sensors,
            )

    @property
    def batch(self) -> bool:
        """Whether the tree is refitted from the kept experience (a batch strategy of
        learner/growth.py): the grid is read at every decision, Q fixed in both phases."""
        return self.growth.batch

    def _new_experience(self, start: Experience | None = None) -> Experience | None:
        """An empty kept experience for a batch strategy (None for the incremental tree), or
        ``start``'s decisions in one of this config's capacity; a ValueError if ``start``
        cannot serve (the incremental tree keeps none, or its rows read other tests)."""
        if start is not None and not self.batch:
            raise ValueError(
                f"tree_fitting={self.config.tree_fitting!r} keeps no experience; start from "
                "none, or continue a teacher-student or fitted-q model"
            )
        if not self.batch:
            return None
        n_tests = len(self.fitted_tests_)
        if start is None:
            return Experience(n_tests, self.config.fitted_experience)
        if start.n_tests != n_tests:
            raise ValueError(
                f"the experience reads {start.n_tests} tests a decision, this model's grid "
                f"{n_tests}: give the experience its own run wrote"
            )
        return start.with_capacity(self.config.fitted_experience)

    def history_length(self) -> int:
        """Decisions a :class:`learner.history.History` must remember for this config's tests."""
        config = self.config
        return max(config.history_depth, config.past_lags if config.n_past_candidates else 0)

    def grid_row(self, percept: Percept) -> list[int]:
        """What each of a fitted tree's tests reads in ``percept`` (the grid's words in a batch)."""
        return grid_row(percept, self.fitted_points_, self.fitted_past_lags_, self.fitted_tests_)

    def percept(self, observation, history: History | None = None) -> Percept:
        image = self._image(observation)
        self.extractor_.check_image(image)  # uint8 H x W (x 3), else a ValueError naming it
        if image.shape != self.image_shape_:
            raise ValueError(
                f"observation image has shape {image.shape}, the model was learned on {self.image_shape_}"
            )
        readings = None
        if self.config.sensor_indices and isinstance(observation, dict):
            readings = np.asarray(observation[self.config.sensor_key], dtype=float).ravel()
        history = history if history is not None else self.history
        return Percept(image, self.extractor_, history, readings)

    # -- Table I -------------------------------------------------------------------
    def _iterate(self, env, callback: CallbackList, evaluate=None) -> None:
        """One pass of Table I's loop: a tree-update phase, the tree grown by the config's
        strategy (learner/growth.py), a policy phase. The strategy may end learning instead
        of the policy phase (the incremental tree once Q has settled), or ask for that phase
        to explore at its own rate. A batch strategy's fit runs beside the last policy
        phase's pending evaluation (:meth:`_evaluating_beside`)."""
        memories, stats = self._run_phase(env, TREE_UPDATE, callback, epsilon=self.config.update_epsilon)
        with self._evaluating_beside(callback, evaluate):
            step = self.growth.update(self, memories)
        self._end_phase(TREE_UPDATE, stats, callback, n_aliased=step.n_aliased,
                        n_splits=step.n_splits, memory_items=step.memory_items)
        if step.changed:
            callback.on_tree_change(self.clock_ns_, self.tree_.to_dict())
        if step.finished:
            self.finished_ = True
            return
        self._policy_phase(env, callback, evaluate, epsilon=step.policy_epsilon)

    def _policy_phase(self, env, callback: CallbackList, evaluate=None, epsilon=None) -> None:
        """Table I's policy phase (lines 15-20), then ``evaluate`` if given: now, or for a
        fitted tree on workers while the next fit runs (the model stays this phase's until
        then), its record completed and its :class:`PhaseEvent` sent then."""
        _, stats = self._run_phase(env, POLICY, callback, epsilon=epsilon)
        if evaluate is not None and self.batch and self._pool is not None:
            self._end_phase(POLICY, stats, callback, send=False)
            self._pending = self._frozen()
            return
        greedy = None if evaluate is None else float(evaluate(self))
        self._end_phase(POLICY, stats, callback, greedy_success=greedy)

    def _frozen(self) -> tuple:
        """``(a copy of the model as its last policy phase left it, before that phase's record;
        the clock then)``: what ``evaluate`` would have been given at the phase's end."""
        frozen = type(self).from_dict(self.to_dict(memories=False))
        frozen.curve_, frozen.phase_index_ = frozen.curve_[:-1], self.curve_[-1]["phase"]
        return frozen, self.clock_ns_

    @contextmanager
    def _evaluating_beside(self, callback: CallbackList, evaluate):
        """Run the pending policy phase's ``evaluate`` in a second thread (its rollouts on the
        workers) while the body runs in this one (a fit, which leaves the workers idle), then
        complete that phase's record and send its event."""
        if self._pending is None:
            yield
            return
        frozen, clock_ns = self._pending
        with ThreadPoolExecutor(max_workers=1) as beside:  # leaving it waits for the evaluation:
            evaluation = beside.submit(evaluate, frozen)  # the workers are free again,
            yield  # whatever the body did
        greedy = float(evaluation.result())
        record = next(r for r in reversed(self.curve_) if r["kind"] == POLICY)
        record["greedy_success"] = greedy
        self._pending = None
        callback.on_phase_end(_phase_event(record, clock_ns))

    def _run_phase(self, env, kind: str, callback: CallbackList, epsilon: float | None = None):
        """``max_episodes`` episodes; Q-learning in a policy phase, memories in a tree-update phase.

        With ``workers > 1`` the episodes run on the worker pool (learner/parallel.py);
        otherwise one after another on ``env``, as here."""
        epsilon = self.config.epsilon if epsilon is None else epsilon
        if self._pool is not None:
            return run_phase(self, self._pool, env, kind, callback, epsilon)
        memories: dict[int, LeafMemory] = {}
        episodes = []
        for _ in range(self.config.max_episodes):
            episode = self.episode_index_
            self.episode_index_ += 1
            observation, info = self._reset(env)
            record = self.run_episode(
                env, observation, info, kind, epsilon, self.rng_, memories, callback, episode
            )
            self.end_episode(record, callback)
            episodes.append(record)
        return memories, phase_stats(episodes, self.config.max_episodes)

    def run_episode(
        self, env, observation, info, kind, epsilon, rng, memories, callback, episode
    ) -> EpisodeRecord:
        """One episode from a reset's ``observation`` and ``info``, the tree fixed, kept by the
        strategy's episode log (learner/growth.py: Q-learning, eq. 2, in a policy phase and
        memory items, eq. 5, 8, added to ``memories`` in a tree-update phase; or the
        decisions for the kept experience); actions drawn with ``rng``; every step reported
        to ``callback`` if it wants ``episode`` in full."""
        config = self.config
        full = callback.wants_full_episode(episode)
        history = self.history
        log = self.growth.episode_log(self, kind, memories)  # what the strategy keeps of it
        percept, traversal = self.first_percept(observation, history)
        started_ns, episode_time = self.clock_ns_, float(info.get("time", 0.0))
        episode_return, step, reward, abs_deltas, visited = 0.0, 0, 0.0, [], set()
        while True:
            state = traversal.leaf
            action = self.q_table_.select(state, rng, config.selection, epsilon, config.temperature)
            log.decided(percept, state)
            reward, terminated, truncated, info, next_percept, next_traversal = self.advance(
                env, history, percept, state, action
            )
            self.visits_[state] += 1
            visited.add(state)
            next_state = state if terminated else next_traversal.leaf
            delta = log.stepped(state, action, reward, next_state, terminated)
            abs_deltas.append(abs(delta))
            episode_return += reward
            episode_time = self.advance_clock(info, episode_time)
            if full:
                callback.on_step(
                    self.step_event(kind, episode, step, percept.image, traversal, state, action,
                                    reward, delta, terminated, truncated, info)
                )
            step += 1
            if terminated or truncated:
                break
            percept, traversal = next_percept, next_traversal
        return EpisodeRecord(
            episode, kind, step, episode_return, bool(terminated and reward > 0), abs_deltas,
            visited, self.clock_ns_ - started_ns, log.ended(next_percept, terminated),
        )

    def first_percept(self, observation, history: History):
        """An episode's first percept and traversal (the history emptied first)."""
        history.reset()
        return self._traverse(self.percept(observation, history))

    def _traverse(self, percept: Percept) -> tuple:
        """``(percept, its traversal)`` of a learning episode. A batch strategy's learning reads
        its grid first, in one batch, and the traversal finds its FOAs among those words
        (the same words as read one at a time)."""
        if self.fitted_points_:
            percept.read_all(self.fitted_points_)
        return percept, self.tree_.traverse(percept, count=True)

    def advance(self, env, history: History, percept, state: int, action: int):
        """Take ``action`` in ``state`` (decided on ``percept``), record it in the history and
        perceive the result: ``(reward, terminated, truncated, info, next percept, next
        traversal)``, the last two None after a terminal step."""
        observation, reward, terminated, truncated, info = env.step(action)
        history.push(action, state, percept)
        if terminated:
            return float(reward), terminated, truncated, info, None, None
        return float(reward), terminated, truncated, info, *self._traverse(self.percept(observation, history))

    def q_update(self, state, action, reward, next_state, terminated) -> float:
        """Q-learning (eq. 2) with this config's rate and discount; returns ``Delta_t``."""
        config = self.config
        return self.q_table_.update(
            state, action, reward, next_state, terminated, config.learning_rate, config.discount
        )

    def advance_clock(self, info, episode_time: float) -> float:
        """Move the simulated clock by one step (the env's ``info["time"]``, else
        DEFAULT_STEP_SECONDS); returns the episode's time after the step."""
        now = float(info.get("time", episode_time + DEFAULT_STEP_SECONDS))
        self.clock_ns_ += max(1, int(round((now - episode_time) * 1e9)))
        return now

    def step_event(self, kind, episode, step, image, traversal, state, action, reward, delta,
                    terminated, truncated, info) -> StepEvent:
        return StepEvent(
            time_ns=self.clock_ns_,
            phase=self.phase_index_,
            phase_kind=kind,
            episode=episode,
            step=step,
            image=image,
            scanpath=traversal.scanpath,
            words=traversal.words,
            radius=self.config.radius,
            state=state,
            action=action,
            action_name=self.action_names_[action],
            reward=reward,
            td_error=delta,
            terminated=bool(terminated),
            truncated=bool(truncated),
            info=info,
        )

    def end_episode(self, record: EpisodeRecord, callback: CallbackList) -> None:
        if record.transitions is not None:  # fitted-q: the episode's decisions
            self.experience_.add(*record.transitions)
        callback.on_episode_end(
            EpisodeEvent(
                self.clock_ns_, self.phase_index_, record.kind, record.episode, record.steps,
                record.episode_return, record.success,
            )
        )

    def _reset(self, env):
        if self.iteration_seed_ is not None:
            seed, self.iteration_seed_ = self.iteration_seed_, None
            return env.reset(seed=seed)
        return env.reset()

    def _end_phase(
        self, kind, stats: PhaseStats, callback, n_aliased=0, n_splits=0, greedy_success=None,
        memory_items=None, send: bool = True,
    ) -> None:
        """The phase's record in ``curve_`` and, if ``send``, its :class:`PhaseEvent`."""
        record = {
            "phase": self.phase_index_,
            "kind": kind,
            "n_states": self.tree_.n_leaves,
            "avg_depth": self.tree_.average_depth(),
            "mean_return": stats.mean_return,
            "success_rate": stats.success_rate,
            "mean_abs_td": stats.mean_abs_delta if math.isfinite(stats.mean_abs_delta) else None,
            "steps": stats.steps,
            "n_aliased": n_aliased,
            "n_splits": n_splits,
            "greedy_success": greedy_success,
            "memory_items": memory_items,
        }
        self.curve_.append(record)
        if send:
            callback.on_phase_end(_phase_event(record, self.clock_ns_))
        self.phase_index_ += 1


def _phase_event(record: dict, clock_ns: int) -> PhaseEvent:
    """The :class:`PhaseEvent` of a phase's ``curve_`` record, at ``clock_ns``."""
    return PhaseEvent(
        clock_ns, record["phase"], record["kind"], record["n_states"], record["avg_depth"],
        record["mean_return"], record["success_rate"], record["n_aliased"], record["n_splits"],
        record["greedy_success"], record["memory_items"],
    )


def _with_subclasses(cls):
    """``cls`` and every class derived from it (a saved model names its class's ``method``)."""
    yield cls
    for subclass in cls.__subclasses__():
        yield from _with_subclasses(subclass)


def _action_names(env) -> tuple:
    """The env's action names (its ``ACTION_NAMES``), else ``action 0``, ``action 1``, ..."""
    space = env.action_space
    if not hasattr(space, "n"):
        raise ValueError(f"Saccade-Tree needs a discrete action space, got {space}")
    names = getattr(env.unwrapped, "ACTION_NAMES", None)
    return tuple(names) if names else tuple(f"action {a}" for a in range(int(space.n)))
