"""Redraw a saved model's tree: ``tree.png`` and ``tree.html`` with other cut-offs.

A training run draws both with the defaults (experiments/plots.py): at most
``--max-boxes`` boxes in the picture's bottom row, the most visited nodes opened first
and every other subtree folded into one box (its test, leaves, visits and best
action). This command draws them again from the run's ``model.json`` (or any
``checkpoint.json`` / ``best.json``), e.g. wider, or cut at a depth. An e-puck model's
test nodes get their camera frames from short greedy episodes on its training task
(``config.json`` beside it, in its room if it learned in a changed one, as train_epuck.py
draws them; ``--no-frames``: none, and no MuJoCo render); other models' tests are drawn
without frames. A model that learned on from another (``train_epuck.py --from``) is drawn
with what grew since outlined in purple (``--before``: since another model).

Examples
--------
    python scripts/draw_tree.py runs/e1/model.json                       # into runs/e1/
    python scripts/draw_tree.py runs/e1/model.json --max-boxes 20 --depth 3 --out /tmp/tree
    python scripts/draw_tree.py runs/e1_nw/model.json --before runs/e1/model.json
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from experiments.epuck import training_task
from experiments.plots import MAX_BOXES, camera_episodes, draw_tree_pictures
from experiments.runkit import refuse
from learner import SaccadeTreeAgent
from sim.epuck import ACTION_NAMES as EPUCK_ACTIONS


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="Redraw a saved model's tree.png (folded) and tree.html (the whole tree).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=__doc__.split("Examples")[1],
    )
    parser.add_argument("model", type=Path, metavar="MODEL.json", help="a saved model (model.json)")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="folder for tree.png and tree.html, made if missing (default: the model's)",
    )
    parser.add_argument(
        "--max-boxes",
        type=int,
        default=MAX_BOXES,
        help=f"leaves and folded subtrees in the picture's bottom row at most (default: {MAX_BOXES})",
    )
    parser.add_argument(
        "--depth", type=int, default=None, help="fold every subtree below this depth (default: none)"
    )
    parser.add_argument(
        "--before", type=Path, default=None, metavar="MODEL.json",
        help="outline what grew since this model (default: the model the run learned on from, if any)",
    )
    parser.add_argument(
        "--no-frames", action="store_true",
        help="draw an e-puck model's tests without camera frames (renders nothing)",
    )
    args = parser.parse_args(argv)
    if args.max_boxes < 1:
        refuse(f"--max-boxes must be >= 1, got {args.max_boxes}")
    if args.depth is not None and args.depth < 0:
        refuse(f"--depth must be >= 0, got {args.depth}")
    out = args.out or args.model.parent
    if out.exists() and not out.is_dir():
        refuse(f"--out {out} is a file; give a folder")
    run = run_config(args.model)
    before = args.before or (Path(run["from"]["model"]) if run.get("from") else None)
    try:
        agent = SaccadeTreeAgent.load(args.model)
        before = None if before is None else SaccadeTreeAgent.load(before).tree_
        out.mkdir(parents=True, exist_ok=True)
    except (OSError, ValueError) as error:
        refuse(error)
    if not os.access(out, os.W_OK):
        refuse(f"--out {out} is not writable; choose another folder")
    episodes = () if args.no_frames else epuck_episodes(agent, args.model, run.get("room", {}))
    png, page = draw_tree_pictures(agent, out, max_boxes=args.max_boxes, max_depth=args.depth,
                                   episodes=episodes, before=before)
    print(f"{png}\n{page} ({len(agent.tree_.nodes)} nodes, {agent.tree_.n_leaves} leaves)")
    return 0


def run_config(model: Path) -> dict:
    """The ``config.json`` beside the model, or ``{}`` where there is none or it is unreadable
    (then the model is drawn on the default task, in the training room)."""
    try:
        config = json.loads((model.parent / "config.json").read_text())
    except (OSError, ValueError):
        return {}
    return config if isinstance(config, dict) else {}


def epuck_episodes(agent, model: Path, room: dict) -> list:
    """:func:`experiments.plots.camera_episodes` on the e-puck task the model was trained on,
    in the room it learned in, for an e-puck model (its actions are the e-puck's); none for
    any other."""
    if tuple(agent.action_names_) != EPUCK_ACTIONS:
        return []
    env = training_task(model).make_env(**room)
    try:
        return camera_episodes(agent, env)
    finally:
        env.close()
