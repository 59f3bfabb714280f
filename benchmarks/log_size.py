"""How large a run's MCAP log gets: bytes per decision for each choice of the recorder flags.

One e-puck learning run (``scripts/train_epuck.py``'s agent and task, its flags given
here) is recorded by several :class:`recording.McapRecorder` at once, one per row of
:data:`VARIANTS`, so every log holds the same decisions and only the flags differ. Each
log's size is divided by the run's decisions (every learning step; the held-out
evaluation is not logged). docs/foxglove.md, 'How large a log gets', has the table.

    python -m benchmarks.log_size                                          # the measured run
    python -m benchmarks.log_size --max-episodes 4 --max-iterations 1      # smoke run
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from experiments.epuck import EpuckTask
from experiments.train_epuck import build_parser
from experiments.training import TrainingRun
from recording import McapRecorder
from sim.arena import arena_description
from sim.epuck import ACTION_NAMES

VARIANTS = {
    "defaults (--log-every 10)": {"log_every": 10},
    "--log-every 1": {"log_every": 1},
    "--log-every 50": {"log_every": 50},
    "--log-every 1 --log-jpeg-quality 50": {"log_every": 1, "jpeg_quality": 50},
    "--log-every 1 --log-jpeg-quality 30": {"log_every": 1, "jpeg_quality": 30},
    "--log-every 1 --log-image-format png": {"log_every": 1, "image_format": "png"},
    "--log-every 1 --log-image-format none": {"log_every": 1, "image_format": "none"},
    "--log-every 0 (metrics only)": {"log_every": 0},
}
"""Row name (the train_epuck flags) -> the recorder's arguments."""


def measure(train_flags: list[str], folder: Path) -> list[dict]:
    """Learn once with a recorder per variant; each log's bytes, per decision and per
    recorded decision."""
    training = TrainingRun(build_parser(), EpuckTask, "epuck", [*train_flags, "--out", str(folder), "--no-log"])
    recorders = {
        name: McapRecorder(
            folder / f"log{index}.mcap",
            config=training.flat_settings(),
            arena=arena_description(),
            action_names=ACTION_NAMES,
            **settings,
        )
        for index, (name, settings) in enumerate(VARIANTS.items())
    }
    try:
        training.agent.learn(training.env, callbacks=list(recorders.values()))
    finally:
        for recorder in recorders.values():
            recorder.close()
    curve = training.agent.curve_
    decisions = sum(record["steps"] for record in curve)
    rows = []
    for name, recorder in recorders.items():
        size = recorder.path.stat().st_size
        # The episodes this recorder logged in full, and their decisions.
        episodes = training.agent.episode_index_
        recorded = sum(recorder.wants_full_episode(episode) for episode in range(episodes))
        rows.append({"flags": name, "bytes": size, "decisions": decisions, "episodes": episodes,
                     "recorded_episodes": recorded, "bytes_per_decision": size / decisions})
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--max-episodes", default="20")
    parser.add_argument("--max-iterations", default="2")
    parser.add_argument("--seed", default="0")
    args = parser.parse_args(argv)
    # One process: every decision goes through the recorders in this process.
    flags = ["--max-episodes", args.max_episodes, "--max-iterations", args.max_iterations, "--seed", args.seed,
             "--workers", "1", "--quiet"]
    with tempfile.TemporaryDirectory() as folder:
        rows = measure(flags, Path(folder))
    print(f"train_epuck {' '.join(flags)}: {rows[0]['decisions']} decisions in {rows[0]['episodes']} episodes")
    print(f"| {'recorder flags':<40} | episodes in full | log (MB) | bytes/decision |")
    for row in rows:
        print(f"| {row['flags']:<40} | {row['recorded_episodes']:>16} | {row['bytes'] / 1e6:8.2f} | "
              f"{row['bytes_per_decision']:14.0f} |")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
