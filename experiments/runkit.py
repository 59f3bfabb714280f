"""What every experiment script shares: a CLI built from config dataclasses,
the run folder (config, summary, model, checkpoint, plots, MCAP log), and the
recorder flags ``--log``, ``--log-every``, ``--no-log``.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import json
import signal
import sys
import time
from pathlib import Path
from typing import NoReturn

from learner import AgentConfig
from learner.jsonable import to_jsonable, write_atomically
from recording.channels import IMAGE_FORMATS


def refuse(message) -> NoReturn:
    """Stop before any work: one line on stderr, exit status 2 (as argparse does)."""
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(2)


def field_docs(cls) -> dict[str, str]:
    """The docstring under each field of a dataclass (attribute docstrings, read from its source)."""
    docs, previous = {}, None
    for node in ast.parse(inspect.getsource(cls)).body[0].body:
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            previous = node.target.id
        elif previous and isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            docs[previous] = " ".join(str(node.value.value).split())
            previous = None
    return docs


def _parse_list(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(part) for part in text.split(",") if part.strip())
    except ValueError as error:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated whole numbers, got {text!r}"
        ) from error


def add_dataclass_arguments(
    parser: argparse.ArgumentParser, cls, defaults: dict | None = None, title=None
):
    """One ``--flag`` per field of ``cls`` with its docstring and default in ``--help``."""
    group = parser.add_argument_group(title or cls.__name__)
    docs = field_docs(cls)
    defaults = defaults or {}
    for field in dataclasses.fields(cls):
        default = defaults.get(field.name, field.default)
        flag = "--" + field.name.replace("_", "-")
        # argparse formats help with %: a docstring's own "95 %" must not break --help.
        help_text = f"{docs.get(field.name, '')} (default: {default})".replace("%", "%%")
        if field.type in ("bool", bool):
            group.add_argument(
                flag, default=default, action=argparse.BooleanOptionalAction, help=help_text
            )
        elif isinstance(default, tuple) or "tuple" in str(field.type):
            group.add_argument(
                flag, default=default, type=_parse_list, metavar="N,N,...", help=help_text
            )
        else:
            named = str(field.type)  # an optional setting's type, e.g. "float | None"
            kind = type(default) if default is not None else next(
                (t for t in (int, float) if t.__name__ in named), str
            )
            group.add_argument(flag, default=default, type=kind, help=help_text)
    return group


def dataclass_from_args(cls, args: argparse.Namespace):
    return cls(**{f.name: getattr(args, f.name) for f in dataclasses.fields(cls)})


def training_parser(
    description: str, task_class, agent_defaults: dict | None = None, agent_title: str = "paper"
) -> argparse.ArgumentParser:
    """A training command's parser: the task's flags, the agent's (``AgentConfig`` with
    ``agent_defaults`` over the paper's), and the run folder and log flags."""
    parser = argparse.ArgumentParser(
        description=description, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_dataclass_arguments(parser, task_class, title="task")
    add_dataclass_arguments(
        parser, AgentConfig, defaults=agent_defaults, title=f"agent ({agent_title} defaults)"
    )
    add_run_arguments(parser)
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the unfinished run in --out from its checkpoint and saved settings",
    )
    return parser


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("run folder and log")
    group.add_argument(
        "--out", type=Path, default=None, help="run folder (default: runs/<script>-<time>)"
    )
    group.add_argument(
        "--summary", type=Path, default=None, help="also write the summary JSON here"
    )
    group.add_argument(
        "--log", type=Path, default=None, help="MCAP log file (default: <out>/log.mcap)"
    )
    group.add_argument(
        "--log-every",
        type=int,
        default=10,
        help="record every Nth episode in full; metrics always (default: 10)",
    )
    group.add_argument(
        "--log-image-format",
        choices=IMAGE_FORMATS,
        default="jpeg",
        help="how recorded camera images are stored; none keeps the recorded decisions "
        "without their images (default: jpeg; bytes per decision: docs/foxglove.md)",
    )
    group.add_argument(
        "--log-jpeg-quality",
        type=int,
        default=80,
        help="JPEG quality 1-100 of the recorded images (default: 80)",
    )
    group.add_argument("--no-log", action="store_true", help="write no MCAP log")
    group.add_argument("--quiet", action="store_true", help="no progress bar")


class RunFolder:
    """A run's folder: ``config.json``, ``summary.json``, ``model.json``, ``checkpoint.json``, plots, ``log.mcap``."""

    def __init__(self, out: Path | None, script: str):
        if out is None:
            out = Path("runs") / f"{script}-{time.strftime('%Y%m%d-%H%M%S')}"
        self.path = Path(out)
        self.path.mkdir(parents=True, exist_ok=True)

    def file(self, name: str) -> Path:
        return self.path / name

    def write_json(self, name: str, data) -> Path:
        return write_atomically(
            self.file(name), json.dumps(to_jsonable(data), indent=2, allow_nan=False)
        )


def make_recorder(args, run: RunFolder, config: dict, arena=None, action_names=None, resume=False):
    """The MCAP recorder the flags ask for, or None with ``--no-log``."""
    if args.no_log:
        return None
    from recording import McapRecorder

    # SIGTERM (e.g. a job scheduler's stop) unwinds like Ctrl-C, so the log is closed cleanly.
    signal.signal(signal.SIGTERM, _exit_on_sigterm)

    path = args.log or run.file("log.mcap")
    if resume and Path(path).exists():
        path = Path(path).with_name(Path(path).stem + f"-resumed-{time.strftime('%H%M%S')}.mcap")
    return McapRecorder(
        path,
        config=config,
        log_every=args.log_every,
        image_format=args.log_image_format,
        jpeg_quality=args.log_jpeg_quality,
        arena=arena,
        action_names=action_names,
        allow_overwrite=not resume,
    )


def log_bytes(args, run: RunFolder) -> int:
    """The size of the run's MCAP log with the logs of its resumed parts; 0 with ``--no-log``."""
    path = Path(args.log or run.file("log.mcap"))
    parts = [path, *path.parent.glob(f"{path.stem}-resumed-*.mcap")]
    return sum(part.stat().st_size for part in parts if part.is_file())


def _exit_on_sigterm(signum, frame):
    raise SystemExit(128 + signum)


def write_summary(args, run: RunFolder, summary: dict) -> None:
    run.write_json("summary.json", summary)
    if args.summary:
        write_summary_file(args.summary, summary)


def write_summary_file(path, summary) -> None:
    """Write ``summary`` as JSON to the ``--summary`` path, creating its folder."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(to_jsonable(summary), indent=2, allow_nan=False))


def agent_config(args) -> AgentConfig:
    return dataclass_from_args(AgentConfig, args)
