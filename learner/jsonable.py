"""Plain JSON values from what the learner and the experiments hold (numpy, tuples, paths)."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np


def to_jsonable(value: Any) -> Any:
    """``value`` as plain JSON values: numpy cast to Python, tuples, sets and arrays to
    lists (sets sorted), dataclasses to dicts, paths to strings, NaN and inf to None
    (so ``json.dumps(..., allow_nan=False)`` writes standard JSON)."""
    if isinstance(value, Mapping):
        return {str(key): to_jsonable(item) for key, item in value.items()}
    if isinstance(value, str | bool | None):
        return value
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, int):
        return value
    if isinstance(value, np.ndarray | list | tuple):
        return [to_jsonable(item) for item in value]
    if isinstance(value, set | frozenset):
        return [to_jsonable(item) for item in sorted(value)]
    if isinstance(value, Path):
        return str(value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_jsonable(dataclasses.asdict(value))
    raise TypeError(f"cannot write a {type(value).__name__} as JSON: {value!r}")


def read_json_file(path: Path, what: str, fix: str, parse):
    """``parse(data)`` of the JSON object in ``path``; a file that does not parse, holds no
    object, or that ``parse`` refuses (``ValueError``, ``KeyError``, ``TypeError``) raises
    one ``ValueError`` naming the file, the ``what`` it should be and the ``fix``."""
    try:
        data = json.loads(Path(path).read_text())
        if not isinstance(data, dict):
            raise ValueError(f"it holds a JSON {type(data).__name__}, not an object")
        return parse(data)
    except (ValueError, KeyError, TypeError) as error:
        raise ValueError(f"{path} is not a readable {what} ({type(error).__name__}: {error}); {fix}") from error


def write_atomically(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file beside it, so that a kill mid-write
    leaves the previous file whole."""
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text(text)
    temporary.replace(path)
    return path
