"""Shared fixtures: small real images with SIFT texture, built deterministically."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


def textured_image(seed: int, size: int = 64) -> np.ndarray:
    """A size x size RGB image of random blobs: plenty of SIFT keypoints, distinct per seed."""
    rng = np.random.default_rng(seed)
    image = np.zeros((size, size, 3), np.uint8)
    for _ in range(12):
        centre = tuple(int(v) for v in rng.integers(0, size, 2))
        colour = tuple(int(v) for v in rng.integers(60, 256, 3))
        cv2.circle(image, centre, int(rng.integers(3, size // 6)), colour, -1)
    return image


@pytest.fixture
def textured_images():
    return np.stack([textured_image(seed) for seed in range(16)])


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("SACCADE_TREE_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


@pytest.fixture
def pymcap_cli() -> str:
    """The ``pymcap-cli`` of the test extra: beside this Python first (a venv's ``bin/``, also
    when the venv is not activated, so not on PATH), then on PATH."""
    beside = Path(sys.executable).parent / "pymcap-cli"
    cli = str(beside) if beside.is_file() else shutil.which("pymcap-cli")
    if cli is None:
        pytest.fail("pymcap-cli is not installed: pip install -e '.[test]'")
    return cli
