"""MCAP run logs: what is recorded reads back exactly, also from a run killed with SIGKILL.

The run recorded here is real but tiny: a random policy moves a camera over a
natural image (scikit-image's astronaut), each decision looks at one to three
FOAs, and the learner's events are sent through :class:`learner.events.CallbackList`
as the learner does. The last test runs the real agent on a tiny gridworld.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import skimage.data

from learner.events import (
    POLICY,
    TREE_UPDATE,
    CallbackList,
    EpisodeEvent,
    PhaseEvent,
    StepEvent,
)
from recording import McapRecorder, read_run
from recording.channels import (
    ARENA_TOPIC,
    EMPTY_LABEL,
    EPISODE_TOPIC,
    FOA_TOPIC,
    IMAGE_TOPIC,
    IR_TOPIC,
    JSON_SCHEMAS,
    PHASE_TOPIC,
    PIXEL_CENTRE_OFFSET,
    STEP_TOPIC,
    TF_TOPIC,
    TREE_PICTURE_TOPIC,
    TREE_TOPIC,
)

ROOT = Path(__file__).resolve().parent.parent
ACTION_NAMES = ("turn-left", "turn-right", "forward")
N_CODEWORDS = 5
RADIUS = 8
VIEW_HEIGHT, VIEW_WIDTH = 120, 160
STEP_NS = 100_000_000
ARENA = [
    {
        "name": "floor",
        "shape": "plane",
        "position": [0, 0, 0],
        "size": [2, 2, 0],
        "yaw": 0.0,
        "rgba": [0.6, 0.6, 0.6, 1],
    },
    {
        "name": "goal",
        "shape": "box",
        "position": [0.8, 0.0, 0.05],
        "size": [0.1, 0.2, 0.1],
        "yaw": 0.5,
        "rgba": [0, 1, 0, 1],
    },
    # The robot's body, in its own frame (sim.arena.arena_description() ends with it).
    {"name": "epuck", "shape": "cylinder", "frame": "epuck", "position": [0, 0, 0.0225],
     "size": [0.074, 0.074, 0.045], "yaw": 0.0, "rgba": [0.8, 0.8, 0.8, 1]},
]  # fmt: skip
TREE = {  # the JSON form of SaccadeTree.to_dict()
    "root": 0,
    "next_id": 3,
    "nodes": [
        {
            "id": 0,
            "parent": None,
            "depth": 0,
            "test": {"kind": "saccade", "x": 40, "y": 30},
            "children": [[0, 1], [5, 2]],
            "visits": [[0, 7], [5, 3]],
            "candidates": [],
        },
        {
            "id": 1,
            "parent": 0,
            "depth": 1,
            "test": None,
            "children": [],
            "visits": [],
            "candidates": [{"kind": "saccade", "x": 12, "y": 50}],
        },
        {
            "id": 2,
            "parent": 0,
            "depth": 1,
            "test": None,
            "children": [],
            "visits": [],
            "candidates": [{"kind": "history", "lag": 1, "of": "action"}],
        },
    ],
}


class TinyRun:
    """A random walk of a camera over a natural image, sent as learner events.

    ``info`` carries the pose ``[x, y, yaw]`` (metres, radians), eight IR
    readings and a grid cell, like the project's environments do. Episodes end
    at ``x > 0.6`` (reward +1) or after ``max_steps`` (truncated); other steps
    cost 0.05.
    """

    def __init__(self, seed: int = 0, max_steps: int = 10):
        self.rng = np.random.default_rng(seed)
        self.max_steps = max_steps
        self.scene = skimage.data.astronaut()
        self.time_ns = 0
        self.episode = 0
        self.steps: list[StepEvent] = []
        self.episodes: list[EpisodeEvent] = []

    def view(self, pose: np.ndarray) -> np.ndarray:
        height, width = self.scene.shape[:2]
        column = int((pose[0] + 1) / 2 * (width - VIEW_WIDTH))
        row = int((pose[1] + 1) / 2 * (height - VIEW_HEIGHT))
        return self.scene[row : row + VIEW_HEIGHT, column : column + VIEW_WIDTH].copy()

    def run_episode(
        self, callback: CallbackList, phase: int, kind: str, stop_after: int | None = None
    ) -> None:
        rng = self.rng
        pose = np.array([rng.uniform(-0.2, 0.55), rng.uniform(-0.9, 0.9), rng.uniform(-1, 1)])
        total = 0.0
        for step in range(self.max_steps):
            if stop_after is not None and step == stop_after:
                return
            image = self.view(pose)
            action = int(rng.integers(3))
            if action == 2:
                pose[:2] = np.clip(
                    pose[:2] + 0.15 * np.array([np.cos(pose[2]), np.sin(pose[2])]), -1, 1
                )
            else:
                pose[2] += 0.4 if action == 0 else -0.4
            terminated = bool(pose[0] > 0.6)
            truncated = not terminated and step == self.max_steps - 1
            reward = 1.0 if terminated else -0.05
            total += reward
            n_foa = int(rng.integers(1, 4))
            scanpath = tuple(
                (
                    int(rng.integers(RADIUS, VIEW_WIDTH - RADIUS)),
                    int(rng.integers(RADIUS, VIEW_HEIGHT - RADIUS)),
                )
                for _ in range(n_foa)
            )
            words = tuple(int(w) for w in rng.integers(0, N_CODEWORDS + 1, size=n_foa))
            self.time_ns += STEP_NS
            event = StepEvent(
                time_ns=self.time_ns,
                phase=phase,
                phase_kind=kind,
                episode=self.episode,
                step=step,
                image=image,
                scanpath=scanpath,
                words=words,
                radius=RADIUS,
                state=np.int64(1 + len(scanpath)),
                action=action,
                action_name=ACTION_NAMES[action],
                reward=np.float64(reward),
                td_error=float("nan") if step == 0 else float(rng.normal()),
                terminated=terminated,
                truncated=truncated,
                info={
                    "pose": pose.copy(),
                    "ir": rng.uniform(0, 4095, 8).astype(np.float32),
                    "cell": np.int64(step),
                },
            )
            self.steps.append(event)
            if callback.wants_full_episode(self.episode):
                callback.on_step(event)
            if terminated or truncated:
                break
        episode_event = EpisodeEvent(
            self.time_ns, phase, kind, self.episode, step + 1, total, terminated
        )
        self.episodes.append(episode_event)
        callback.on_episode_end(episode_event)
        self.episode += 1


def record_tiny_run(path: Path, n_episodes: int = 6, log_every: int = 1, config=None) -> TinyRun:
    """Two phases of ``n_episodes // 2`` episodes, a tree change between them."""
    run = TinyRun()
    with McapRecorder(
        path,
        config=config,
        log_every=log_every,
        arena=ARENA,
        action_names=ACTION_NAMES,
        n_codewords=N_CODEWORDS,
    ) as recorder:
        callback = CallbackList([recorder])
        for phase, kind in enumerate((TREE_UPDATE, POLICY)):
            for _ in range(n_episodes // 2):
                run.run_episode(callback, phase, kind)
            callback.on_phase_end(PhaseEvent(run.time_ns, phase, kind, 3, 1.5, -0.2, 0.5, 1, 1))
            if phase == 0:
                callback.on_tree_change(run.time_ns, TREE)
    return run


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("run") / "run.mcap"
    config = {
        "seed": 3,
        "radius": RADIUS,
        "gamma": 0.9,
        "env": "tiny",
        "sizes": [1, 2],
        "nested": {"a": 1},
    }
    run = record_tiny_run(path, config=config)
    return path, run, read_run(path), config


def test_every_image_has_its_foa_annotation_at_the_same_stamp(recorded):
    _, run, log, _ = recorded
    images, foas = log[IMAGE_TOPIC], log[FOA_TOPIC]
    assert log.complete
    assert len(images) == len(foas) == len(run.steps)
    for image, foa, step in zip(images, foas, run.steps, strict=True):
        assert image.log_time == foa.log_time == step.time_ns
        for message in (image.message, foa.message):
            assert message.timestamp.ToNanoseconds() == step.time_ns
        annotations = [*foa.message.circles, *foa.message.points, *foa.message.texts]
        assert all(a.timestamp.ToNanoseconds() == step.time_ns for a in annotations)
        assert image.message.frame_id == "camera" and image.message.format == "jpeg"


def test_images_decode_to_the_rgb_image_seen(recorded):
    _, run, log, _ = recorded
    for logged, step in zip(log[IMAGE_TOPIC], run.steps, strict=True):
        bgr = cv2.imdecode(np.frombuffer(logged.message.data, np.uint8), cv2.IMREAD_COLOR)
        decoded = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB).astype(float)
        error = np.abs(decoded - step.image).mean()
        swapped = np.abs(decoded[..., ::-1] - step.image).mean()
        assert error < 6 and error < swapped / 2, (error, swapped)


def test_foa_circles_paths_and_words_follow_the_scanpath(recorded):
    _, run, log, _ = recorded
    assert any(len(step.scanpath) == 1 for step in run.steps)  # the single-FOA case is covered
    for logged, step in zip(log[FOA_TOPIC], run.steps, strict=True):
        message = logged.message
        centres = [
            (c.position.x - PIXEL_CENTRE_OFFSET, c.position.y - PIXEL_CENTRE_OFFSET)
            for c in message.circles
        ]
        assert centres == [tuple(map(float, foa)) for foa in step.scanpath]
        assert [c.diameter for c in message.circles] == [2 * step.radius] * len(step.scanpath)
        (path,) = message.points
        assert path.type == path.LINE_STRIP
        assert [(p.x, p.y) for p in path.points] == [
            (c.position.x, c.position.y) for c in message.circles
        ]
        expected = [EMPTY_LABEL if w == N_CODEWORDS else str(w) for w in step.words]
        assert [t.text for t in message.texts] == expected


def test_step_rewards_add_up_to_episode_returns(recorded):
    _, run, log, _ = recorded
    steps = log.messages(STEP_TOPIC)
    episodes = log.messages(EPISODE_TOPIC)
    assert [e["episode"] for e in episodes] == list(range(len(run.episodes)))
    for episode, sent in zip(episodes, run.episodes, strict=True):
        rewards = [s["reward"] for s in steps if s["episode"] == episode["episode"]]
        assert len(rewards) == episode["steps"] == sent.steps
        assert math.isclose(sum(rewards), episode["return"], abs_tol=1e-9)
        assert episode["success"] == sent.success
    first = steps[0]
    assert first["td_error"] is None  # NaN is logged as null
    assert first["action_name"] == ACTION_NAMES[first["action"]]
    assert isinstance(first["state"], int) and isinstance(first["cell"], int)


def test_last_tree_snapshot_equals_the_tree(recorded):
    _, _, log, _ = recorded
    assert log.messages(TREE_TOPIC)[-1] == TREE


def test_numpy_values_in_a_tree_are_logged_as_plain_json(tmp_path):
    tree = {"q": np.array([0.5, np.nan]), "leaves": (np.int64(1), 2), "depth": np.float32(1.5)}
    with McapRecorder(tmp_path / "tree.mcap") as recorder:
        recorder.on_tree_change(7, tree)
    (logged,) = read_run(tmp_path / "tree.mcap")[TREE_TOPIC]
    assert logged == (7, {"q": [0.5, None], "leaves": [1, 2], "depth": 1.5})


def test_a_tree_picture_is_logged_as_a_png_for_the_image_panel(tmp_path):
    ok, png = cv2.imencode(".png", np.full((30, 40, 3), 200, np.uint8))
    with McapRecorder(tmp_path / "tree.mcap") as recorder:
        recorder.on_tree_picture(9, png.tobytes())
        with pytest.raises(ValueError, match="PNG"):
            recorder.on_tree_picture(9, b"not a picture")
    (logged,) = read_run(tmp_path / "tree.mcap")[TREE_PICTURE_TOPIC]
    assert logged.log_time == 9 and logged.message.format == "png"
    assert logged.message.data == png.tobytes()
    assert cv2.imdecode(np.frombuffer(logged.message.data, np.uint8), cv2.IMREAD_COLOR).shape == (30, 40, 3)


def test_tf_follows_the_pose_in_info(recorded):
    _, run, log, _ = recorded
    transforms = log[TF_TOPIC]
    assert len(transforms) == len(run.steps)
    for logged, step in zip(transforms, run.steps, strict=True):
        tf = logged.message
        x, y, yaw = step.info["pose"]
        assert (tf.parent_frame_id, tf.child_frame_id) == ("world", "epuck")
        assert (tf.translation.x, tf.translation.y, tf.translation.z) == (x, y, 0.0)
        q = tf.rotation
        assert math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0)
        assert math.isclose(
            math.atan2(2 * q.w * q.z, 1 - 2 * q.z**2),
            math.atan2(math.sin(yaw), math.cos(yaw)),
            abs_tol=1e-9,
        )
    ir = log[IR_TOPIC]
    assert [m.log_time for m in ir] == [s.time_ns for s in run.steps]
    assert np.allclose(ir[0].message["values"], run.steps[0].info["ir"])


def test_arena_and_robot_are_in_the_scene(recorded):
    _, run, log, _ = recorded
    updates = log[ARENA_TOPIC]
    first_steps = [s.time_ns for s in run.steps if s.step == 0]
    assert [u.log_time for u in updates] == first_steps  # at every recorded episode start
    entities = {e.id: e for e in updates[0].message.entities}
    assert set(entities) == {"floor", "goal", "epuck"}
    (goal,) = entities["goal"].cubes
    assert entities["goal"].frame_id == "world"
    assert (goal.size.x, goal.size.y, goal.size.z) == (0.1, 0.2, 0.1)
    assert math.isclose(2 * math.atan2(goal.pose.orientation.z, goal.pose.orientation.w), 0.5)
    assert entities["floor"].cubes[0].size.z > 0  # a plane stays visible
    robot = entities["epuck"]
    (body,) = robot.cylinders
    assert robot.frame_id == "epuck" and robot.frame_locked
    assert (body.size.x, body.size.z) == (pytest.approx(0.074), pytest.approx(0.045))


def test_phase_metrics_and_config_metadata(recorded):
    _, _, log, config = recorded
    phases = log.messages(PHASE_TOPIC)
    assert [p["phase_kind"] for p in phases] == [TREE_UPDATE, POLICY]
    assert set(phases[0]) == set(JSON_SCHEMAS[PHASE_TOPIC]["properties"])
    stored = log.metadata["config"]
    assert stored["env"] == "tiny"
    assert {k: json.loads(v) for k, v in stored.items() if k != "env"} == {
        k: v for k, v in config.items() if k != "env"
    }
    assert json.loads(log.metadata["recording"]["action_names"]) == list(ACTION_NAMES)


@pytest.mark.parametrize("log_every", [0, 2, 3])
def test_log_every_records_decisions_of_every_nth_episode_only(tmp_path, log_every):
    path = tmp_path / f"every{log_every}.mcap"
    run = record_tiny_run(path, n_episodes=6, log_every=log_every)
    log = read_run(path)
    full = [e for e in range(6) if log_every and e % log_every == 0]
    for topic in (IMAGE_TOPIC, FOA_TOPIC, TF_TOPIC, IR_TOPIC):
        expected = [s.time_ns for s in run.steps if s.episode in full]
        assert [m.log_time for m in log.get(topic, [])] == expected
    assert sorted({s["episode"] for s in log.messages(STEP_TOPIC)}) == full
    assert [e["episode"] for e in log.messages(EPISODE_TOPIC)] == list(range(6))
    assert len(log[PHASE_TOPIC]) == 2 and len(log[TREE_TOPIC]) == 1


def test_doctor_passes_on_a_closed_file(recorded, pymcap_cli):
    path = recorded[0]
    result = subprocess.run(
        [pymcap_cli, "doctor", str(path)], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_a_file_cut_anywhere_reads_back_a_prefix(recorded, tmp_path):
    full = read_run(recorded[0])
    data = recorded[0].read_bytes()
    cut = tmp_path / "cut.mcap"
    rng = np.random.default_rng(1)

    def content(logged):  # protobuf classes differ between reads: compare their bytes
        message = logged.message
        return logged.log_time, message if isinstance(
            message, dict
        ) else message.SerializeToString()

    for size in sorted(rng.integers(8, len(data), 40)):
        cut.write_bytes(data[:size])
        log = read_run(cut)
        assert not log.complete
        for topic, messages in log.items():
            assert list(map(content, messages)) == list(map(content, full[topic][: len(messages)]))


CHILD = """
import dataclasses
import sys
import time
from learner.events import CallbackList, POLICY
from recording import McapRecorder
from test_recording import TinyRun
run = TinyRun(seed=5, max_steps=40)
recorder = McapRecorder(sys.argv[1], log_every=1)
callback = CallbackList([recorder])
for _ in range(3):
    run.run_episode(callback, 0, POLICY)
    print("flushed", run.episodes[-1].steps, run.episodes[-1].episode_return, flush=True)
for event in run.steps[:7]:  # a fourth episode, never ended
    run.time_ns += 1
    callback.on_step(dataclasses.replace(event, time_ns=run.time_ns, episode=3))
print("mid-episode", flush=True)
time.sleep(60)
"""


@pytest.mark.slow
def test_a_recording_killed_with_sigkill_keeps_every_flushed_episode(tmp_path, pymcap_cli):
    path = tmp_path / "killed.mcap"
    env = {**os.environ, "PYTHONPATH": str(ROOT / "tests")}  # the child imports TinyRun from here
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(path)], stdout=subprocess.PIPE, text=True, env=env
    )
    flushed = []
    try:
        for line in child.stdout:
            if line.startswith("mid-episode"):
                break
            _, steps, episode_return = line.split()
            flushed.append((int(steps), float(episode_return)))
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.kill()
        child.wait(timeout=30)
    assert child.returncode == -signal.SIGKILL
    assert len(flushed) == 3

    log = read_run(path)
    assert not log.complete
    episodes = log.messages(EPISODE_TOPIC)
    assert [(e["steps"], e["return"]) for e in episodes] == flushed
    steps = log.messages(STEP_TOPIC)
    for episode in episodes:
        rewards = [s["reward"] for s in steps if s["episode"] == episode["episode"]]
        assert len(rewards) == episode["steps"]
        assert math.isclose(sum(rewards), episode["return"], abs_tol=1e-9)
    assert len(log[IMAGE_TOPIC]) >= sum(steps for steps, _ in flushed)

    # pymcap-cli rewrites it as a complete file (exit 3: input was truncated).
    recovered = tmp_path / "recovered.mcap"
    result = subprocess.run(
        [pymcap_cli, "recover", str(path), "-o", str(recovered)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 3, result.stdout + result.stderr
    assert subprocess.run([pymcap_cli, "doctor", str(recovered)], capture_output=True).returncode == 0
    fixed = read_run(recovered)
    assert fixed.complete and fixed.messages(EPISODE_TOPIC) == episodes


def test_bad_arguments_and_closed_recorders_raise(tmp_path):
    with pytest.raises(ValueError, match="log_every"):
        McapRecorder(tmp_path / "a.mcap", log_every=-1)
    with pytest.raises(ValueError, match="shape"):
        McapRecorder(tmp_path / "b.mcap", arena=[{**ARENA[1], "shape": "sphere"}])
    with pytest.raises(ValueError, match="missing"):
        McapRecorder(tmp_path / "c.mcap", arena=[{"name": "wall"}])
    with pytest.raises(ValueError, match="frame"):
        McapRecorder(tmp_path / "e.mcap", arena=[{**ARENA[2], "frame": "camera"}])
    recorder = McapRecorder(tmp_path / "d.mcap")
    recorder.close()
    recorder.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        recorder.on_tree_change(0, TREE)
    with pytest.raises(ValueError, match="uint8"):
        with McapRecorder(tmp_path / "e.mcap") as recorder:
            run = TinyRun()
            run.run_episode(CallbackList([recorder]), 0, POLICY, stop_after=1)
            recorder.on_step(dataclasses.replace(run.steps[0], image=np.zeros((4, 4, 3))))
    assert read_run(tmp_path / "e.mcap").complete  # closed by the context manager
    with pytest.raises(ValueError, match="not an MCAP file"):
        (tmp_path / "f.mcap").write_text("hello")
        read_run(tmp_path / "f.mcap")


def test_an_image_that_fails_to_encode_is_reported_and_the_file_still_closes(tmp_path):
    path = tmp_path / "broken.mcap"
    run = TinyRun()
    with McapRecorder(path) as recorder:
        callback = CallbackList([recorder])
        run.run_episode(callback, 0, POLICY, stop_after=2)
        recorder.on_step(dataclasses.replace(run.steps[-1], image=np.zeros((0, 0, 3), np.uint8)))
        with pytest.raises(RuntimeError, match="recording images"):  # raised by the encoder thread
            recorder.flush()
        run.run_episode(callback, 0, POLICY)
    log = read_run(path)
    assert log.complete
    assert len(log[IMAGE_TOPIC]) == len(run.steps)  # every image but the broken one
    assert log.messages(EPISODE_TOPIC)[-1]["steps"] == run.episodes[-1].steps


def test_the_layout_shows_recorded_topics_and_fields():
    layout = json.loads((ROOT / "assets" / "foxglove_layout.json").read_text())
    panels = layout["configById"]
    image = next(config for key, config in panels.items() if key.startswith("Image!"))
    assert image["imageMode"]["imageTopic"] == IMAGE_TOPIC
    assert image["imageMode"]["annotations"][FOA_TOPIC]["visible"]
    images = [config["imageMode"]["imageTopic"] for key, config in panels.items() if key.startswith("Image!")]
    assert TREE_PICTURE_TOPIC in images
    three_d = next(config for key, config in panels.items() if key.startswith("3D!"))
    assert three_d["followTf"] == "epuck" and three_d["topics"][ARENA_TOPIC]["visible"]
    plotted = [
        path["value"]
        for key, config in panels.items()
        if key.startswith("Plot!")
        for path in config["paths"]
    ]
    assert {"/agent/step.reward", "/metrics/phase.n_states", "/metrics/phase.avg_depth"} <= set(
        plotted
    )
    for value in plotted:
        topic, field = value.rsplit(".", 1)
        assert field in JSON_SCHEMAS[topic]["properties"], value
    raw = [config["topicPath"] for key, config in panels.items() if key.startswith("RawMessages!")]
    assert STEP_TOPIC in raw

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)


@pytest.mark.slow
def test_replay_prints_a_summary_and_renders_a_video(recorded, tmp_path):
    path, run, _, _ = recorded
    video = tmp_path / "replay.mp4"
    result = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "replay.py"),
            str(path),
            "--video",
            str(video),
            "--fps",
            "5",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    assert f"episodes: {len(run.episodes)}" in result.stdout
    written = next(tmp_path.glob("replay.*"))
    capture = cv2.VideoCapture(str(written))
    assert capture.isOpened()
    assert int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) == len(run.steps)


def _scanpath_in(tree: dict, words: tuple[int, ...]) -> list[tuple[int, int]]:
    """The FOAs that ``tree`` (its JSON form) visits when the words read are ``words``."""
    nodes = {node["id"]: node for node in tree["nodes"]}
    node, scanpath = nodes[tree["root"]], []
    for word in words:
        test = node["test"]
        assert test is not None and test["kind"] == "saccade", (test, words)
        scanpath.append((test["x"], test["y"]))
        children = dict((value, child) for value, child in node["children"])
        if word not in children:  # an unseen value: traversal goes to the most-visited child
            break
        node = nodes[children[word]]
    return scanpath


def test_the_real_agent_records_a_run_that_matches_its_saved_tree(tmp_path):
    from gymnasium.wrappers import TimeLimit

    from learner.agent import SaccadeTreeAgent
    from sim.gridworld import VisualGridworldEnv

    sources = [
        skimage.data.astronaut(),
        skimage.data.chelsea(),
        skimage.data.coffee(),
        skimage.data.rocket(),
    ]
    images = np.stack(
        [cv2.resize(image, (64, 64), interpolation=cv2.INTER_AREA) for image in sources]
    )
    env = TimeLimit(VisualGridworldEnv(size=2, obstacles=(), goal=4, images=images), 20)
    agent = SaccadeTreeAgent(
        radius=6,
        n_candidates=4,
        n_codewords=4,
        max_episodes=6,
        max_iterations=3,
        codebook_images=8,
        mem_threshold=3,
        seed=0,
    )
    path = tmp_path / "agent.mcap"
    with McapRecorder(path, config=agent.config, log_every=2) as recorder:
        agent.learn(env, callbacks=[recorder])
    saved = json.loads(agent.save(tmp_path / "model.json").read_text())
    log = read_run(path)

    assert log.complete
    assert json.loads(log.metadata["config"]["n_codewords"]) == agent.config.n_codewords
    trees = log[TREE_TOPIC]
    assert trees[-1].message == saved["tree"]
    phases = log.messages(PHASE_TOPIC)
    assert [(p["phase_kind"], p["n_states"], p["avg_depth"]) for p in phases] == [
        (record["kind"], record["n_states"], record["avg_depth"]) for record in agent.curve_
    ]
    episodes = log.messages(EPISODE_TOPIC)
    assert [e["episode"] for e in episodes] == list(range(agent.episode_index_))
    steps = log[STEP_TOPIC]
    assert {s.message["episode"] for s in steps} == {
        e for e in range(agent.episode_index_) if e % 2 == 0
    }
    for episode in episodes[::2]:
        rewards = [s.message["reward"] for s in steps if s.message["episode"] == episode["episode"]]
        assert len(rewards) == episode["steps"]
        assert math.isclose(sum(rewards), episode["return"], abs_tol=1e-9)

    # Each scanpath is the one the tree of its time visits with the words it read.
    root_only = {"root": 0, "nodes": [{"id": 0, "test": None, "children": []}]}
    labels = [str(w) for w in range(agent.config.n_codewords)] + [EMPTY_LABEL]
    for image, foa, step in zip(log[IMAGE_TOPIC], log[FOA_TOPIC], steps, strict=True):
        assert image.log_time == foa.log_time == step.log_time
        tree = next((t.message for t in reversed(trees) if t.log_time < step.log_time), root_only)
        words = [labels.index(t.text) for t in foa.message.texts]
        centres = [
            (round(c.position.x - PIXEL_CENTRE_OFFSET), round(c.position.y - PIXEL_CENTRE_OFFSET))
            for c in foa.message.circles
        ]
        expected = _scanpath_in(tree, tuple(words))
        assert centres[: len(expected)] == expected
        assert all(c.diameter == 2 * agent.config.radius for c in foa.message.circles)
        # info is the environment's after the step: the goal cell exactly when the episode ended.
        assert (step.message["cell"] == env.unwrapped.goal) == step.message["terminated"]


def test_a_fresh_log_has_few_chunks_and_every_chunk_shrinks(tmp_path, pymcap_cli):
    """Chunks end only at flushes (episode ends, phase ends, close) and each is compressed smaller.

    An episode whose decisions are not recorded (``log_every`` > 1) leaves a chunk of
    one ~120-byte episode message: LZ4 made such chunks larger than their payload, and
    ``pymcap-cli doctor`` warned CHUNK_COMPRESSION_INEFFICIENT on most chunks of a log.
    """
    from mcap.reader import make_reader

    path = tmp_path / "chunks.mcap"
    n_episodes = 12
    record_tiny_run(path, n_episodes=n_episodes, log_every=4)  # 9 of 12 episodes: metrics only
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    chunks = summary.chunk_indexes
    n_messages = summary.statistics.message_count
    assert 0 < len(chunks) <= n_episodes + 2 + 1  # at most one chunk per flush
    assert len(chunks) * 3 < n_messages
    for chunk in chunks:
        assert chunk.compression == "zstd"
        assert chunk.compressed_size < chunk.uncompressed_size, chunk

    result = subprocess.run(
        [pymcap_cli, "doctor", "--format", "jsonl", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    findings = [json.loads(line) for line in result.stdout.splitlines() if line.strip()]
    warnings = [f for f in findings if f.get("severity") in ("warning", "error")]
    assert warnings == [], warnings
