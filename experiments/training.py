"""The shared life of a training command (train_gridworld, train_coil, train_epuck).

1. Every flag, the task, the agent's settings, the env they build and the output paths
   are checked **before** any work: a problem is one line on stderr naming the value and
   the way out, exit status 2, nothing written (:func:`refuse`).
2. The run folder gets ``config.json`` (the task and the agent's settings) and, after
   every iteration of Table I, ``checkpoint.json`` and a line of ``timeline.json`` (the
   phase, the decisions so far and the training seconds then: the wall clock a learning
   curve is drawn against, kept out of the model so that a seed's model is the same on
   any machine).
3. ``--resume`` continues only an unfinished run, from its own saved settings: a run that
   holds ``summary.json`` is left untouched, and a flag that contradicts the saved
   settings is refused, naming it. A run killed and resumed ends identical to one never
   interrupted (the agent's generator and iteration count are in the checkpoint).
4. ``--from MODEL`` (where the command offers it) goes on learning from a trained model,
   in the room the command's room flags describe (docs/variations.md, 'Relearning'): its
   codebook, tree, values and generator, and the kept experience its run wrote beside it
   (``experience.json``; ``--forget-experience``: none); only how long and on how many
   workers it learns may change.
   The run's own steps, curve and timeline start at the model's last phase.

docs/reliability.md lists every bad input and fault and what happens.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import os
import time
from contextlib import nullcontext
from pathlib import Path

from experiments import runkit
from experiments.runkit import refuse
from learner import AgentConfig
from learner.fitted import Experience
from learner.foa import valid_centre_ranges
from learner.jsonable import to_jsonable
from learner.methods import agent_class
from learner.pool import WorkerPool

CONTINUING_SETTINGS = frozenset({"max_iterations", "max_episodes", "workers", "teacher_jobs"})
"""The agent's settings a run continuing a model (``--from``) may change: how long it learns
and on how many processes; the others shape what the model reads and how it learns."""

EXPERIENCE_FILE = "experience.json"
"""A batch strategy's kept experience at the end of a run, beside its model (``--from`` reads it)."""

RUN_FLAGS = frozenset({
    "out", "summary", "log", "log_every", "log_image_format", "log_jpeg_quality", "no_log", "quiet",
    "resume",
})
"""Flags about where a run writes and how it shows progress: a resume may change them."""


def check_output_paths(args) -> None:
    """``--out`` is (or can become) a folder, ``--summary`` and ``--log`` (or can become)
    files, and the folder each lands in exists or can be made, writable."""
    wanted = [(f"--{name}", getattr(args, name, None), kind)
              for name, kind in (("out", "folder"), ("summary", "file"), ("log", "file"))]
    for flag, path, kind in wanted:
        if path is None:
            continue
        path = Path(path).expanduser()
        if kind == "folder" and path.exists() and not path.is_dir():
            refuse(f"{flag} {path} is a file; give a folder for the run")
        if kind == "file" and path.is_dir():
            refuse(f"{flag} {path} is a folder; give a file name")
        parent = path if kind == "folder" else path.parent
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        if not parent.is_dir():
            refuse(f"{flag} {path}: {parent} is a file, so nothing can be written under it")
        if not os.access(parent, os.W_OK | os.X_OK):
            refuse(f"{flag} {path}: {parent} is not writable; choose another place")


def check_log_flags(args) -> None:
    """``--log-every`` is at least 0 and ``--log-jpeg-quality`` in 1..100 (the recorder's bounds)."""
    if args.log_every < 0:
        refuse(f"--log-every must be >= 0 (0 records metrics only), got {args.log_every}")
    if not 1 <= args.log_jpeg_quality <= 100:
        refuse(f"--log-jpeg-quality must lie in 1..100, got {args.log_jpeg_quality}")


def image_shape(env, config: AgentConfig) -> tuple:
    """The shape of the images ``env`` gives (its observation space, or its ``observation_key`` entry)."""
    space = env.observation_space
    if hasattr(space, "spaces"):
        space = space.spaces.get(config.observation_key)
    return tuple(getattr(space, "shape", None) or ())


def given_flags(parser, args) -> dict:
    """The settings the command line gave a value other than its default."""
    return {
        name: value
        for name, value in vars(args).items()
        if name not in RUN_FLAGS and value != parser.get_default(name)
    }


class TrainingRun:
    """A training command from its flags to its run folder (steps 1-4 of the module doc).

    Attributes: ``args``, ``task``, ``config``, ``env``, ``agent`` (new, loaded from the
    checkpoint, or the ``--from`` model), ``run`` (the :class:`runkit.RunFolder`),
    ``resumed``, ``room`` (the env's keyword arguments, ``{}``: the task's own room; from
    ``room_of(args)``), ``origin`` (the continued model: its file, phases and experience;
    None for a new model) and ``first_phase`` (the index in the agent's curve where this
    run's phases begin).
    """

    def __init__(self, parser, task_class, script: str, argv=None, room_of=None):
        args = self.args = parser.parse_args(argv)
        self.resumed = bool(getattr(args, "resume", False))
        self.elapsed_before = 0.0
        self.room, self.origin, self.start_experience = {}, None, None
        if self.resumed and args.out is None:
            refuse("--resume needs --out, the run folder to continue")
        if getattr(args, "forget_experience", False) and getattr(args, "from_model", None) is None:
            refuse("--forget-experience goes with --from MODEL: a new model has no experience to forget")
        check_output_paths(args)
        check_log_flags(args)
        given_room = room_of(args) if room_of is not None else {}
        try:
            if self.resumed:
                self.task, self.config = self._saved_settings(parser, task_class, given_room)
            else:
                self.task = runkit.dataclass_from_args(task_class, args)
                self.config = runkit.agent_config(args)
                self.room = given_room
            self.env = self.task.make_env(**self.room)
            shape = image_shape(self.env, self.config)
            if len(shape) >= 2:
                valid_centre_ranges(shape[1], shape[0], self.config.radius)
            method = agent_class(getattr(self.task, "method", "saccade-tree"))
            if self.resumed:
                self.agent = self._load_checkpoint(method)
            elif getattr(args, "from_model", None) is not None:
                self.agent = self._continued(parser, method, Path(args.from_model))
            else:
                self.agent = method(self.config)
        except (ValueError, TypeError, OSError) as error:
            refuse(error)
        try:
            self.run = runkit.RunFolder(args.out, script)
        except OSError as error:
            refuse(f"cannot make the run folder: {error}")
        self.started = time.perf_counter()
        self.recorder = None
        self.pool = None
        self.experience = None  # the kept experience of the last iteration (save_experience)
        self.timeline = self._saved_timeline() if self.resumed else []
        self.write_config()

    # -- settings -------------------------------------------------------------------
    def settings(self) -> dict:
        settings = {"task": dataclasses.asdict(self.task), "agent": self.config.to_dict()}
        if self.room:
            settings["room"] = to_jsonable(self.room)
        if self.origin is not None:
            settings["from"] = self.origin
        return settings

    @property
    def first_phase(self) -> int:
        return 0 if self.origin is None else int(self.origin["phases"])

    def decisions(self, agent) -> int:
        """This run's decisions so far (a continued model's earlier phases left out)."""
        return sum(record["steps"] for record in agent.curve_[self.first_phase:])

    def flat_settings(self) -> dict:
        """The task's and the agent's settings in one mapping (the MCAP log's config), and
        the changed room and the model continued, where there are."""
        settings = self.settings()
        extra = {name: settings[name] for name in ("room", "from") if name in settings}
        return {**settings["task"], **settings["agent"], **extra}

    def write_config(self) -> None:
        self.run.write_json("config.json", {**self.settings(), "elapsed_seconds": self.elapsed()})

    def elapsed(self) -> float:
        """Training seconds, counting the runs this one resumes."""
        return self.elapsed_before + time.perf_counter() - self.started

    def _saved_timeline(self) -> list:
        """The interrupted run's stamps of the iterations its checkpoint holds."""
        try:
            saved = list(json.loads(self.run.file("timeline.json").read_text()))
        except (OSError, ValueError, TypeError):
            return []  # a run from before timelines, or its file lost: the curve's seconds start here
        last = self.agent.curve_[-1]["phase"] if self.agent.curve_ else -1
        return [entry for entry in saved if entry.get("phase") is not None and entry["phase"] <= last]

    def _saved_settings(self, parser, task_class, given_room: dict):
        folder = Path(self.args.out)
        if (folder / "summary.json").exists():
            refuse(f"{folder} is already finished (it holds summary.json); use a new --out")
        saved = self._read_config(folder)
        self.elapsed_before = float(saved.get("elapsed_seconds", 0.0))
        self.room, self.origin = saved.get("room", {}), saved.get("from")
        if given_room and to_jsonable(given_room) != self.room:
            refuse(f"the room flags ask for {json.dumps(to_jsonable(given_room))}, the run's saved "
                   f"room is {json.dumps(self.room)} ({folder / 'config.json'}); drop them to resume")
        given_from = getattr(self.args, "from_model", None)
        if given_from is not None and (self.origin is None or str(given_from) != self.origin["model"]):
            refuse(f"--from {given_from} is not the model the run in {folder} continues; drop it to resume")
        task = task_class(**saved["task"])
        config = AgentConfig.from_dict(saved["agent"])
        fields = {**dataclasses.asdict(task), **config.to_dict()}
        for name, value in given_flags(parser, self.args).items():
            if name in fields and to_jsonable(value) != to_jsonable(fields[name]):
                flag = "--" + name.replace("_", "-")
                refuse(
                    f"{flag} {value!r} contradicts the run's saved {name} = {fields[name]!r} "
                    f"({folder / 'config.json'}); drop the flag to resume, or use a new --out"
                )
        return task, config

    @staticmethod
    def _read_config(folder: Path) -> dict:
        path = folder / "config.json"
        if not (folder / "checkpoint.json").exists():
            refuse(f"nothing to resume: {folder / 'checkpoint.json'} does not exist")
        try:
            saved = json.loads(path.read_text())
        except (OSError, ValueError) as error:
            refuse(f"{path} does not hold the run's settings ({error}); use a new --out")
        if not (isinstance(saved, dict) and all(isinstance(saved.get(k), dict) for k in ("task", "agent"))):
            refuse(f"{path} does not hold the run's task and agent settings; use a new --out")
        return saved

    def _load_checkpoint(self, method):
        agent = method.load(Path(self.args.out) / "checkpoint.json")
        agent.check_env(self.env)
        return agent

    def _continued(self, parser, method, path: Path):
        """The trained model at ``path`` to learn on from (``--from``), with the settings the
        flags may change (:data:`CONTINUING_SETTINGS`) and its run's kept experience."""
        agent = method.load(path)
        agent.check_env(self.env)
        if agent.call_iteration_ is not None:
            raise ValueError(f"{path} is a checkpoint of a run still learning; continue that run "
                             "with --resume, or give a finished run's model.json")
        own = agent.config.to_dict()
        given = {name: value for name, value in given_flags(parser, self.args).items() if name in own}
        fixed = sorted(name for name in set(given) - CONTINUING_SETTINGS
                       if to_jsonable(given[name]) != to_jsonable(own[name]))
        if fixed:
            flag = "--" + fixed[0].replace("_", "-")
            may = ", ".join("--" + name.replace("_", "-") for name in sorted(CONTINUING_SETTINGS))
            raise ValueError(
                f"{flag} cannot change when learning goes on from a model (--from {path}): it "
                f"keeps its own {fixed[0]} = {own[fixed[0]]!r}; only {may} may"
            )
        changed = {name: value for name, value in given.items() if name in CONTINUING_SETTINGS}
        agent.config = self.config = dataclasses.replace(agent.config, **changed)
        kept = path.parent / EXPERIENCE_FILE
        if agent.batch and kept.exists() and not getattr(self.args, "forget_experience", False):
            self.start_experience = Experience.load(kept)
        self.origin = {
            "model": str(path),
            "phases": len(agent.curve_),
            "experience": str(kept) if self.start_experience is not None else None,
            "experience_forgotten": bool(getattr(self.args, "forget_experience", False)),
            "experience_decisions": 0 if self.start_experience is None else len(self.start_experience),
        }
        return agent

    # -- during the run ---------------------------------------------------------------
    def make_recorder(self, arena=None, action_names=None):
        """The MCAP recorder the flags ask for (a resumed run writes a new log beside the old)."""
        self.recorder = runkit.make_recorder(
            self.args, self.run, self.flat_settings(), arena=arena,
            action_names=action_names, resume=self.resumed,
        )
        return self.recorder

    def save_checkpoint(self, agent) -> None:
        """After every iteration: the checkpoint, the elapsed time, the log flushed.

        A run folder or log deleted under the run, or a full disk, stops the run with a
        message (exit status 1) and keeps what it can: the folder is made again with the
        checkpoint and settings in it, or the previous checkpoint stays intact (checkpoints
        are written to a temporary file and renamed)."""
        folder = self.run.path
        lost = not folder.is_dir()
        log_lost = self.recorder is not None and not Path(self.recorder.path).exists()
        try:
            folder.mkdir(parents=True, exist_ok=True)
            self.timeline.append({
                "phase": agent.curve_[-1]["phase"] if agent.curve_ else None,
                "decisions": self.decisions(agent),
                "seconds": self.elapsed(),
            })
            self.experience = agent.experience_  # the newest: what the run ends with
            self.run.write_json("timeline.json", self.timeline)  # before the checkpoint: a resume
            agent.save(self.run.file("checkpoint.json"))  # drops a stamp the checkpoint lacks
            self.write_config()
            if self.recorder is not None:
                self.recorder.flush()
        except OSError as error:
            raise SystemExit(
                f"error: cannot write the checkpoint in {folder} ({error}); the last checkpoint "
                "there is intact: make room and continue with --resume"
            ) from error
        if lost or log_lost:
            what = f"the run folder {folder}" if lost else f"the log {self.recorder.path}"
            raise SystemExit(
                f"error: {what} was deleted during the run; the checkpoint and settings are "
                f"written again in {folder}: continue with --resume"
            )

    def worker_pool(self):
        """The ``--workers`` processes (each with its own env of the task) when there are more
        than one, started on first use and kept until :meth:`close`; else None."""
        if self.pool is None and self.config.workers > 1:
            self.pool = WorkerPool(self.config.workers, functools.partial(self.task.make_env, **self.room))
        return self.pool

    def save_experience(self):
        """Write a batch strategy's kept experience at the run's end as ``experience.json``
        beside the model (what ``--from`` continues with); None where there is none."""
        if self.experience is None:
            return None
        return self.experience.save(self.run.file(EXPERIENCE_FILE))

    def close(self) -> None:
        """Stop the worker processes, if any."""
        if self.pool is not None:
            self.pool.close()
            self.pool = None

    def learn(self, progress: bool, evaluate=None):
        """Table I on the env, checkpointed after every iteration, logged if asked. A resumed
        run whose learning had ended (it stopped while evaluating) only evaluates again."""
        if self.resumed and self.agent.call_iteration_ is None and self.agent.curve_:
            return self.agent
        callbacks = [self.recorder] if self.recorder is not None else []
        return self.agent.learn(
            self.env,
            callbacks=callbacks,
            progress=progress,
            resume=self.resumed,
            on_iteration=self.save_checkpoint,
            evaluate=evaluate,
            pool=self.worker_pool(),
            experience=None if self.resumed else self.start_experience,
        )

    def finish(self, summary: dict, keys) -> dict:
        """Write the summary (the run is then finished), print ``keys`` of it and the folder."""
        runkit.write_summary(self.args, self.run, summary)
        print(" ".join(_shown(key, summary[key]) for key in keys))
        print(f"run folder: {self.run.path}")
        return summary


def _shown(key, value) -> str:
    return f"{key}={value:.3g}" if isinstance(value, float) else f"{key}={value}"


def learn_task(task, config: AgentConfig, callbacks=(), progress=False):
    """Build ``task``'s env and its method's agent and run Table I, with no run folder (the
    paper's reproduction); return ``(agent, env, wall_seconds)``."""
    env = task.make_env()
    agent = agent_class(getattr(task, "method", "saccade-tree"))(config)
    started = time.perf_counter()
    with WorkerPool(config.workers, task.make_env) if config.workers > 1 else nullcontext() as pool:
        agent.learn(env, callbacks=callbacks, progress=progress, pool=pool)
    return agent, env, time.perf_counter() - started


def run_training_command(
    parser, task_class, script: str, evaluate, leaf_labels, action_names, keys, argv=None
) -> dict:
    """The whole of a training command on a task with ``evaluate(agent, env) -> dict``,
    ``leaf_labels(agent, env) -> {leaf: text}`` and ``action_names(task)``: check, learn
    (checkpointed, resumable), then write the model, the tree picture and page, the
    learning curve and the summary."""
    from experiments.plots import draw_tree_pictures, plot_learning_curve

    training = TrainingRun(parser, task_class, script, argv)
    training.make_recorder(action_names=action_names(training.task))
    try:
        agent = training.learn(progress=not training.args.quiet)
    finally:
        training.close()
        if training.recorder is not None:
            training.recorder.close()
    run, env = training.run, training.env
    summary = {
        **evaluate(agent, env),
        "wall_seconds": training.elapsed(),
        "image_source": training.task.image_source,
    }
    agent.save(run.file("model.json"))
    draw_tree_pictures(agent, run.path, leaf_labels(agent, env))
    plot_learning_curve(agent.curve_, run.file("learning_curve.png"))
    return training.finish(summary, keys)
