#!/usr/bin/env python
"""The main job: an e-puck learns with Saccade-Tree to reach the goal box (paper Fig. 8).

Headless; MuJoCo renders offscreen through EGL (or OSMesa). On its defaults (teacher and
student: values from an extra-trees ensemble, one saccade tree extracted to act;
docs/epuck.md, 'Result') it runs on 2 cores, with two worker processes, in about 6
minutes (docs/epuck.md, 'Result'), evaluating the greedy policy from 100 validation
starts after every policy phase (a learning curve: with the defaults they choose nothing),
then evaluates the model from 200 held-out start poses beside a random policy and the
teacher's own greedy policy, and reports the FOAs the tree reads a decision. The run folder
holds config.json, checkpoint.json (after every iteration), model.json (the last phase's
model; with --keep-best the best policy phase's on the validation starts, best.json that
model so far and final_model.json the last phase's), summary.json, tree.png (the tree's
top, folded), tree.html
(the whole tree to explore in a browser; both show each test's FOA on a camera frame from
12 short greedy episodes), scanpaths.png, learning_curve.png and log.mcap;
the summary prints and stores the log's size (docs/foxglove.md, 'How large a log gets').

In a changed room (docs/variations.md): ``--variant NAME`` or the room flags learn there
from scratch; with ``--from RUN/model.json`` too, learning goes on from that trained model
(its codebook, tree, values and generator, and its run's kept experience,
``experience.json``, which every run writes beside its model), as the paper's section III.D
relearns: the run's steps, curve and timeline are its own, the validation starts are
evaluated in the changed room before the first phase too (the curve's point at 0 steps),
the summary gives the success in the training room after relearning beside the changed
room's, and tree.png / tree.html outline in purple what grew since the model it started
from and count the leaves kept and the subtrees pruned and grown.

    python scripts/train_epuck.py                          # defaults
    python scripts/train_epuck.py --out runs/e1 --resume   # continue an interrupted run
    python scripts/train_epuck.py --max-episodes 4 --max-iterations 2 --eval-starts 3   # CI-sized
    python scripts/train_epuck.py --from runs/e1/model.json --variant GoalNorthWest --out runs/e1_nw
"""

from __future__ import annotations

import argparse
import json
import resource
import time
from pathlib import Path

import cv2
import numpy as np

from experiments import runkit
from experiments.epuck import EPUCK_AGENT_DEFAULTS, EpuckTask, evaluate, rates
from experiments.plots import camera_episodes, draw_tree_pictures, plot_learning_curve
from experiments.rooms import add_room_arguments, describe_room, room_options, variations_table
from experiments.training import TrainingRun
from learner import SaccadeTreeAgent
from learner.jsonable import write_atomically
from learner.pool import usable_cores
from learner.teacher import TeacherPolicy
from learner.tree import tree_changes
from sim.arena import ArenaVariation, arena_description
from sim.epuck import ACTION_NAMES


def scanpath_picture(agent, env, path: Path, n_images: int = 6, seed: int = 7) -> Path:
    """Camera images from random poses with the scanpath the agent took drawn on them."""
    tiles = []
    for index in range(n_images):
        observation, _ = env.reset(seed=seed + index)
        agent.begin_episode()
        traversal, action = agent.decide(observation)
        image = cv2.cvtColor(observation["image"], cv2.COLOR_RGB2BGR)
        points = traversal.scanpath
        for i, (x, y) in enumerate(points):
            cv2.circle(image, (x, y), agent.config.radius, (0, 255, 255), 1)
            cv2.putText(
                image,
                str(traversal.words[i]),
                (x + 4, y - 4),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.35,
                (0, 255, 255),
                1,
            )
        if len(points) > 1:
            cv2.polylines(image, [np.array(points, np.int32)], False, (0, 200, 255), 1)
        label = f"state {traversal.leaf}: {agent.action_names_[action]}"
        cv2.putText(image, label, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1)
        tiles.append(image)
    rows = [np.hstack(tiles[i : i + 3]) for i in range(0, len(tiles), 3)]
    cv2.imwrite(str(path), np.vstack(rows))
    return path


def save_best(agent, path: Path, success: float) -> None:
    """The model at the end of a policy phase, with its validation success and phase index."""
    data = {**agent.to_dict(memories=False), "validation_success": success, "kept_phase": agent.phase_index_}
    write_atomically(path, json.dumps(data))  # a kill mid-write leaves the previous best


def best_score(path: Path) -> float:
    return float(json.loads(path.read_text())["validation_success"])


def keep_the_better(agent, best_file: Path, env, task: EpuckTask, pool=None):
    """The final (pruned) model, or the best policy phase's model, pruned, if it did better
    on the validation starts: ``(model, its phase, the final model's validation success)``.
    Both are compared as they are kept, pruned: the best snapshot is scored again after its
    pruning (:meth:`learner.agent.SaccadeTreeAgent.post_prune`) on the same starts."""
    final = rates(agent, env, task.phase_eval_starts, task.phase_eval_seed, pool)["success_rate"]
    data = json.loads(best_file.read_text())
    best, kept_phase = SaccadeTreeAgent.from_dict(data), data["kept_phase"]
    if best.config.prune:
        best.post_prune()
    best.call_iteration_, best.curve_ = None, agent.curve_
    score = rates(best, env, task.phase_eval_starts, task.phase_eval_seed, pool)["success_rate"]
    if score <= final:
        return agent, agent.curve_[-1]["phase"], final
    return best, kept_phase, final


def interval(bounds) -> str:
    return f"[{bounds[0]:.0%}, {bounds[1]:.0%}]"


def peak_memory() -> dict:
    """The largest resident memory of this process and of any of its finished children (the
    workers), in bytes (docs/reliability.md, 'A long run')."""
    return {
        "peak_rss_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
        "peak_worker_rss_bytes": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024,
    }


def build_parser() -> argparse.ArgumentParser:
    # The main job uses every core this process may run on (docs/performance.md, 'Workers').
    defaults = {**EPUCK_AGENT_DEFAULTS, "workers": usable_cores()}
    parser = runkit.training_parser(__doc__ + "\n" + variations_table(), EpuckTask, defaults, "e-puck")
    parser.add_argument(
        "--from", dest="from_model", type=Path, default=None, metavar="MODEL",
        help="learn on from this trained model (a run's model.json), in the room the room flags "
        "give; only --max-iterations, --max-episodes, --workers and --teacher-jobs may change",
    )
    parser.add_argument(
        "--forget-experience", action="store_true",
        help="with --from: start the kept experience empty (learn on from the tree, values and "
        "codebook only), not from the experience.json beside the model",
    )
    add_room_arguments(parser)
    return parser


def main(argv=None) -> dict:
    training = TrainingRun(build_parser(), EpuckTask, "epuck", argv, room_of=room_options)
    args, task, env, agent, run = training.args, training.task, training.env, training.agent, training.run
    room, origin = training.room, training.origin
    if training.resumed:
        print(f"resuming {run.path}: {agent.tree_.n_leaves} states, {len(agent.curve_)} phases done")
    if room:
        print(f"room: {describe_room(args.variant, room)}")
    recorder = training.make_recorder(
        arena=arena_description(task.walls, ArenaVariation(**room)), action_names=ACTION_NAMES
    )
    checkpoint = run.file("checkpoint.json")
    started = time.perf_counter()

    best_file = run.file("best.json")  # the best policy phase's model so far, kept across --resume
    if not args.resume:
        best_file.unlink(missing_ok=True)

    validation_steps = 0  # env steps of the validation rollouts: they choose a model only with keep_best

    def phase_success(learning_agent) -> float:
        nonlocal validation_steps
        found = rates(learning_agent, env, task.phase_eval_starts, task.phase_eval_seed, training.pool)
        validation_steps += found["steps"]
        success = found["success_rate"]
        if task.keep_best and (not best_file.exists() or success >= best_score(best_file)):
            save_best(learning_agent, best_file, success)
        return success

    before = None if origin is None else SaccadeTreeAgent.load(origin["model"]).tree_
    if origin is not None and "validation_success" not in origin and task.phase_eval_starts:
        # where relearning starts: the model's success in this room (the curve at 0 steps)
        origin["validation_success"] = rates(
            agent, env, task.phase_eval_starts, task.phase_eval_seed, training.worker_pool()
        )["success_rate"]
        training.write_config()
        print(f"from {origin['model']}: {origin['validation_success']:.0%} of the validation starts "
              f"in this room before relearning; {origin['experience_decisions']} decisions of kept experience")
    try:
        training.learn(not args.quiet, phase_success if task.phase_eval_starts else None)
        training.save_experience()
        training_seconds = training.elapsed()
        training_empty_fraction = agent.perception_cost()["empty_fraction"]  # this process's reads
        final = agent
        kept_phase = final_phase = agent.curve_[-1]["phase"] if agent.curve_ else None
        final_validation = None
        if task.keep_best and task.phase_eval_starts and best_file.exists():
            agent, kept_phase, final_validation = keep_the_better(agent, best_file, env, task, training.pool)
            if recorder is not None and agent is not final:  # the log ends with the kept tree
                recorder.on_tree_change(final.clock_ns_, agent.tree_.to_dict())
        agent.save(run.file("model.json"))
        agent.save(checkpoint)
        final_file = "model.json"
        if final is not agent:  # the last phase's model too, to evaluate or audit it
            final_file = "final_model.json"
            final.save(run.file(final_file))
        # the kept tree with frames of the images it meets, drawn into the log too (docs/foxglove.md)
        tree_png, _ = draw_tree_pictures(agent, run.path, episodes=camera_episodes(agent, env),
                                         before=before)
        if recorder is not None:
            recorder.on_tree_picture(final.clock_ns_, tree_png.read_bytes())
    finally:
        if recorder is not None:
            recorder.close()
    try:  # the kept model and, where it is another, the final one, on the held-out starts
        evaluation = evaluate(agent, task.eval_starts, task.eval_seed, env, training.pool)
        final_rates = (evaluation if final is agent
                       else rates(final, env, task.eval_starts, task.eval_seed, training.pool))
        teacher = getattr(final.growth, "teacher_", None)  # the values' own greedy policy
        teacher_rates = None if teacher is None else rates(
            TeacherPolicy(final, teacher), env, task.eval_starts, task.eval_seed, training.pool
        )
        training_room = None if not room else rates(  # what a relearning kept of the old room
            agent, task.make_env(), task.eval_starts, task.eval_seed
        )
    finally:
        training.close()
    decisions = training.decisions(agent)
    summary = {
        **agent.summary(),
        "success_rate": evaluation["success_rate"],
        "success_interval_95": evaluation["success_interval_95"],
        "collision_rate": evaluation["collision_rate"],
        "mean_steps_to_goal": evaluation["mean_steps_to_goal"],
        "random_success_rate": evaluation["random"]["success_rate"],
        "random_collision_rate": evaluation["random"]["collision_rate"],
        "eval_starts": task.eval_starts,
        "eval_seed": task.eval_seed,
        "training_seconds": training_seconds,
        "wall_seconds": training_seconds,
        "decisions": decisions,
        "validation_steps": validation_steps,
        # every env step the learning took: the codebook's random walk (a step an image),
        # the phases' decisions and, where they chose the kept model, the validation rollouts
        # (a run learning on from a model reuses its codebook: no walk)
        "env_steps": ((agent.config.codebook_images if origin is None else 0) + decisions
                      + (validation_steps if task.keep_best else 0)),
        "foas_per_decision": evaluation.get("foas_per_decision"),
        "image_foas_per_decision": evaluation.get("image_foas_per_decision"),
        "past_foas_per_decision": evaluation.get("past_foas_per_decision"),
        "teacher_success_rate": None if teacher_rates is None else teacher_rates["success_rate"],
        "teacher_success_interval_95": (
            None if teacher_rates is None else teacher_rates["success_interval_95"]
        ),
        "kept_phase": kept_phase,
        "kept_validation_success": next(
            (r["greedy_success"] for r in agent.curve_ if r["phase"] == kept_phase), None
        ),
        "final_model": {
            "file": final_file,
            "phase": final_phase,
            "validation_success": final_validation,
            "success_rate": final_rates["success_rate"],
            "success_interval_95": final_rates["success_interval_95"],
        },
        "workers": agent.config.workers,
        **peak_memory(),
        "peak_memory_items": max((r.get("memory_items") or 0 for r in agent.curve_), default=0),
        "empty_word_fraction": training_empty_fraction,
        "decisions_per_second": decisions / max(time.perf_counter() - started, 1e-9),
        "log_bytes": runkit.log_bytes(args, run),
        "log_bytes_per_decision": runkit.log_bytes(args, run) / max(decisions, 1),
        "seed": agent.config.seed,
        "variant": args.variant,
        "room": training.settings().get("room", {}),
        "training_room_success_rate": None if training_room is None else training_room["success_rate"],
        "from": origin,
        "tree_changes": None if before is None else tree_changes(before, agent.tree_).to_dict(),
    }
    scanpath_picture(agent, env, run.file("scanpaths.png"))
    plot_learning_curve(agent.curve_[training.first_phase:], run.file("learning_curve.png"))
    runkit.write_summary(args, run, summary)
    print(
        f"states={summary['n_states']} depth={summary['avg_depth']:.2f} phases={summary['phases']} "
        f"success={summary['success_rate']:.0%} {interval(summary['success_interval_95'])} of "
        f"{task.eval_starts} starts (final model {final_rates['success_rate']:.0%}, random "
        f"{summary['random_success_rate']:.0%}) training={training_seconds / 60:.1f} min"
    )
    print(f"reads {summary['foas_per_decision']:.2f} FOAs a decision "
          f"({summary['image_foas_per_decision']:.2f} of the image, "
          f"{summary['past_foas_per_decision']:.2f} of the previous ones); "
          f"env steps {summary['env_steps']}"
          + ("" if teacher_rates is None else
             f"; the teacher's own greedy policy (reads the whole grid) {teacher_rates['success_rate']:.0%}"))
    if training_room is not None:
        print(f"in the training room after it: {training_room['success_rate']:.0%} "
              f"{interval(training_room['success_interval_95'])} of the same starts")
    if summary["tree_changes"] is not None:
        changes = summary["tree_changes"]
        print(f"against the model it learned on from: {changes['kept_leaves']} leaves kept, "
              f"{changes['pruned_subtrees']} subtrees of {changes['pruned_leaves']} leaves pruned, "
              f"{changes['regrown_subtrees']} of {changes['regrown_leaves']} grown; "
              f"{changes['tests_kept']} of its tests asked before, {changes['tests_new']} new (tree.html)")
    if summary["log_bytes"]:
        print(f"log: {summary['log_bytes'] / 1e6:.1f} MB ({summary['log_bytes_per_decision']:.0f} bytes/decision)")
    print(f"run folder: {run.path}")
    return summary


if __name__ == "__main__":
    main()
