"""Loader for a local copy of COIL-100 (Columbia Object Image Library).

The paper's gridworld (section III.A) carpets cells with COIL-100 objects and
its recognition task (section III.C) classifies all 100 of them. COIL-100
cannot be downloaded on this project's machines (docs/image_sources.md); users who
have it point :func:`load_coil` at its folder, and everyone else uses the
generated stand-in of :mod:`sim.objects`. Results must say which one they used.

COIL-100 holds 7200 files ``obj{i}__{angle}.png``: objects ``i`` = 1..100 (not
0..99 as in :mod:`sim.objects`), turntable angles 0..355 degrees in 5 degree
steps, each a 128 x 128 colour PNG on a black background.
"""

from __future__ import annotations

import numbers
import re
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

N_OBJECTS = 100
ANGLES = tuple(range(0, 360, 5))
IMAGE_SIZE = 128
FILE_PATTERN = "obj{i}__{angle}.png"
_FILE_NAME = re.compile(r"obj(?P<obj>\d+)__(?P<angle>\d+)\.png")


def _file_name(obj: int, angle: int) -> str:
    return FILE_PATTERN.format(i=obj, angle=angle)


def _check_values(
    name: str, values: Sequence[int], valid: Sequence[int], meaning: str
) -> list[int]:
    checked = []
    for value in values:
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value not in valid:
            raise ValueError(f"{name} must be {meaning}, got {value!r}")
        checked.append(int(value))
    if not checked:
        raise ValueError(f"{name} must name at least one value ({meaning}), got {values!r}")
    return checked


def _check_folder(folder: Path) -> None:
    """Raise a clear error unless ``folder`` holds COIL-100 style files."""
    expected = f"expected the COIL-100 files {FILE_PATTERN} (i = 1..100, angle = 0, 5, ..., 355)"
    if not folder.exists():
        raise FileNotFoundError(f"COIL-100 folder {folder} does not exist; {expected}")
    if not folder.is_dir():
        raise NotADirectoryError(f"COIL-100 folder {folder} is not a folder; {expected}")
    entries = sorted(entry.name for entry in folder.iterdir())
    if not entries:
        raise FileNotFoundError(f"COIL-100 folder {folder} is empty; {expected}")
    if not any(folder.glob("obj*__*.png")):
        examples = ", ".join(entries[:5])
        raise FileNotFoundError(
            f"COIL-100 folder {folder} has no files matching obj*__*.png "
            f"(it holds {len(entries)} entries such as {examples}); {expected}"
        )


def coil_objects(folder: str | Path) -> list[int]:
    """COIL-100 object numbers (in 1..100) that have at least one ``obj{i}__{angle}.png`` in ``folder``.

    Sorted ascending; a full COIL-100 gives ``[1, 2, ..., 100]``. Raises the
    folder errors of :func:`load_coil`.
    """
    folder = Path(folder)
    _check_folder(folder)
    found = set()
    for path in folder.glob("obj*__*.png"):
        match = _FILE_NAME.fullmatch(path.name)
        if match and 1 <= int(match["obj"]) <= N_OBJECTS:
            found.add(int(match["obj"]))
    if not found:
        raise FileNotFoundError(
            f"COIL-100 folder {folder} has no file named {FILE_PATTERN} with i in 1..{N_OBJECTS}"
        )
    return sorted(found)


def load_coil(
    folder: str | Path,
    objects: Sequence[int] | None = None,
    angles: Sequence[int] = (0,),
) -> np.ndarray:
    """Images of COIL-100 objects at turntable angles, read from a local folder.

    Parameters
    ----------
    folder : str or Path
        The folder holding ``obj{i}__{angle}.png`` (COIL-100's ``coil-100/``).
    objects : sequence of int, optional
        COIL-100 object numbers in 1..100; all 100 when omitted.
    angles : sequence of int
        Turntable angles in degrees, multiples of 5 in 0..355; ``(0,)`` by default.

    Returns
    -------
    np.ndarray
        ``(len(objects), len(angles), 128, 128, 3)`` uint8 RGB.

    Raises
    ------
    FileNotFoundError
        If the folder does not exist, is empty, holds no ``obj*__*.png`` file,
        or lacks a requested file (all missing files are named).
    NotADirectoryError
        If ``folder`` is a file.
    ValueError
        If an object or angle is out of range, or an image cannot be decoded
        or is not 128 x 128.
    """
    folder = Path(folder)
    selected_objects = _check_values(
        "objects",
        range(1, N_OBJECTS + 1) if objects is None else objects,
        range(1, N_OBJECTS + 1),
        f"COIL-100 object numbers in 1..{N_OBJECTS}",
    )
    selected_angles = _check_values(
        "angles", angles, ANGLES, "turntable angles in degrees, multiples of 5 in 0..355"
    )
    _check_folder(folder)
    paths = [
        [folder / _file_name(obj, angle) for angle in selected_angles] for obj in selected_objects
    ]
    missing = [path.name for row in paths for path in row if not path.is_file()]
    if missing:
        shown = ", ".join(missing[:10]) + (
            f" and {len(missing) - 10} more" if len(missing) > 10 else ""
        )
        raise FileNotFoundError(
            f"COIL-100 folder {folder} lacks {len(missing)} requested file(s): {shown}; "
            f"expected files named {FILE_PATTERN}"
        )
    images = np.empty(
        (len(selected_objects), len(selected_angles), IMAGE_SIZE, IMAGE_SIZE, 3), dtype=np.uint8
    )
    for row, object_paths in enumerate(paths):
        for column, path in enumerate(object_paths):
            image = cv2.imread(str(path), cv2.IMREAD_COLOR)
            if image is None:
                raise ValueError(f"cannot decode {path} as an image; COIL-100 files are PNGs")
            if image.shape[:2] != (IMAGE_SIZE, IMAGE_SIZE):
                raise ValueError(
                    f"{path} is {image.shape[1]} x {image.shape[0]} pixels; COIL-100 images are "
                    f"{IMAGE_SIZE} x {IMAGE_SIZE}"
                )
            images[row, column] = cv2.cvtColor(image, cv2.COLOR_BGR2RGB)  # OpenCV reads BGR
    return images
