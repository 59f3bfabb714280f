"""Record a run as an MCAP log that replays in Foxglove.

:class:`McapRecorder` is a :class:`learner.events.Callback`: hand it to the
learner and every decision, episode, tree refinement and phase goes to one
``.mcap`` file, written with ``foxglove-sdk`` (no live server needed). The
topics are listed in :mod:`recording.channels` and explained in
``docs/foxglove.md``; ``assets/foxglove_layout.json`` shows them.

Time is the learner's simulated clock: every message of a step is stamped with
``StepEvent.time_ns`` (both the MCAP ``log_time`` and the message's own
``timestamp``), so Foxglove lines the image, its scanpath, the pose and the
step's numbers up exactly.

Cost: JPEG encoding is most of a step's logging cost, so images are encoded
and logged by one background thread (OpenCV releases the GIL while encoding)
while the learner goes on; everything else is logged at once. Chunks are zstd-
compressed, without zstd worker threads: a chunk holding
only an episode's end (~120 B of JSON) still shrinks, where LZ4's frame overhead
made it grow (``pymcap-cli doctor``: CHUNK_COMPRESSION_INEFFICIENT); the JPEG
images barely compress either way. ``benchmarks/recording_overhead.py``
measures the cost.

Robustness: the writer is flushed (the pending images logged, the open chunk
finished and written to the file) at the end of every episode recorded in full
and at every phase end, and the ends of metrics-only episodes (``log_every``) at
least every 5 s, so a run killed even with SIGKILL leaves a file from which every
flushed episode reads back; only the episode in progress, and metrics-only
episode ends of the last few seconds, may be lost. Such a file has no footer:
:func:`recording.read_run` reads it anyway, and
``pymcap-cli recover RUN.mcap FIXED.mcap`` rewrites it as a complete file. Use
the recorder as a context manager (or call :meth:`close` in ``finally``) so
that a normal exit or an exception writes the footer; a recorder left open is
closed at interpreter exit.
"""

from __future__ import annotations

import atexit
import dataclasses
import json
import math
import os
import queue
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import cv2
import foxglove
import numpy as np
from foxglove.channels import (
    CompressedImageChannel,
    FrameTransformChannel,
    ImageAnnotationsChannel,
    SceneUpdateChannel,
)
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from foxglove.messages import (
    CircleAnnotation,
    Color,
    CompressedImage,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    ImageAnnotations,
    Point2,
    PointsAnnotation,
    PointsAnnotationType,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    TextAnnotation,
    Timestamp,
    Vector3,
)

from learner.events import Callback, EpisodeEvent, PhaseEvent, StepEvent
from learner.jsonable import to_jsonable
from recording.channels import (
    ARENA_TOPIC,
    CAMERA_FRAME,
    CONFIG_METADATA,
    EMPTY_LABEL,
    EPISODE_TOPIC,
    FOA_TOPIC,
    IMAGE_FORMATS,
    IMAGE_TOPIC,
    IR_TOPIC,
    JSON_SCHEMAS,
    PHASE_TOPIC,
    PIXEL_CENTRE_OFFSET,
    RECORDING_METADATA,
    ROBOT_FRAME,
    STEP_TOPIC,
    TF_TOPIC,
    TREE_FRAME,
    TREE_PICTURE_TOPIC,
    TREE_TOPIC,
    WORLD_FRAME,
)

ARENA_SHAPES = ("box", "plane", "cylinder")
#: Frames an arena entity may be placed in: fixed in the world, or moving with the robot.
ARENA_FRAMES = (WORLD_FRAME, ROBOT_FRAME)
_ARENA_KEYS = ("name", "shape", "position", "size", "yaw", "rgba")
#: A plane is drawn as a box this thin (m) so that it is visible from both sides.
_PLANE_THICKNESS = 0.001

#: Images queued for the encoder thread at most.
_PENDING_IMAGES = 16
#: Episode ends without recorded decisions are flushed together, at most this often (s).
_METRICS_FLUSH_SECONDS = 5.0

_FOA_COLOR = Color(r=1.0, g=0.85, b=0.0, a=1.0)
_SCANPATH_COLOR = Color(r=0.0, g=0.9, b=1.0, a=1.0)
_TEXT_COLOR = Color(r=1.0, g=1.0, b=1.0, a=1.0)
_TEXT_BACKGROUND = Color(r=0.0, g=0.0, b=0.0, a=0.6)


def resident_bytes(pid: int) -> int:
    """The resident memory (RSS) of process ``pid`` in bytes, from ``/proc`` (0 where unknown)."""
    try:
        with open(f"/proc/{pid}/statm") as statm:
            return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


def child_pids(parent: int | None = None) -> list[int]:
    """The processes whose parent is ``parent`` (this one): a run's worker processes."""
    parent = os.getpid() if parent is None else parent
    children = []
    for entry in os.listdir("/proc") if os.path.isdir("/proc") else ():
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as stat:
                    fields = stat.read().rsplit(")", 1)[1].split()
            except (OSError, IndexError):
                continue
            if int(fields[1]) == parent:
                children.append(int(entry))
    return children


class McapRecorder(Callback):
    """Writes a run to an MCAP file for Foxglove (see :mod:`recording.channels` for the topics).

    Parameters
    ----------
    path : str or Path
        The ``.mcap`` file to create; parent folders are created. It must not
        exist unless ``allow_overwrite``.
    config : dict or dataclass, optional
        The run's configuration, written once as the MCAP metadata record
        ``"config"``: string values as they are, every other value as JSON.
    log_every : int, default 1
        Record the decisions (image, FOA, pose, IR, step numbers) of every
        ``log_every``-th episode: those with ``episode % log_every == 0``.
        ``0`` records no decision at all (metrics only). Episode ends, tree
        snapshots and phase metrics are always recorded.
    arena : list of dict, optional
        Scene for the 3D panel, each
        ``{"name", "shape": "box" | "plane" | "cylinder", "position": [x, y, z],
        "size": [sx, sy, sz] (full extents, m), "yaw": rad, "rgba": [r, g, b, a]}``
        and optionally ``"frame": "world" | "epuck"`` (default ``"world"``), such as
        ``sim.arena.arena_description()``. Entities in the ``epuck`` frame (the
        robot's body: its size comes from here) move with the robot's pose on
        ``/tf`` and are drawn only in episodes whose steps carry a pose. Logged on
        ``/arena`` at the first recorded step of every recorded episode, so that it
        is there after any seek.
    action_names : sequence of str, optional
        Names of the actions by index, stored in the ``"recording"`` metadata
        record and used on ``/agent/step`` when a step event has no name.
    n_codewords : int, optional
        ``|T|``, to show the word ``n_codewords`` as ``EMPTY`` on ``/camera/foa``
        (no keypoint in the FOA). Defaults to ``config["n_codewords"]`` when present;
        without either, words are shown as their numbers only.
    jpeg_quality : int, default 80
        JPEG quality (1-100) of ``/camera/image``.
    image_format : {"jpeg", "png", "none"}, default "jpeg"
        How ``/camera/image`` is encoded: JPEG at ``jpeg_quality``, lossless PNG
        (several times larger), or not at all (``"none"``: the recorded decisions keep
        their FOAs, pose, IR and numbers, without the camera image). Bytes per decision
        for each choice: docs/foxglove.md, 'How large a log gets'.
    allow_overwrite : bool, default False
        Replace an existing file at ``path``.

    Notes
    -----
    One ``foxglove.Context`` per recorder keeps its channels apart from any
    other recorder or live server in the process. Images are encoded by a
    background thread, so ``/camera/image`` messages may sit later in the
    file than the other messages of their step; their ``log_time`` is the
    step's all the same, and readers order by it. An error in that thread is
    raised by the next call of the recorder. The thread reads the step's
    image after ``on_step`` returns, so the image must not be changed
    afterwards (Gymnasium environments return new arrays at every step).
    Numpy values are cast to
    Python types and NaN/inf become JSON ``null``. Tuples in a tree become
    JSON arrays, so the tree read back equals ``json.loads(json.dumps(tree))``.
    """

    def __init__(
        self,
        path: str | Path,
        config: Mapping[str, Any] | Any | None = None,
        log_every: int = 1,
        arena: list[dict] | None = None,
        action_names: Sequence[str] | None = None,
        *,
        n_codewords: int | None = None,
        jpeg_quality: int = 80,
        image_format: str = "jpeg",
        allow_overwrite: bool = False,
    ) -> None:
        if (
            isinstance(log_every, bool)
            or not isinstance(log_every, int | np.integer)
            or log_every < 0
        ):
            raise ValueError(
                f"log_every must be an int >= 0 (0 records metrics only), got {log_every!r}"
            )
        if not isinstance(jpeg_quality, int | np.integer) or not 1 <= jpeg_quality <= 100:
            raise ValueError(f"jpeg_quality must be an int in 1..100, got {jpeg_quality!r}")
        if image_format not in IMAGE_FORMATS:
            raise ValueError(f"image_format must be one of {IMAGE_FORMATS}, got {image_format!r}")
        config = _config_dict(config)
        if n_codewords is None and config.get("n_codewords") is not None:
            n_codewords = config["n_codewords"]
        if n_codewords is not None and (
            isinstance(n_codewords, bool)
            or not isinstance(n_codewords, int | np.integer)
            or n_codewords < 1
        ):
            raise ValueError(f"n_codewords must be a positive int or None, got {n_codewords!r}")

        self.path = Path(path)
        self.log_every = int(log_every)
        self.n_codewords = None if n_codewords is None else int(n_codewords)
        self.action_names = None if action_names is None else tuple(str(a) for a in action_names)
        self.arena = [_validated_arena_entity(entity, i) for i, entity in enumerate(arena or [])]
        self.image_format = image_format
        self._encode_params = (
            [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)] if image_format == "jpeg" else []
        )
        self._scene_episode: int | None = None
        # phase -> [decisions of its episodes ended so far, of those the decisions of episodes
        # recorded in full]; a phase end counts its phase's and the earlier ones', so that an
        # end sent late (a policy phase's, after the next fit) counts no later phase's episodes
        self._phase_decisions: dict[int, list[int]] = {}
        self._closed = False
        self._last_flush = time.monotonic()
        # Images waiting for the encoder thread; bounded so that a slow encoder slows the learner
        # down instead of filling the memory.
        self._pending: queue.Queue = queue.Queue(maxsize=_PENDING_IMAGES)
        self._encoder_error: BaseException | None = None
        self._encoder: threading.Thread | None = None

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._context = foxglove.Context()
        self._writer = foxglove.open_mcap(
            self.path,
            allow_overwrite=allow_overwrite,
            context=self._context,
            # zstd: even the tiny chunks of the per-episode flushes shrink (LZ4 made
            # them grow); compression_threads=0: no worker threads beside the learner.
            writer_options=MCAPWriteOptions(
                compression=MCAPCompression.Zstd, compression_threads=0
            ),
        )
        try:
            context = self._context
            self._image = CompressedImageChannel(IMAGE_TOPIC, context=context)
            self._foa = ImageAnnotationsChannel(FOA_TOPIC, context=context)
            self._tf = FrameTransformChannel(TF_TOPIC, context=context)
            self._scene = SceneUpdateChannel(ARENA_TOPIC, context=context)
            self._tree_picture = CompressedImageChannel(TREE_PICTURE_TOPIC, context=context)
            self._json = {
                topic: foxglove.Channel(topic, schema=schema, context=context)
                for topic, schema in JSON_SCHEMAS.items()
            }
            self._writer.write_metadata(
                CONFIG_METADATA,
                {str(key): _metadata_value(value) for key, value in config.items()},
            )
            self._writer.write_metadata(
                RECORDING_METADATA,
                {
                    "log_every": str(self.log_every),
                    "image_format": self.image_format,
                    "n_codewords": json.dumps(self.n_codewords),
                    "action_names": json.dumps(self.action_names),
                },
            )
            self._encoder = threading.Thread(
                target=self._encode_images, name=f"jpeg encoder of {self.path.name}", daemon=True
            )
            self._encoder.start()
            # A recorder never closed (a script without ``with``) still gets its footer at exit.
            atexit.register(self.close)
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------ lifecycle

    def __enter__(self) -> McapRecorder:
        return self

    def __exit__(self, exc_type, exc_value, traceback) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called."""
        return self._closed

    def close(self) -> None:
        """Log the pending images, write the summary and footer and close the file.

        Calling it again does nothing. Raises the encoder thread's error, if
        any, once the file is closed.
        """
        if self._closed:
            return
        self._closed = True
        atexit.unregister(self.close)
        try:
            if self._encoder is not None:
                self._pending.put(None)
                self._encoder.join()
        finally:
            self._writer.close()
        self._raise_encoder_error()

    def flush(self) -> None:
        """Log the pending images, finish the open chunk and write it to the file.

        Done at every phase end, at the end of every episode recorded in full, and
        for metrics-only episode ends at least every ``_METRICS_FLUSH_SECONDS``.
        """
        self._check_open()
        self._pending.join()
        self._raise_encoder_error()
        self._writer.flush()
        self._last_flush = time.monotonic()

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(
                f"the recorder of {str(self.path)!r} is closed; "
                "create a new McapRecorder to record more"
            )
        self._raise_encoder_error()

    def _raise_encoder_error(self) -> None:
        error, self._encoder_error = self._encoder_error, None
        if error is not None:
            raise RuntimeError(f"recording images to {str(self.path)!r} failed: {error}") from error

    def _encode_images(self) -> None:
        """The encoder thread: encode and log queued images until a None arrives."""
        while True:
            item = self._pending.get()
            try:
                if item is None:
                    return
                if self._encoder_error is None:
                    time_ns, stamp, image = item
                    self._image.log(
                        CompressedImage(
                            timestamp=stamp,
                            frame_id=CAMERA_FRAME,
                            data=self._encode(image),
                            format=self.image_format,
                        ),
                        log_time=time_ns,
                    )
            except BaseException as error:  # handed to the learner's thread
                self._encoder_error = error
            finally:
                self._pending.task_done()

    # ------------------------------------------------------------ callbacks

    def wants_full_episode(self, episode: int) -> bool:
        """True for every ``log_every``-th episode (``episode % log_every == 0``); never when 0."""
        return self.log_every > 0 and episode % self.log_every == 0

    def on_step(self, event: StepEvent) -> None:
        """Log the image, its scanpath, the pose, the IR readings and the step's numbers."""
        self._check_open()
        if not self.wants_full_episode(event.episode):
            return
        time_ns = int(event.time_ns)
        stamp = _timestamp(time_ns)
        pose = event.info.get("pose")
        if event.episode != self._scene_episode:
            self._scene_episode = event.episode
            self._log_scene(time_ns, stamp, with_robot=pose is not None)

        if self.image_format != "none":
            self._pending.put((time_ns, stamp, _checked_image(event.image)))
        self._foa.log(self._annotations(event, stamp), log_time=time_ns)
        if pose is not None:
            self._tf.log(_robot_transform(pose, stamp), log_time=time_ns)
        ir = event.info.get("ir")
        if ir is not None:
            self._log_json(IR_TOPIC, {"values": [_finite(v) for v in np.ravel(ir)]}, time_ns)

        action_name = event.action_name
        if not action_name and self.action_names is not None:
            action_name = self.action_names[int(event.action)]
        # Cast field by field: this runs at every step, the generic to_jsonable is slower.
        step = {
            "episode": int(event.episode),
            "step": int(event.step),
            "phase": int(event.phase),
            "phase_kind": str(event.phase_kind),
            "state": int(event.state),
            "action": int(event.action),
            "action_name": str(action_name),
            "reward": _finite(event.reward),
            "td_error": _finite(event.td_error),
            "terminated": bool(event.terminated),
            "truncated": bool(event.truncated),
        }
        if "cell" in event.info:
            step["cell"] = to_jsonable(event.info["cell"])
        self._log_json(STEP_TOPIC, step, time_ns)

    def on_episode_end(self, event: EpisodeEvent) -> None:
        """Log the episode's length, return and success; flush if it was recorded in full.

        The end of an episode whose decisions were not recorded (``log_every``) is a
        single small message: such ends are flushed together, at least every
        ``_METRICS_FLUSH_SECONDS``, instead of one tiny chunk each.
        """
        self._check_open()
        counts = self._phase_decisions.setdefault(int(event.phase), [0, 0])
        counts[0] += int(event.steps)
        if self.wants_full_episode(event.episode):
            counts[1] += int(event.steps)
        self._log_json(
            EPISODE_TOPIC,
            to_jsonable(
                {
                    "episode": event.episode,
                    "phase": event.phase,
                    "phase_kind": event.phase_kind,
                    "steps": event.steps,
                    "return": event.episode_return,
                    "success": event.success,
                }
            ),
            int(event.time_ns),
        )
        if (
            self.wants_full_episode(event.episode)
            or time.monotonic() - self._last_flush >= _METRICS_FLUSH_SECONDS
        ):
            self.flush()

    def on_tree_change(self, time_ns: int, tree: dict) -> None:
        """Log the tree's JSON form as the message itself (not wrapped)."""
        self._check_open()
        if not isinstance(tree, Mapping):
            raise TypeError(
                f"tree must be the dict of SaccadeTree.to_dict(), got {type(tree).__name__}"
            )
        self._log_json(TREE_TOPIC, to_jsonable(tree), int(time_ns))

    def on_tree_picture(self, time_ns: int, png: bytes) -> None:
        """Log a picture of the tree (``tree.png``'s bytes, experiments/plots.py) for Foxglove's
        Image panel, which shows it where its Raw Message panel shows the JSON snapshot only as
        numbers; not a learner event: a training command sends it once, for the kept tree."""
        self._check_open()
        if not bytes(png).startswith(b"\x89PNG\r\n\x1a\n"):
            raise ValueError("the tree picture must be the bytes of a PNG file")
        self._tree_picture.log(
            CompressedImage(timestamp=_timestamp(int(time_ns)), frame_id=TREE_FRAME, data=bytes(png),
                            format="png"),
            log_time=int(time_ns),
        )

    def on_phase_end(self, event: PhaseEvent) -> None:
        """Log the phase's measures (docs/algorithm.md, 'Measures') with the run's memory and
        this log's size so far (docs/reliability.md, 'A long run'), then flush."""
        self._check_open()
        self.flush()  # so that log_bytes counts everything before this message
        earlier = [counts for phase, counts in self._phase_decisions.items() if phase <= event.phase]
        decisions, recorded = sum(c[0] for c in earlier), sum(c[1] for c in earlier)
        self._log_json(
            PHASE_TOPIC,
            to_jsonable(
                {
                    "rss_bytes": resident_bytes(os.getpid()),
                    "workers_rss_bytes": sum(resident_bytes(pid) for pid in child_pids()),
                    "log_bytes": self.path.stat().st_size,
                    "decisions": decisions,
                    "recorded_decisions": recorded,
                    "phase": event.phase,
                    "phase_kind": event.phase_kind,
                    "n_states": event.n_states,
                    "avg_depth": event.avg_depth,
                    "mean_return": event.mean_return,
                    "success_rate": event.success_rate,
                    "n_aliased": event.n_aliased,
                    "n_splits": event.n_splits,
                    "greedy_success": event.greedy_success,
                    "memory_items": event.memory_items,
                }
            ),
            int(event.time_ns),
        )
        self.flush()

    # ------------------------------------------------------------ messages

    def _log_json(self, topic: str, message: dict, time_ns: int) -> None:
        """Log a message already made of plain JSON values (see :func:`to_jsonable`)."""
        data = json.dumps(message, allow_nan=False, separators=(",", ":"))
        self._json[topic].log(data.encode("utf-8"), log_time=time_ns)

    def _encode(self, image: np.ndarray) -> bytes:
        if image.ndim == 3:
            image = cv2.cvtColor(image, cv2.COLOR_RGB2BGR)  # cv2 encodes BGR
        ok, buffer = cv2.imencode(f".{self.image_format}", image, self._encode_params)
        if not ok:
            raise RuntimeError(
                f"OpenCV could not {self.image_format}-encode an image of shape {image.shape}"
            )
        return buffer.tobytes()

    def _word_label(self, word: int) -> str:
        if self.n_codewords is not None and word == self.n_codewords:
            return EMPTY_LABEL
        return str(word)

    def _annotations(self, event: StepEvent, stamp: Timestamp) -> ImageAnnotations:
        """Circles of diameter 2r at the FOAs, the scanpath as a line strip, the words as text."""
        if len(event.words) != len(event.scanpath):
            raise ValueError(
                f"a step needs one word per FOA, got {len(event.words)} words for "
                f"{len(event.scanpath)} FOAs at episode {event.episode} step {event.step}"
            )
        radius = float(event.radius)
        # Foxglove messages expose no getters: keep the coordinates as floats too.
        xy = [
            (float(x) + PIXEL_CENTRE_OFFSET, float(y) + PIXEL_CENTRE_OFFSET)
            for x, y in event.scanpath
        ]
        centres = [Point2(x=x, y=y) for x, y in xy]
        circles = [
            CircleAnnotation(
                timestamp=stamp,
                position=centre,
                diameter=2.0 * radius,
                thickness=2.0,
                outline_color=_FOA_COLOR,
            )
            for centre in centres
        ]
        # Always sent, even for a single FOA, so the overlay never keeps a stale path.
        scanpath = PointsAnnotation(
            timestamp=stamp,
            type=PointsAnnotationType.LineStrip,
            points=centres,
            outline_color=_SCANPATH_COLOR,
            thickness=1.5,
        )
        texts = [
            TextAnnotation(
                timestamp=stamp,
                position=Point2(x=x + radius, y=y - radius),
                text=self._word_label(int(word)),
                font_size=12.0,
                text_color=_TEXT_COLOR,
                background_color=_TEXT_BACKGROUND,
            )
            for (x, y), word in zip(xy, event.words, strict=True)
        ]
        return ImageAnnotations(timestamp=stamp, circles=circles, points=[scanpath], texts=texts)

    def _log_scene(self, time_ns: int, stamp: Timestamp, with_robot: bool) -> None:
        entities = [
            _arena_entity(entity, stamp)
            for entity in self.arena
            if with_robot or entity["frame"] == WORLD_FRAME
        ]
        if entities:
            self._scene.log(SceneUpdate(entities=entities), log_time=time_ns)


# ---------------------------------------------------------------- helpers


def _checked_image(image: Any) -> np.ndarray:
    image = np.asarray(image)
    if image.dtype != np.uint8 or not (
        image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)
    ):
        raise ValueError(
            f"step images must be uint8 H x W x 3 (RGB) or H x W, got {image.dtype} {image.shape}"
        )
    return image


def _timestamp(time_ns: int) -> Timestamp:
    seconds, nanoseconds = divmod(int(time_ns), 1_000_000_000)
    return Timestamp(seconds, nanoseconds)


def _yaw_quaternion(yaw: float) -> Quaternion:
    # A rotation about z; w is passed explicitly (Quaternion defaults to w = 0, docs/foxglove.md).
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def _robot_transform(pose: Any, stamp: Timestamp) -> FrameTransform:
    x, y, yaw = (float(v) for v in np.ravel(pose)[:3])
    return FrameTransform(
        timestamp=stamp,
        parent_frame_id=WORLD_FRAME,
        child_frame_id=ROBOT_FRAME,
        translation=Vector3(x=x, y=y, z=0.0),
        rotation=_yaw_quaternion(yaw),
    )


def _validated_arena_entity(entity: Any, index: int) -> dict:
    if not isinstance(entity, Mapping):
        raise ValueError(f"arena[{index}] must be a dict with keys {_ARENA_KEYS}, got {entity!r}")
    missing = [key for key in _ARENA_KEYS if key not in entity]
    if missing:
        raise ValueError(f"arena[{index}] is missing {missing}; each entity needs {_ARENA_KEYS}")
    if entity["shape"] not in ARENA_SHAPES:
        raise ValueError(
            f"arena[{index}]['shape'] must be one of {ARENA_SHAPES}, got {entity['shape']!r}"
        )
    for key, length in (("position", 3), ("size", 3), ("rgba", 4)):
        if len(entity[key]) != length:
            raise ValueError(f"arena[{index}][{key!r}] needs {length} numbers, got {entity[key]!r}")
    size = [float(v) for v in entity["size"]]
    if any(v < 0 for v in size):
        raise ValueError(f"arena[{index}]['size'] must be full extents >= 0 (m), got {size!r}")
    if entity["shape"] == "plane":
        size[2] = max(size[2], _PLANE_THICKNESS)
    frame = entity.get("frame", WORLD_FRAME)
    if frame not in ARENA_FRAMES:
        raise ValueError(f"arena[{index}]['frame'] must be one of {ARENA_FRAMES}, got {frame!r}")
    return {
        "name": str(entity["name"]),
        "shape": entity["shape"],
        "frame": frame,
        "position": [float(v) for v in entity["position"]],
        "size": size,
        "yaw": float(entity["yaw"]),
        "rgba": [float(v) for v in entity["rgba"]],
    }


def _arena_entity(entity: dict, stamp: Timestamp) -> SceneEntity:
    x, y, z = entity["position"]
    size_x, size_y, size_z = entity["size"]
    r, g, b, a = entity["rgba"]
    pose = Pose(position=Vector3(x=x, y=y, z=z), orientation=_yaw_quaternion(entity["yaw"]))
    size = Vector3(x=size_x, y=size_y, z=size_z)
    color = Color(r=r, g=g, b=b, a=a)
    if entity["shape"] == "cylinder":
        shapes = {
            "cylinders": [
                CylinderPrimitive(
                    pose=pose, size=size, bottom_scale=1.0, top_scale=1.0, color=color
                )
            ]
        }
    else:
        shapes = {"cubes": [CubePrimitive(pose=pose, size=size, color=color)]}
    return SceneEntity(
        timestamp=stamp,
        frame_id=entity["frame"],
        id=entity["name"],
        frame_locked=entity["frame"] != WORLD_FRAME,  # moves with its frame on /tf
        **shapes,
    )


def _config_dict(config: Any) -> dict:
    if config is None:
        return {}
    if dataclasses.is_dataclass(config) and not isinstance(config, type):
        return dataclasses.asdict(config)
    if isinstance(config, Mapping):
        return dict(config)
    raise TypeError(
        f"config must be a dict, a dataclass instance or None, got {type(config).__name__}"
    )


def _metadata_value(value: Any) -> str:
    """MCAP metadata holds strings: strings as they are, anything else as JSON."""
    if isinstance(value, str):
        return value
    return json.dumps(to_jsonable(value), allow_nan=False)


def _finite(value: Any) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None
