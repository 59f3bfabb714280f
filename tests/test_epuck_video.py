"""scripts/epuck_video.py: a GIF of a (tiny) trained e-puck model; a missing model exits 2."""

import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

ROOT = Path(__file__).resolve().parent.parent
TRAIN = ROOT / "scripts" / "train_epuck.py"
VIDEO = ROOT / "scripts" / "epuck_video.py"
TINY = [
    "--max-episodes", "3", "--max-iterations", "2", "--max-episode-steps", "8",
    "--eval-starts", "1", "--codebook-images", "10", "--quiet", "--no-log", "--seed", "4",
]  # fmt: skip


def run(script, *arguments, check=True):
    return subprocess.run(
        [sys.executable, str(script), *arguments],
        capture_output=True, text=True, timeout=120, check=check, cwd=ROOT,
    )  # fmt: skip


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory):
    out = tmp_path_factory.mktemp("epuck_video") / "run"
    run(TRAIN, *TINY, "--out", str(out))
    return out / "model.json"


@pytest.mark.slow
def test_gif_of_one_start(tiny_model, tmp_path):
    gif = tmp_path / "x.gif"
    done = run(VIDEO, "--model", str(tiny_model), "--out", str(gif), "--starts", "1",
               "--max-steps", "5", "--no-first-successes")  # fmt: skip
    assert "seed 1000:" in done.stdout and "MB" in done.stdout
    with Image.open(gif) as image:
        assert image.n_frames > 1
        assert image.width == 640  # --width's default: both 320-pixel panels side by side


def test_missing_model_exits_2_with_one_line(tmp_path):
    done = run(VIDEO, "--model", str(tmp_path / "none.json"), "--out", str(tmp_path / "x.gif"),
               check=False)  # fmt: skip
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and "error:" in done.stderr
    assert not (tmp_path / "x.gif").exists()
