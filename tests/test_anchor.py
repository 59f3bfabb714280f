"""Anchored saccades (paper section V; learner/anchor.py): the FOA follows the content."""

import cv2
import numpy as np
import pytest

from learner import AgentConfig, Callback, SaccadeTreeAgent
from learner import tree as tree_module
from learner.anchor import find_anchor
from learner.candidates import CandidateGenerator
from learner.codebook import Codebook
from learner.foa import FoaExtractor, valid_centre_ranges
from learner.history import History
from learner.measures import perception_cost_per_decision
from learner.percept import Percept
from learner.tree import AnchoredSaccadeTest, SaccadeTest, SaccadeTree
from sim.gridworld import VisualGridworldEnv
from sim.scenes import load_scene

WIDTH, HEIGHT, RADIUS = 320, 240, 10
XS, YS = valid_centre_ranges(WIDTH, HEIGHT, RADIUS)
# (angle in degrees, scale, shift in pixels) of the view, as sim.scenes.transformed_views draws them
TRANSFORMS = [
    (0.0, 1.0, (30, -20)),
    (20.0, 1.0, (15, 10)),
    (0.0, 1.25, (-10, 10)),
    (0.0, 0.8, (10, -10)),
    (-15.0, 1.2, (-25, 15)),
]
OFFSETS = [(0, 0), (-50, 10), (-30, -35)]


def salient_image() -> np.ndarray:
    """Smooth grey noise with one salient disc, half blue half yellow, off the image centre."""
    rng = np.random.default_rng(0)
    noise = cv2.GaussianBlur(rng.normal(0, 1, (HEIGHT, WIDTH)).astype(np.float32), (0, 0), 6)
    image = np.repeat((110 + 40 * noise / noise.std())[..., None], 3, axis=2)
    ys, xs = np.mgrid[0:HEIGHT, 0:WIDTH]
    disc = (xs - 110) ** 2 + (ys - 90) ** 2 <= 10**2
    image[disc & (xs < 110)] = (20, 20, 160)
    image[disc & (xs >= 110)] = (255, 240, 60)
    return np.clip(image, 0, 255).astype(np.uint8)


def view(image, angle, scale, shift):
    """The image turned and scaled about its centre, then shifted (borders mirrored), and the
    2 x 3 matrix that takes its pixels there."""
    height, width = image.shape[:2]
    matrix = cv2.getRotationMatrix2D(((width - 1) / 2, (height - 1) / 2), angle, scale)
    matrix[:, 2] += shift
    warped = cv2.warpAffine(image, matrix, (width, height), borderMode=cv2.BORDER_REFLECT)
    return warped, matrix


def moved(matrix, point) -> np.ndarray:
    return matrix[:, :2] @ np.asarray(point, float) + matrix[:, 2]


def distance(a, b) -> float:
    return float(np.hypot(*(np.asarray(a, float) - np.asarray(b, float))))


@pytest.mark.parametrize("angle, scale, shift", TRANSFORMS)
def test_the_anchor_follows_a_natural_scene(angle, scale, shift):
    image = load_scene("chelsea", (WIDTH, HEIGHT))
    transformed, matrix = view(image, angle, scale, shift)
    before, after = find_anchor(image), find_anchor(transformed)
    assert distance((after.x, after.y), moved(matrix, (before.x, before.y))) <= 3.0


@pytest.mark.parametrize("angle, scale, shift", TRANSFORMS)
def test_the_anchored_foa_lands_on_the_same_content_where_an_image_locked_one_does_not(
    angle, scale, shift
):
    image = salient_image()
    transformed, matrix = view(image, angle, scale, shift)
    before, after = find_anchor(image, similarity=True), find_anchor(transformed, similarity=True)
    for dx, dy in OFFSETS:
        foa = before.place(dx, dy, XS, YS)  # where the content is in the original
        target = moved(matrix, foa)  # where that content went
        assert distance(after.place(dx, dy, XS, YS), target) <= 10.0, (dx, dy)
        # the image-locked FOA stays at the same pixels, off the content
        assert distance(foa, target) > 15.0, (dx, dy)
    if angle == 0 and scale == 1:  # a translation: the translated frame is enough
        plain_before, plain_after = find_anchor(image), find_anchor(transformed)
        for dx, dy in OFFSETS:
            target = moved(matrix, plain_before.place(dx, dy, XS, YS))
            assert distance(plain_after.place(dx, dy, XS, YS), target) <= 3.0


def test_a_featureless_image_anchors_at_its_centre():
    anchor = find_anchor(np.full((HEIGHT, WIDTH, 3), 90, np.uint8))
    assert (anchor.x, anchor.y) == pytest.approx(((WIDTH - 1) / 2, (HEIGHT - 1) / 2), abs=4)


def test_the_anchor_is_found_once_per_image_and_counted():
    image = salient_image()
    codebook = Codebook(5, seed=0).fit([image, load_scene("chelsea", (WIDTH, HEIGHT))])
    extractor = FoaExtractor(codebook, RADIUS, cache_size=0)
    percept = Percept(image, extractor, History(0))
    tests = [AnchoredSaccadeTest(dx, dy) for dx, dy in OFFSETS]
    words = [test.read(percept) for test in tests]
    assert extractor.n_anchors == 1 and extractor.n_extractions == len(OFFSETS)
    anchor = find_anchor(image)
    foa_pixels = sum(
        (min(WIDTH, x + RADIUS + 9) - max(0, x - RADIUS - 8))
        * (min(HEIGHT, y + RADIUS + 9) - max(0, y - RADIUS - 8))
        for x, y in (anchor.place(dx, dy, XS, YS) for dx, dy in OFFSETS)
    )
    assert anchor.pixels == (WIDTH // 4) * (HEIGHT // 4)  # every 4th pixel of each 4th row
    assert extractor.pixels_processed == foa_pixels + anchor.pixels
    assert extractor.seconds > 0
    assert words == [extractor.word(image, *anchor.place(dx, dy, XS, YS)) for dx, dy in OFFSETS]
    tree = SaccadeTree()
    leaves = tree.split(tree.root, tests[1], {w: 1 for w in range(6)})
    tree.split(leaves[words[1]], tests[2], {w: 1 for w in range(6)})
    traversal = tree.traverse(percept)
    assert traversal.scanpath == tuple(anchor.place(dx, dy, XS, YS) for dx, dy in OFFSETS[1:])


def test_anchored_tests_round_trip_and_differ_by_frame():
    for test in (AnchoredSaccadeTest(-12, 30), AnchoredSaccadeTest(5, 0, similarity=True)):
        assert tree_module.test_from_dict(test.to_dict()) == test
    assert AnchoredSaccadeTest(1, 2) != AnchoredSaccadeTest(1, 2, similarity=True)
    assert AnchoredSaccadeTest(1, 2) != SaccadeTest(1, 2)


@pytest.mark.parametrize(
    "settings",
    [{"saccade_frame": "retina"}, {"anchor_reach": 0}, {"anchor_reach": -0.5}, {"anchor_reach": 3}],
)
def test_config_rejects_bad_anchor_settings(settings):
    with pytest.raises(ValueError, match=next(iter(settings))):
        AgentConfig(**settings)


@pytest.mark.parametrize("mode", ["random", "relative"])
def test_candidates_are_offsets_from_the_anchor_within_reach(mode):
    generator = CandidateGenerator(
        WIDTH, HEIGHT, RADIUS, 8, mode, frame="anchored-similarity", reach=0.25
    )
    tests = generator.draw((), np.random.default_rng(0))
    assert len(tests) == 8 and all(
        isinstance(t, AnchoredSaccadeTest) and t.similarity for t in tests
    )
    assert all(abs(t.dx) <= WIDTH / 8 and abs(t.dy) <= HEIGHT / 8 for t in tests)
    if mode == "relative":  # the root's candidates surround the anchor itself
        assert all(np.hypot(t.dx, t.dy) == pytest.approx(2 * RADIUS, abs=1) for t in tests)
    deeper = generator.draw(tests[:1], np.random.default_rng(1))
    assert tests[0] not in deeper


class StepScanpaths(Callback):
    def __init__(self):
        self.steps = []

    def on_step(self, event):
        self.steps.append((event.image, event.scanpath))


@pytest.fixture(scope="module")
def anchored():
    from tests.conftest import textured_image

    env = VisualGridworldEnv(images=np.stack([textured_image(s) for s in range(16)]))
    steps = StepScanpaths()
    agent = SaccadeTreeAgent(seed=3, max_episodes=30, max_iterations=6, saccade_frame="anchored")
    return env, agent.learn(env, callbacks=[steps]), steps


def test_an_anchored_agent_learns_saves_and_loads(anchored, tmp_path):
    env, agent, _ = anchored
    saccades = [n.test for n in agent.tree_.nodes.values() if n.test is not None]
    assert saccades and all(isinstance(t, AnchoredSaccadeTest) for t in saccades)
    loaded = SaccadeTreeAgent.load(agent.save(tmp_path / "model.json"))
    assert loaded.config.saccade_frame == "anchored"
    assert loaded.tree_.to_dict() == agent.tree_.to_dict()
    for cell in env.free_cells():
        image = env.cell_image(cell)
        agent.begin_episode()
        loaded.begin_episode()
        mine, theirs = agent.decide(image), loaded.decide(image)
        assert mine[1] == theirs[1] and mine[0].scanpath == theirs[0].scanpath


def test_scanpaths_and_step_events_hold_the_real_foa_pixels(anchored):
    env, agent, steps = anchored
    xs, ys = valid_centre_ranges(*env.image_shape[1::-1], agent.config.radius)
    root = agent.tree_.nodes[agent.tree_.root].test
    looked = [(image, scanpath) for image, scanpath in steps.steps if scanpath]
    assert looked and isinstance(root, AnchoredSaccadeTest)
    for image, scanpath in looked[-100:]:
        assert all(xs.start <= x < xs.stop and ys.start <= y < ys.stop for x, y in scanpath)
        # what the recorder draws: the first FOA is the root's, placed from that image's anchor
        assert scanpath[0] == find_anchor(image).place(root.dx, root.dy, xs, ys)
    for cell in env.free_cells():
        image = env.cell_image(cell)
        agent.begin_episode()
        traversal, _ = agent.decide(image)
        anchor = find_anchor(image)
        internal = [agent.tree_.nodes[n].test for n in traversal.nodes[:-1]]
        assert traversal.scanpath == tuple(anchor.place(t.dx, t.dy, xs, ys) for t in internal)


def test_the_perception_cost_per_decision_counts_one_anchor(anchored):
    env, agent, _ = anchored
    images = [env.cell_image(cell) for cell in env.free_cells()]
    cost = perception_cost_per_decision(agent, images)
    assert cost["anchors"] == 1.0
    assert cost["pixels"] > find_anchor(images[0]).pixels
    assert agent.extractor_.n_anchors == agent.perception_cost()["anchors"]


def test_image_locked_agents_never_look_for_an_anchor(textured_images):
    env = VisualGridworldEnv(images=textured_images)
    agent = SaccadeTreeAgent(seed=3, max_episodes=20, max_iterations=3, anchor_reach=0.9).learn(env)
    default = SaccadeTreeAgent(seed=3, max_episodes=20, max_iterations=3).learn(env)
    assert agent.tree_.to_dict() == default.tree_.to_dict()  # the reach is ignored
    assert agent.perception_cost()["anchors"] == 0
    assert all(
        isinstance(n.test, SaccadeTest) for n in agent.tree_.nodes.values() if n.test is not None
    )
