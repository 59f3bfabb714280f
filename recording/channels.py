"""What a run log holds: topics, frames and the JSON schemas of the JSON channels.

One place names every channel, so that the recorder, the reader, the replay
script and the shipped Foxglove layout (``assets/foxglove_layout.json``) agree;
``docs/foxglove.md`` explains each one.

Foxglove-typed channels (protobuf, from ``foxglove-sdk``):

- :data:`IMAGE_TOPIC` ``foxglove.CompressedImage``: the image each decision was made on (JPEG).
- :data:`FOA_TOPIC` ``foxglove.ImageAnnotations``: the scanpath (the decision's FOAs in order) over that image.
- :data:`TF_TOPIC` ``foxglove.FrameTransform``: the robot's pose, ``world`` -> ``epuck``.
- :data:`ARENA_TOPIC` ``foxglove.SceneUpdate``: the arena's walls and boxes, and the robot body.
- :data:`TREE_PICTURE_TOPIC` ``foxglove.CompressedImage``: the kept tree's ``tree.png`` (PNG),
  once at a run's end: what the tree looks at, where the JSON snapshots give only numbers.

JSON channels, each with a JSON schema of ``"type": "object"`` (the SDK rejects
any other top-level type): :data:`STEP_TOPIC`, :data:`EPISODE_TOPIC`,
:data:`TREE_TOPIC`, :data:`PHASE_TOPIC`, :data:`IR_TOPIC`.
"""

from __future__ import annotations

IMAGE_TOPIC = "/camera/image"
FOA_TOPIC = "/camera/foa"
TF_TOPIC = "/tf"
ARENA_TOPIC = "/arena"
IR_TOPIC = "/epuck/ir"
STEP_TOPIC = "/agent/step"
EPISODE_TOPIC = "/agent/episode"
TREE_TOPIC = "/learner/tree"
TREE_PICTURE_TOPIC = "/learner/tree_picture"
PHASE_TOPIC = "/metrics/phase"

WORLD_FRAME = "world"
ROBOT_FRAME = "epuck"
CAMERA_FRAME = "camera"
TREE_FRAME = "tree"

#: Encodings of ``/camera/image`` (``"none"``: the recorded decisions without their images).
IMAGE_FORMATS = ("jpeg", "png", "none")

#: Name of the MCAP metadata record holding the run's configuration.
CONFIG_METADATA = "config"
#: Name of the MCAP metadata record describing the recording itself
#: (log_every, image_format, n_codewords, action_names).
RECORDING_METADATA = "recording"

#: Foxglove image annotations put the origin at the top-left *corner* of the
#: top-left pixel, so the centre of pixel ``(x, y)`` is ``(x + 0.5, y + 0.5)``.
#: FOA centres are pixel indices (docs/algorithm.md, 'Perception'), hence this offset on
#: ``/camera/foa`` positions.
PIXEL_CENTRE_OFFSET = 0.5

#: Text shown on ``/camera/foa`` for the word ``n_codewords`` (no keypoint in the FOA).
EMPTY_LABEL = "EMPTY"

_INTEGER = {"type": "integer"}
_NUMBER = {"type": "number"}
_NULLABLE_NUMBER = {"type": ["number", "null"]}
_BOOLEAN = {"type": "boolean"}
_STRING = {"type": "string"}


def _object_schema(title: str, properties: dict, description: str) -> dict:
    return {
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
    }


#: JSON schema of each JSON channel, by topic.
JSON_SCHEMAS: dict[str, dict] = {
    STEP_TOPIC: _object_schema(
        "saccade_tree.AgentStep",
        {
            "episode": _INTEGER,
            "step": _INTEGER,
            "phase": _INTEGER,
            "phase_kind": _STRING,
            "state": _INTEGER,
            "action": _INTEGER,
            "action_name": _STRING,
            "reward": _NUMBER,
            "td_error": _NULLABLE_NUMBER,
            "terminated": _BOOLEAN,
            "truncated": _BOOLEAN,
            "cell": {"description": "gridworld cell from the environment's info, when it has one"},
        },
        "One decision (learner.events.StepEvent); td_error is null where not computed.",
    ),
    EPISODE_TOPIC: _object_schema(
        "saccade_tree.AgentEpisode",
        {
            "episode": _INTEGER,
            "phase": _INTEGER,
            "phase_kind": _STRING,
            "steps": _INTEGER,
            "return": _NUMBER,
            "success": _BOOLEAN,
        },
        "The end of an episode (learner.events.EpisodeEvent).",
    ),
    TREE_TOPIC: {
        "title": "saccade_tree.Tree",
        "description": "The tree's JSON form (SaccadeTree.to_dict()) after a refinement or "
        "pruning.",
        "type": "object",
    },
    PHASE_TOPIC: _object_schema(
        "saccade_tree.PhaseMetrics",
        {
            "phase": _INTEGER,
            "phase_kind": _STRING,
            "n_states": _INTEGER,
            "avg_depth": _NUMBER,
            "mean_return": _NULLABLE_NUMBER,
            "success_rate": _NULLABLE_NUMBER,
            "n_aliased": _INTEGER,
            "n_splits": _INTEGER,
            "greedy_success": _NULLABLE_NUMBER,
            "memory_items": {
                "type": ["integer", "null"],
                "description": "memory items a tree-update phase's refinement judged (AgentConfig.kept_items)",
            },
            "rss_bytes": {**_INTEGER, "description": "resident memory of the learning process"},
            "workers_rss_bytes": {
                **_INTEGER, "description": "resident memory of its child processes (the workers)"
            },
            "log_bytes": {**_INTEGER, "description": "this log's size before the message"},
            "decisions": {**_INTEGER, "description": "decisions of the episodes of this phase and the earlier ones"},
            "recorded_decisions": {
                **_INTEGER,
                "description": "of those, the decisions of the episodes recorded in full (log_every)",
            },
        },
        "The end of a phase with its measures (learner.events.PhaseEvent; docs/algorithm.md, "
        "'Measures'), the run's memory and the log's size (docs/reliability.md, 'A long run').",
    ),
    IR_TOPIC: _object_schema(
        "saccade_tree.InfraredProximity",
        {"values": {"type": "array", "items": _NUMBER}},
        "The e-puck's IR proximity readings ps0..ps7 from the environment's info['ir'].",
    ),
}
