"""The Saccade-Tree agent's configuration: data, with the paper's defaults."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from learner.anchor import ANCHOR_KINDS, SACCADE_FRAMES
from learner.candidates import CANDIDATE_MODES
from learner.foa import EXTRACTORS
from learner.qtable import SELECTIONS
from learner.refinement import SPLIT_CRITERIA

TREE_FITTINGS = ("incremental", "fitted-q", "teacher-student")
#: How a teacher-student run weighs a decision in the student's extraction (learner/teacher.py).
STUDENT_WEIGHTINGS = ("uniform", "q-gap")
#: The tests of a teacher-student run's acting tree: a child per word, or one word against the rest.
STUDENT_SPLITS = ("multiway", "binary")


@dataclass(frozen=True)
class AgentConfig:
    """Every setting of :class:`learner.agent.SaccadeTreeAgent`.

    Defaults follow the paper's gridworld (Fig. 1: ``q = 8``, ``r = 10``) where
    it gives them; the rest are ours and documented in ``docs/algorithm.md``.
    """

    radius: int = 10
    """FOA radius ``r`` in pixels (section II.A)."""
    n_candidates: int = 8
    """``q``, candidate saccades per leaf (section II.D)."""
    n_codewords: int = 5
    """``|T|``, k-means clusters of SIFT descriptors (section II.A); EMPTY is one more value."""
    extractor: str = "f2"
    """What gives a FOA its word: the keypoint nearest the centre (``f1``) or the strongest one
    (``f2``) of eq. 1, or the FOA disc's ``colour`` (:mod:`learner.colour`, never EMPTY), or its
    colour joined with a histogram of its gradient orientations (``colour-gradient``)."""
    candidate_mode: str = "random"
    """``random`` FOAs, or ``relative`` to the end of the saccade that led to the leaf (section II.D)."""
    relative_step: int = 0
    """Distance in pixels of relative candidates from the last FOA; 0 means ``2 r``."""
    saccade_frame: str = "image"
    """Where saccades look: at fixed pixels of the image (``image``, the paper's section II.D),
    or at an offset from the image's most salient point (``anchored``), the offset also turned
    and scaled with that point's orientation and scale (``anchored-similarity``): the
    coordinate frame "relative to a stable property" that section V proposes against the
    image-locked frame's weak generalisation (docs/algorithm.md, 'Anchored saccades')."""
    anchor_kind: str = "maximum"
    """What the anchored frames anchor to: the image's saliency maximum (``maximum``), or the
    anchor of the reference scene its keypoints register to (``registered``, references taken
    from the codebook's images; :func:`learner.anchor.registered_anchor`); ignored for ``image``."""
    anchor_reach: float = 0.5
    """Anchored candidates lie within this fraction of half the image's width (x) and height
    (y) of the anchor (docs/algorithm.md, 'Anchored saccades'); ignored for ``image``."""
    history_depth: int = 0
    """``n`` of eq. 7: lags of previous actions and states offered as candidates (section III.B)."""
    n_past_candidates: int = 0
    """Candidate FOAs of past percepts per leaf: tests of the word a FOA showed ``1..past_lags``
    decisions ago (:class:`learner.tree.PastSaccadeTest`, U-Tree's memory of observations;
    docs/algorithm.md, 'Memory of what was seen'). 0 (the paper): none."""
    past_lags: int = 1
    """How far back past-percept candidates look, in decisions."""
    learning_rate: float = 0.5
    """``alpha`` of eq. 2."""
    discount: float = 0.9
    """``gamma`` of eq. 2 and 3."""
    selection: str = "epsilon-greedy"
    """Action selection in both phases: ``epsilon-greedy`` or ``softmax``."""
    epsilon: float = 0.2
    """Exploration rate of epsilon-greedy selection."""
    update_epsilon: float | None = None
    """Exploration rate of the tree-update phases (Q fixed), if not ``epsilon`` (None, the
    paper's: memory is gathered with the policy phase's selection). Q is not learned there,
    so exploring more costs no learning; it gives the actions the greedy policy rarely takes
    the memory items whose TD errors show where another action would pay (docs/algorithm.md,
    'Learning')."""
    temperature: float = 0.1
    """Temperature of softmax selection."""
    max_episodes: int = 100
    """``maxEpisodes`` of Table I: episodes per phase."""
    max_iterations: int = 30
    """``max iterations`` of Table I: tree-update phases at most in one ``learn`` call."""
    mem_threshold: int = 10
    """``memThreshold`` of Table I: a leaf needs more items than this to be refined."""
    kept_items: int = 0
    """Memory items a leaf keeps across tree-update phases, the newest, until it is split or
    draws new candidates (U-Tree's instances; docs/algorithm.md, 'Kept memory'): Table II
    and eq. 6 then judge a leaf on all it gathered, each item's TD error recomputed with
    the current Q from its stored transition; an aliased leaf that no candidate splits keeps
    its candidates until its memory is full. 0 (the paper's): a phase's memories are
    cleared after its refinement, and such a leaf draws new candidates at once."""
    aliasing_threshold: float = 0.001
    """``aliasingThreshold`` of Table II, on the variance of Delta per action."""
    min_gain: float = 1e-6
    """Smallest variance reduction (eq. 6) that justifies a split."""
    min_child_items: int = 1
    """Memory items a value needs to get a child of its own in a split; rarer values go with
    the commonest one (learner/refinement.py). 1 (the paper): every observed value."""
    max_p_value: float = 1.0
    """A split must pass the F-test of its variance reduction at this level (learner/refinement.py,
    as U-Tree's splits pass a statistical test). 1 (the paper): no test."""
    binary_splits: bool = False
    """A split separates one value of its test from all the others (two children, as a binary
    decision tree's test on one-hot words) instead of giving every value read its child (the
    paper's). Not in the paper (docs/algorithm.md, 'Binary splits'); state-history tests keep
    a child per subtree."""
    split_criterion: str = "variance"
    """What a split must explain: one action's TD errors (``variance``, eq. 6, the paper's) or
    a difference between the children's best actions (McCallum's utile distinctions;
    learner/refinement.py, docs/algorithm.md 'Utile splits'), its t-tests at ``max_p_value``:
    by the items' one-step TD targets (``utile``) or by the discounted returns that followed
    them in their episodes (``utile-return``)."""
    tree_fitting: str = "incremental"
    """How the tree grows: a split at a time where a phase's TD errors show aliasing
    (``incremental``, Table I), or regrown whole after each tree-update phase from the run's
    kept experience: by fitted Q iteration with one regression tree (``fitted-q``,
    learner/fitted.py, docs/algorithm.md 'Fitted trees'), or extracted from the values of an
    extra-trees ensemble fitted the same way (``teacher-student``, learner/teacher.py,
    docs/algorithm.md 'Teacher and student'); for both, Q is not learned online and policy
    phases only gather (learner/growth.py has one strategy a value)."""
    fitted_grid: tuple = (8, 6)
    """``fitted-q``: the FOA centres the kept experience reads, columns x rows over the image;
    with ``n_past_candidates`` the same FOAs of the ``past_lags`` previous percepts too, and
    the previous ``history_depth`` actions."""
    fitted_leaves: int = 300
    """``fitted-q``: leaves a fitted tree grows to at most."""
    fitted_min_items: int = 10
    """``fitted-q``: a test value read by fewer of a leaf's decisions joins the commonest value's child."""
    fitted_iterations: int = 10
    """``fitted-q``: rounds of targets and regrown trees per fit (warm-started from the last fit)."""
    fitted_lambda: float = 0.0
    """``fitted-q``: the lambda of the targets' lambda-returns (Q(lambda)); 0: one-step targets."""
    teacher_trees: int = 30
    """``teacher-student``: trees of the teacher's extra-trees ensemble."""
    teacher_rounds: int = 3
    """``teacher-student``: rounds of fitted Q iteration per fit, the first bootstrapping on
    the acting tree's values."""
    teacher_min_leaf: int = 5
    """``teacher-student``: decisions an extra-tree's leaf holds at least."""
    teacher_max_features: float = 0.3
    """``teacher-student``: share of the tests an extra-tree's split draws from."""
    teacher_jobs: int = 2
    """``teacher-student``: threads that fit the teacher's trees (the same teacher for any
    number)."""
    student_weighting: str = "uniform"
    """``teacher-student``: each decision's weight in the student's extraction: ``uniform``, or
    its Q gap ``max_a Q - min_a Q`` (``q-gap``, VIPER's)."""
    student_splits: str = "multiway"
    """``teacher-student``: the acting tree's tests: a child per word read (``multiway``, the
    paper's split), or "FOA ``i`` shows word ``w``" against the rest (``binary``, a binary
    decision tree on one-hot words; ``fitted_leaves`` bounds its leaves too)."""
    fitted_experience: int = 100_000
    """``fitted-q``: decisions kept, the newest (395 bytes each for the 97 tests of the
    e-puck's grid and memory: 40 MB at 100 000)."""
    root_on_previous_action: bool = False
    """Start the tree with the history test "action one step ago" (section III.B) at the
    root, one child per action and NULL, instead of a single leaf (the paper)."""
    split_by_significance: bool = False
    """Split on the candidate whose F-test is most significant (as U-Tree picks its splits)
    instead of the one with the largest variance reduction (eq. 6, the paper)."""
    settle_tolerance: float = 0.02
    """Q has settled when, in a tree-update phase, every (leaf, action) tried has a mean
    |Delta| below this (no aliasing is not yet a learned policy: docs/algorithm.md, 'Learning')."""
    settle_epsilon: float = 0.5
    """Exploration rate of those settling policy phases (epsilon-greedy selection): Q-learning is
    off-policy, so exploring widely there gives every action of every state its value."""
    max_settle_phases: int = 10
    """Bound on the extra policy phases run to let Q settle once no leaf is aliased."""
    codebook_images: int = 40
    """Images gathered by random exploration to fit the codebook (the sample ``Q``)."""
    codebook_max_descriptors: int = 20000
    """SIFT descriptors kept for k-means."""
    foa_margin: int = 8
    """Pixels cropped around a FOA so SIFT can find keypoints near its rim."""
    cache_size: int = 200_000
    """Words cached per (image content, FOA); 0 disables. The cache never changes a result."""
    prune: bool = True
    """Post-prune after learning (end of Table I)."""
    observation_key: str = "image"
    """Key of the image in dict observations (the e-puck's); ignored for image observations."""
    sensor_indices: tuple = ()
    """Entries of the observation's sensor vector (``sensor_key``) the tree may test beside
    its saccades, each binned at ``sensor_bins_mm`` (docs/algorithm.md, 'Sensor tests'); empty
    (the paper's): none. The e-puck's IR vector is ps0..ps7 then top0..top7."""
    sensor_key: str = "ir"
    """Key of the sensor vector in dict observations, read only when ``sensor_indices`` is set."""
    sensor_bins_mm: tuple = (50, 70)
    """Bin edges of a sensor test, millimetres, ascending: a reading is 0 below the first."""
    seed: int = 0
    """Seeds everything: codebook sample, candidates, exploration, environment resets."""
    workers: int = 1
    """Processes that run the episodes (learner/parallel.py): 1 (the paper's) runs them in
    this process one after another; N > 1 runs tree-update episodes and greedy rollouts on
    N worker processes, each with its own env, and N envs side by side in policy phases.
    A seed and a worker count always learn the same model; another count learns another
    (docs/algorithm.md, 'Parallel phases')."""

    def __post_init__(self):
        positive_ints = (
            "radius",
            "n_codewords",
            "past_lags",
            "max_episodes",
            "max_iterations",
            "codebook_images",
            "workers",
            "fitted_leaves",
            "fitted_min_items",
            "fitted_iterations",
            "fitted_experience",
            "teacher_trees",
            "teacher_rounds",
            "teacher_min_leaf",
            "teacher_jobs",
        )
        for name in positive_ints:
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 1:
                raise ValueError(f"{name} must be a whole number >= 1, got {value!r}")
        for name in (
            "n_candidates",
            "history_depth",
            "n_past_candidates",
            "mem_threshold",
            "kept_items",
            "min_child_items",
            "relative_step",
            "max_settle_phases",
            "seed",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 0:
                raise ValueError(f"{name} must be a whole number >= 0, got {value!r}")
        if any(isinstance(i, bool) or int(i) != i or i < 0 for i in self.sensor_indices):
            raise ValueError(f"sensor_indices must be whole numbers >= 0, got {self.sensor_indices!r}")
        bins = list(self.sensor_bins_mm)
        if not bins or bins != sorted(set(bins)) or bins[0] < 0:
            raise ValueError(f"sensor_bins_mm must be ascending numbers >= 0, got {self.sensor_bins_mm!r}")
        if self.n_candidates + 2 * self.history_depth + self.n_past_candidates < 1:
            raise ValueError(
                "a leaf needs candidates: set n_candidates, history_depth or n_past_candidates >= 1"
            )
        if self.n_past_candidates and self.saccade_frame != "image":
            raise ValueError(
                f"past-percept candidates are image-locked FOAs; use saccade_frame='image' "
                f"with n_past_candidates, got {self.saccade_frame!r}"
            )
        if self.extractor not in EXTRACTORS:
            raise ValueError(f"extractor must be one of {EXTRACTORS}, got {self.extractor!r}")
        if self.candidate_mode not in CANDIDATE_MODES:
            raise ValueError(
                f"candidate_mode must be one of {CANDIDATE_MODES}, got {self.candidate_mode!r}"
            )
        if self.saccade_frame not in SACCADE_FRAMES:
            raise ValueError(
                f"saccade_frame must be one of {SACCADE_FRAMES}, got {self.saccade_frame!r}"
            )
        if self.anchor_kind not in ANCHOR_KINDS:
            raise ValueError(f"anchor_kind must be one of {ANCHOR_KINDS}, got {self.anchor_kind!r}")
        if not 0 < self.anchor_reach <= 2:
            raise ValueError(
                f"anchor_reach must be a fraction of half the image size in (0, 2], "
                f"got {self.anchor_reach!r}"
            )
        if self.split_criterion not in SPLIT_CRITERIA:
            raise ValueError(
                f"split_criterion must be one of {SPLIT_CRITERIA}, got {self.split_criterion!r}"
            )
        if self.tree_fitting not in TREE_FITTINGS:
            raise ValueError(f"tree_fitting must be one of {TREE_FITTINGS}, got {self.tree_fitting!r}")
        if self.tree_fitting != "incremental" and (
            self.saccade_frame != "image" or self.binary_splits or self.root_on_previous_action
        ):
            raise ValueError(
                f"tree_fitting={self.tree_fitting!r} grows multiway splits on image-locked FOAs from a single "
                "root: use it with saccade_frame='image', binary_splits=False, "
                "root_on_previous_action=False, or set tree_fitting='incremental' "
                "(--tree-fitting incremental)"
            )
        if not 0 < self.teacher_max_features <= 1:
            raise ValueError(
                f"teacher_max_features must be a share in (0, 1], got {self.teacher_max_features!r}"
            )
        if self.student_splits not in STUDENT_SPLITS:
            raise ValueError(
                f"student_splits must be one of {STUDENT_SPLITS}, got {self.student_splits!r}"
            )
        if self.student_weighting not in STUDENT_WEIGHTINGS:
            raise ValueError(
                f"student_weighting must be one of {STUDENT_WEIGHTINGS}, got {self.student_weighting!r}"
            )
        if not 0 <= self.fitted_lambda <= 1:
            raise ValueError(f"fitted_lambda must be in [0, 1], got {self.fitted_lambda!r}")
        grid = tuple(self.fitted_grid)
        if len(grid) != 2 or any(isinstance(n, bool) or int(n) != n or n < 1 for n in grid):
            raise ValueError(f"fitted_grid must be (columns, rows), each >= 1, got {self.fitted_grid!r}")
        if self.selection not in SELECTIONS:
            raise ValueError(f"selection must be one of {SELECTIONS}, got {self.selection!r}")
        if not 0 < self.learning_rate <= 1:
            raise ValueError(f"learning_rate must be in (0, 1], got {self.learning_rate!r}")
        if not 0 <= self.discount <= 1:
            raise ValueError(f"discount must be in [0, 1], got {self.discount!r}")
        if self.update_epsilon is not None and not 0 <= self.update_epsilon <= 1:
            raise ValueError(f"update_epsilon must be in [0, 1] or None, got {self.update_epsilon!r}")
        for name in ("epsilon", "settle_epsilon"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)!r}")
        if not 0 < self.max_p_value <= 1:
            raise ValueError(f"max_p_value must be in (0, 1], got {self.max_p_value!r}")
        if self.temperature <= 0:
            raise ValueError(f"temperature must be positive, got {self.temperature!r}")
        for name in ("aliasing_threshold", "min_gain", "settle_tolerance"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> AgentConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(
                f"unknown agent settings {unknown}; valid settings are {sorted(known)}"
            )
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})
