"""The tree's pictures: tree.png reads at any size (a 1000-leaf tree folds into a picture
Pillow opens, at most 4000 px long), a small tree is drawn whole, every test kind gets a
label, tree.html holds every node and renders in a headless browser, and
``saccade-draw-tree`` redraws both from a saved model. What a picture shows of what the
tree looks at: a test's frame is the first camera image that reached it (a past saccade's,
the image it read), a colour word's swatch is its centre's colour, a leaf shows its greedy
action's arrow and its share of the visits, on tree.png and in tree.html alike."""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass

import cv2
import gymnasium
import numpy as np
import pytest
from matplotlib.colors import to_rgba
from matplotlib.offsetbox import AnnotationBbox
from PIL import Image

from experiments import draw_tree as draw_tree_command
from experiments import train_gridworld
from experiments.plots import MAX_BOXES, MAX_PIXELS, draw_tree, picture_opened, tree_figure
from experiments.tree_page import MAX_THUMBNAILS, page_data, write_tree_page
from experiments.tree_view import NO_COLOUR, Frame, TreeView, edge_label, node_label, word_colours
from learner import SaccadeTreeAgent
from learner.history import NULL
from learner.qtable import QTable
from learner.tree import (
    AnchoredSaccadeTest,
    HistoryTest,
    PastSaccadeTest,
    PresenceTest,
    SaccadeTest,
    SaccadeTree,
    SensorTest,
)

ACTIONS = ("forward", "left", "right")
N_CODEWORDS = 8


def grown_tree(n_leaves: int, seed: int = 0, n_actions: int = len(ACTIONS)) -> tuple[SaccadeTree, QTable]:
    """A tree of ``n_leaves`` leaves split directly (not learned): a saccade at the root
    over every word, then random leaves split on tests of every kind, with visit counts
    that shrink down the tree as learned ones do; a Q-table with a greedy action a leaf."""
    rng = np.random.default_rng(seed)
    tree = SaccadeTree()
    tests = [
        lambda: SaccadeTest(int(rng.integers(20, 300)), int(rng.integers(20, 220))),
        lambda: AnchoredSaccadeTest(int(rng.integers(-40, 40)), int(rng.integers(-40, 40))),
        lambda: HistoryTest(1, "action"),
        lambda: PastSaccadeTest(int(rng.integers(20, 300)), int(rng.integers(20, 220)), 1),
        lambda: SensorTest(int(rng.integers(8)), (20, 40, 80)),
        lambda: PresenceTest(int(rng.integers(N_CODEWORDS))),
    ]
    counts = {v: int(rng.integers(500, 5000)) for v in range(N_CODEWORDS + 1)}
    arriving = dict(zip(tree.split(0, SaccadeTest(160, 120), counts), counts.values(), strict=True))
    while tree.n_leaves < n_leaves:
        leaf = tree.leaves()[int(rng.integers(tree.n_leaves))]
        n_values = min(int(rng.integers(2, 5)), n_leaves - tree.n_leaves + 1)  # ends at n_leaves
        total = arriving.pop(leaf)
        counts = {v: max(1, int(total * rng.random() / n_values)) for v in range(n_values)}
        test = tests[int(rng.integers(len(tests)))]()
        arriving.update(zip(tree.split(leaf, test, counts), counts.values(), strict=True))
    q_table = QTable(n_actions)
    for leaf in tree.leaves():
        q_table.row(leaf)[int(rng.integers(n_actions))] = 1.0
    return tree, q_table


def view_of(tree, q_table) -> TreeView:
    return TreeView(tree, q_table.greedy, N_CODEWORDS, ACTIONS)


@pytest.fixture(scope="module")
def big():
    tree, q_table = grown_tree(1000)
    assert tree.n_leaves == 1000
    return tree, q_table, view_of(tree, q_table)


def test_a_1000_leaf_tree_gives_a_picture_within_the_bound_with_the_root_test(big, tmp_path):
    tree, q_table, view = big
    path = draw_tree(None, tmp_path / "tree.png", view=view)
    with Image.open(path) as image:  # Pillow opens it: no DecompressionBombError
        image.load()
        assert max(image.size) <= MAX_PIXELS
    figure = tree_figure(view, picture_opened(view))
    texts = [text.get_text() for axes in figure.axes for text in axes.texts]
    assert node_label(tree.nodes[tree.root].test) == "FOA\n(160,120)"
    assert "FOA\n(160,120)" in texts  # the root's test
    assert "folded" in figure.axes[0].get_title()


def test_folded_boxes_account_for_every_leaf_once_within_the_budget(big):
    tree, _, view = big
    for max_boxes, max_depth in ((MAX_BOXES, None), (12, None), (40, 2), (1, None)):
        opened = view.expanded(max_boxes, max_depth)
        shown = view.shown(opened)
        bottom = [node for node in shown if node not in opened]
        assert len(bottom) <= max(max_boxes, 1)
        assert sum(view.nodes[node].n_leaves for node in bottom) == tree.n_leaves
        assert all(view.nodes[node].parent in opened for node in shown if node != tree.root)
        if max_depth is not None:
            assert all(view.nodes[node].depth < max_depth for node in opened)
    # Folding is no wider than the budget needs: no folded subtree could still open in it.
    opened = view.expanded(MAX_BOXES)
    shown = view.shown(opened)
    boxes = sum(1 for node in shown if node not in opened)
    folded = [view.nodes[n] for n in shown if n not in opened and not view.nodes[n].is_leaf]
    assert folded and all(boxes + len(node.children) - 1 > MAX_BOXES for node in folded)


def test_a_folded_box_shows_leaves_visits_and_the_best_action():
    tree = SaccadeTree()
    left, right = tree.split(0, SaccadeTest(5, 5), {0: 30, N_CODEWORDS: 10})
    a, b = tree.split(left, HistoryTest(1, "action"), {0: 20, 1: 10})
    q_table = QTable(len(ACTIONS))
    q_table.row(a)[2] = q_table.row(b)[1] = q_table.row(right)[1] = 1.0
    view = view_of(tree, q_table)
    node = view.nodes[left]
    assert (node.n_leaves, node.visits, node.action, round(node.share, 2)) == (2, 30, "right", 0.67)
    assert view.nodes[tree.root].visits == 40 and view.nodes[tree.root].n_leaves == 3
    assert view.nodes[right].edge == "EMPTY"
    folded = tree_figure(view, {tree.root})  # the history test folded
    texts = [text.get_text() for text in folded.axes[0].texts]
    assert any(t.startswith("a[t-1]\n2 leaves\n30 visits\nbest → 67%") for t in texts)


def test_a_small_tree_is_drawn_whole_as_the_paper_figure(tmp_path):
    tree, q_table = grown_tree(20, seed=1)
    view = view_of(tree, q_table)
    internal = {n for n, node in tree.nodes.items() if not node.is_leaf}
    assert picture_opened(view) == internal
    figure = tree_figure(view, picture_opened(view))
    assert "folded" not in figure.axes[0].get_title()
    leaf_ids = {text.get_text() for text in figure.axes[0].texts}
    assert {str(leaf) for leaf in tree.leaves()} <= leaf_ids


def test_every_test_kind_has_its_label_and_edges():
    assert node_label(SaccadeTest(3, 4)) == "FOA\n(3,4)"
    assert node_label(AnchoredSaccadeTest(-2, 5, True)) == "FOA\nanchor+sR(-2,5)"
    assert node_label(HistoryTest(1, "action")) == "a[t-1]"
    assert node_label(HistoryTest(2, "state")) == "s[t-2]"
    assert node_label(SensorTest(3, (20, 40))) == "sensor 3\n20/40 mm"
    assert node_label(PresenceTest(7)) == "word 7\nanywhere?"
    assert node_label(PastSaccadeTest(10, 20, 2)) == "FOA (10,20)\nat t-2"
    assert edge_label(SaccadeTest(3, 4), N_CODEWORDS, N_CODEWORDS, ACTIONS) == "EMPTY"
    assert edge_label(SaccadeTest(3, 4), 2, N_CODEWORDS, ACTIONS) == "2"
    assert edge_label(PastSaccadeTest(3, 4, 1), NULL, N_CODEWORDS, ACTIONS) == "NULL"
    assert edge_label(PastSaccadeTest(3, 4, 1), 2, N_CODEWORDS, ACTIONS) == "◷2"  # a past image's word
    assert edge_label(HistoryTest(1, "action"), 1, N_CODEWORDS, ACTIONS) == "←"  # the action "left"
    assert edge_label(HistoryTest(1, "state"), 12, N_CODEWORDS, ACTIONS) == "in 12"
    assert edge_label(PresenceTest(7), 0, N_CODEWORDS, ACTIONS) == "no"
    sensor = SensorTest(0, (20, 40))
    assert [edge_label(sensor, v, N_CODEWORDS, ACTIONS) for v in range(3)] == ["<20", "20-40", ">=40"]


@dataclass(frozen=True)
class GlanceTest:
    """A test kind the drawing code has never heard of."""

    x: int
    y: int
    blur: int

    kind = "glance"

    def to_dict(self) -> dict:
        return {"kind": self.kind, "x": self.x, "y": self.y, "blur": self.blur}


def test_a_new_test_kind_is_labelled_from_its_fields():
    assert node_label(GlanceTest(1, 2, 3)) == "glance\nx=1 y=2 blur=3"
    assert edge_label(GlanceTest(1, 2, 3), N_CODEWORDS, N_CODEWORDS, ACTIONS) == "EMPTY"  # names a FOA


def page_nodes(page_text: str) -> list[dict]:
    block = re.search(r'<script type="application/json" id="tree-data">(.*?)</script>', page_text, re.S)
    return json.loads(block.group(1))["nodes"]


def test_the_page_holds_every_node_and_fetches_nothing(big, tmp_path):
    tree, _, view = big
    path = write_tree_page(view, tmp_path / "tree.html", picture_opened(view))
    text = path.read_text()
    assert {node["id"] for node in page_nodes(text)} == set(tree.nodes)
    assert not re.search(r"<script[^>]+src=|<link|@import|fetch\(|XMLHttpRequest", text)


@pytest.mark.skipif(shutil.which("chromium") is None, reason="no chromium for the headless check")
def test_the_page_renders_every_node_in_a_headless_browser(big, tmp_path):
    tree, _, view = big
    path = write_tree_page(view, tmp_path / "tree.html", picture_opened(view))
    browser = ["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
               "--no-first-run", f"--user-data-dir={tempfile.mkdtemp(dir=tmp_path)}", "--window-size=1400,900"]
    dom = subprocess.run([*browser, "--dump-dom", f"{path.as_uri()}#all"],
                         capture_output=True, text=True, timeout=120, check=True).stdout
    assert {int(i) for i in re.findall(r'class="node[^"]*" data-id="(\d+)"', dom)} == set(tree.nodes)
    folded = subprocess.run([*browser, "--dump-dom", path.as_uri()],
                            capture_output=True, text=True, timeout=120, check=True).stdout
    assert len(re.findall(r'class="node', folded)) == len(view.shown(picture_opened(view)))
    shot = tmp_path / "page.png"
    subprocess.run([*browser, f"--screenshot={shot}", path.as_uri()], capture_output=True, timeout=120, check=True)
    with Image.open(shot) as image:
        pixels = np.asarray(image.convert("L"))
    assert pixels.shape == (900, 1400) and pixels.std() > 5  # something was drawn


def test_redraw_from_a_saved_model_with_other_cut_offs(tmp_path, capsys):
    run = tmp_path / "run"
    train_gridworld.main(["--out", str(run), "--no-log", "--quiet", "--max-episodes", "4",
                          "--max-iterations", "2", "--codebook-images", "8"])
    assert (run / "tree.png").is_file()
    assert {n["id"] for n in page_nodes((run / "tree.html").read_text())} == set(
        SaccadeTreeAgent.load(run / "model.json").tree_.nodes)
    # The same model with a 1000-leaf tree in it, redrawn in another folder at two cut-offs.
    agent = SaccadeTreeAgent.load(run / "model.json")
    agent.tree_, agent.q_table_ = grown_tree(1000, n_actions=len(agent.action_names_))
    agent.save(tmp_path / "big.json")
    sizes = {}
    for boxes in ("20", "8"):
        out = tmp_path / f"redrawn{boxes}"
        assert draw_tree_command.main([str(tmp_path / "big.json"), "--out", str(out), "--max-boxes", boxes]) == 0
        with Image.open(out / "tree.png") as image:
            sizes[boxes] = image.size
        assert max(sizes[boxes]) <= MAX_PIXELS
        assert len(page_nodes((out / "tree.html").read_text())) == len(agent.tree_.nodes)
    assert sizes["8"][0] < sizes["20"][0]  # fewer boxes, a narrower picture
    with pytest.raises(SystemExit) as refused:
        draw_tree_command.main([str(tmp_path / "big.json"), "--max-boxes", "0"])
    assert refused.value.code == 2 and "--max-boxes must be >= 1" in capsys.readouterr().err


# -- what the pictures show of what the tree looks at -----------------------------------------

RED, BLUE, GREY = (220, 30, 30), (30, 30, 220), (128, 128, 128)
EPUCK_ACTIONS = ("turn-left", "turn-right", "forward")


def flat(colour) -> np.ndarray:
    return np.full((24, 32, 3), colour, np.uint8)


class CueThenGrey(gymnasium.Env):
    """A red or a blue image, then a grey one, then the end: three colour words, and a past image."""

    ACTION_NAMES = EPUCK_ACTIONS

    def __init__(self):
        self.observation_space = gymnasium.spaces.Box(0, 255, (24, 32, 3), np.uint8)
        self.action_space = gymnasium.spaces.Discrete(3)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.steps = 0
        return flat((RED, BLUE)[int(self.np_random.integers(2))]), {}

    def step(self, action):
        self.steps += 1
        return flat(GREY), 0.0, self.steps == 2, False, {}


@pytest.fixture(scope="module")
def looking():
    """A colour-word agent whose tree is set by hand: the root reads the FOA (12,12); under
    blue a FOA (5,5); under grey the FOA (12,12) of the previous image, whose NULL child (grey
    first: never) reads the FOA (6,6). Leaves act forward, turn-left, turn-right in turn."""
    agent = SaccadeTreeAgent(extractor="colour", radius=4, n_codewords=3, max_episodes=2,
                             max_iterations=1, codebook_images=12, seed=0).learn(CueThenGrey())
    word = {name: agent.percept(flat(colour)).word(12, 12)
            for name, colour in (("red", RED), ("blue", BLUE), ("grey", GREY))}
    assert len(set(word.values())) == 3
    tree = SaccadeTree()
    tree.split(0, SaccadeTest(12, 12), {word["red"]: 30, word["blue"]: 20, word["grey"]: 50})
    red, blue, grey = (tree.nodes[0].children[word[name]] for name in ("red", "blue", "grey"))
    (under_blue,) = tree.split(blue, SaccadeTest(5, 5), {word["blue"]: 20})
    tree.split(grey, PastSaccadeTest(12, 12, 1), {NULL: 1, word["red"]: 25, word["blue"]: 24})
    never, past_red = tree.nodes[grey].children[NULL], tree.nodes[grey].children[word["red"]]
    tree.split(never, SaccadeTest(6, 6), {word["grey"]: 1})
    agent.tree_, agent.q_table_ = tree, QTable(3)
    for index, leaf in enumerate(tree.leaves()):
        agent.q_table_.row(leaf)[(2 + index) % 3] = 1.0
    episodes = [[flat(RED), flat(GREY)], [flat(BLUE), flat(GREY)]]
    nodes = {"red": red, "blue": blue, "grey": grey, "under_blue": under_blue, "never": never,
             "past_red": past_red}
    return agent, TreeView.of_agent(agent, episodes), word, nodes


def test_a_test_node_frames_the_first_image_that_reaches_it_with_its_foa(looking):
    agent, view, _, nodes = looking
    root = agent.tree_.root
    assert set(view.frames) == {root, nodes["blue"], nodes["grey"]}  # "never" is reached by none
    assert np.array_equal(view.frames[root].image, flat(RED)) and view.frames[root].centre == (12, 12)
    assert np.array_equal(view.frames[nodes["blue"]].image, flat(BLUE))  # red never reaches it
    assert view.frames[nodes["blue"]].centre == (5, 5)
    # The past saccade reached by red then grey: its frame is the red image it read, at t-1.
    past = view.frames[nodes["grey"]]
    assert np.array_equal(past.image, flat(RED)) and (past.centre, past.lag) == ((12, 12), 1)
    # The picture draws exactly those frames, each the image shrunk with its FOA circled.
    figure = tree_figure(view, picture_opened(view))
    drawn = [artist for artist in figure.axes[0].artists if isinstance(artist, AnnotationBbox)]
    assert len(drawn) == 3
    thumbnail = view.frames[root].thumbnail(80)
    assert thumbnail.shape == (60, 80, 3)
    assert tuple(thumbnail[30, 30]) == RED  # the FOA's centre (12,12) x 80/32: the image
    red, green, blue = thumbnail[30, 40]  # its circle, radius 4 x 80/32, anti-aliased: yellow
    assert min(red, green) > 200 and blue == 0
    red, green, blue = past.thumbnail(80)[30, 40]  # a past image's: cyan
    assert min(green, blue) > 200 and red == 0


def test_a_colour_words_swatch_is_its_centres_colour_on_the_picture_and_the_page(looking, tmp_path):
    agent, view, word, nodes = looking
    colours = word_colours(agent.codebook_)
    for name, colour in (("red", RED), ("blue", BLUE), ("grey", GREY)):
        rgb = [int(colours[word[name]][i : i + 2], 16) for i in (1, 3, 5)]
        assert np.abs(np.subtract(rgb, colour)).max() <= 3, name  # L*a*b* rounding only
    red_edge = view.nodes[nodes["red"]]
    assert red_edge.swatch == colours[word["red"]] and red_edge.edge == str(word["red"])
    assert view.nodes[nodes["past_red"]].edge == f"◷{word['red']}"  # a word of the previous image
    assert view.nodes[nodes["never"]].swatch is None  # NULL is no word
    figure = tree_figure(view, picture_opened(view))
    label = next(t for t in figure.axes[0].texts if t.get_text() == red_edge.edge)
    assert label.get_bbox_patch().get_facecolor() == to_rgba(colours[word["red"]])
    page = {n["id"]: n for n in page_data(view, picture_opened(view))["nodes"]}
    assert page[nodes["red"]]["swatch"] == colours[word["red"]]
    # Words without a colour (SIFT codewords) get a grey swatch with their number.
    grey = TreeView(agent.tree_, agent.q_table_.greedy, 3, EPUCK_ACTIONS)
    assert grey.nodes[nodes["red"]].swatch == NO_COLOUR and grey.nodes[nodes["red"]].edge == str(word["red"])


def test_a_leaf_shows_its_greedy_actions_arrow_and_its_share_of_the_visits(looking):
    agent, view, _, nodes = looking
    figure = tree_figure(view, picture_opened(view))
    texts = [t.get_text() for t in figure.axes[0].texts]
    arrows = {"turn-left": "↺", "turn-right": "↻", "forward": "↑"}
    for leaf in agent.tree_.leaves():
        node = view.nodes[leaf]
        assert node.action == EPUCK_ACTIONS[agent.q_table_.greedy(leaf)]
        assert node.arrow == arrows[node.action]
    red = view.nodes[nodes["red"]]
    assert red.of_visits == 30 / 100 and "30% of visits" in texts
    assert texts.count("↑") + texts.count("↺") + texts.count("↻") == agent.tree_.n_leaves
    assert "↺ turn-left   ↻ turn-right   ↑ forward" in figure.axes[0].get_title()


def test_the_page_embeds_each_frame_as_a_small_jpeg_and_caps_them(looking, big):
    agent, view, _, nodes = looking
    page = {n["id"]: n for n in page_data(view, picture_opened(view))["nodes"]}
    framed = {node_id for node_id, node in page.items() if node["frame"]}
    assert framed == set(view.frames)
    jpeg = base64.b64decode(page[nodes["blue"]]["frame"].split(",", 1)[1])
    decoded = cv2.cvtColor(cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    assert decoded.shape == (60, 80, 3) and np.abs(decoded[50, 70].astype(int) - BLUE).max() < 12  # off the FOA
    leaf = page[nodes["red"]]
    assert (leaf["arrow"], leaf["of_visits"]) == (view.nodes[nodes["red"]].arrow, 0.3)
    # A big tree framed everywhere: at most MAX_THUMBNAILS frames, those shown on opening first.
    tree, q_table, _ = big
    frame = Frame(flat(GREY), (12, 12), 4)
    everywhere = TreeView(tree, q_table.greedy, N_CODEWORDS, ACTIONS,
                          frames={n: frame for n, node in tree.nodes.items() if not node.is_leaf})
    opened = picture_opened(everywhere)
    nodes_of_page = page_data(everywhere, opened)["nodes"]
    assert sum(1 for n in nodes_of_page if n["frame"]) == MAX_THUMBNAILS
    shown = {n for n in everywhere.shown(opened) if n in everywhere.frames}
    assert all(n["frame"] for n in nodes_of_page if n["id"] in shown)
