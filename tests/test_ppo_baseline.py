"""epuck_baselines.py --method ppo: the camera wrapper, the refusals, and a tiny PPO run.

The PPO run is skipped where stable-baselines3 is not installed (the ``sb3`` extra).
"""

import importlib.util
import json

import numpy as np
import pytest

from experiments import epuck_baselines, ppo_baseline
from experiments.epuck import EpuckTask
from sim.epuck import FORWARD, TURN_LEFT

HAVE_SB3 = importlib.util.find_spec("stable_baselines3") is not None


def test_camera_frames_downscale_and_stack_the_last_images_oldest_first():
    env = ppo_baseline.CameraFrames(EpuckTask().make_env(), width=80, height=60, frames=3)
    first, _ = env.reset(seed=3)
    assert first.shape == env.observation_space.shape == (60, 80, 9) and first.dtype == np.uint8
    assert env.observation_space.contains(first)
    # a reset fills the stack with its first image
    assert np.array_equal(first[..., 0:3], first[..., 6:9]) and np.array_equal(first[..., 3:6], first[..., 6:9])
    second, *_ = env.step(TURN_LEFT)
    assert np.array_equal(second[..., 3:6], first[..., 6:9]), "the newest image moved one slot back"
    assert not np.array_equal(second[..., 6:9], first[..., 6:9]), "a 30 degree turn changes the view"
    third, *_ = env.step(FORWARD)
    assert np.array_equal(third[..., 0:3], second[..., 3:6]) and np.array_equal(third[..., 3:6], second[..., 6:9])
    again, _ = env.reset(seed=3)
    assert np.array_equal(again, first), "a reset forgets the previous episode's images"


def test_each_downscaled_pixel_is_the_mean_of_its_4x4_camera_block():
    env = ppo_baseline.CameraFrames(EpuckTask().make_env(), width=80, height=60, frames=1)
    blocks = np.random.default_rng(0).integers(0, 256, (60, 80, 3), dtype=np.uint8)
    camera = np.repeat(np.repeat(blocks, 4, axis=0), 4, axis=1)
    camera[::4, ::4] = 0  # one pixel of each block darker: the mean moves by a sixteenth
    expected = np.round((blocks.astype(float) * 15) / 16)
    seen = env.observation({"image": camera}).astype(float)
    assert np.abs(seen - expected).max() <= 1


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--frames", "0"], "--frames must be >= 1"),
        (["--width", "20"], "must be >= 36"),
        (["--gamma", "1.5"], "--gamma must lie in"),
        (["--save", __file__], "saves into a run folder"),
        (["--checkpoint-every", "0"], "--checkpoint-every and --validation-starts must be >= 1"),
    ],
)
def test_bad_ppo_flags_are_refused_in_one_line(flags, message, capsys):
    with pytest.raises(SystemExit) as stopped:
        epuck_baselines.main(["--method", "ppo", *flags])
    error = capsys.readouterr().err
    assert stopped.value.code == 2 and message in error and error.count("\n") == 1


def test_missing_extra_is_refused_in_one_line(monkeypatch, capsys):
    real = importlib.util.find_spec
    monkeypatch.setattr(
        ppo_baseline.importlib.util,
        "find_spec",
        lambda name, *rest: None if name == "stable_baselines3" else real(name, *rest),
    )
    with pytest.raises(SystemExit) as stopped:
        epuck_baselines.main(["--method", "ppo", "--steps", "64"])
    error = capsys.readouterr().err
    assert stopped.value.code == 2 and error.count("\n") == 1
    assert "needs stable-baselines3" in error and 'pip install -e ".[sb3]"' in error


@pytest.mark.skipif(not HAVE_SB3, reason='stable-baselines3 is not installed (pip install -e ".[sb3]")')
def test_ppo_trains_a_few_hundred_steps_and_is_evaluated_beside_random(tmp_path):
    summary = tmp_path / "ppo.json"
    flags = ["--n-envs", "2", "--n-steps", "64", "--batch-size", "64", "--n-epochs", "1"]
    (result,) = epuck_baselines.main(
        ["--method", "ppo", "--steps", "256", "--starts", "2", "--summary", str(summary), *flags]
    )
    assert result["states"] == "ppo" and result["steps"] == 256
    assert result["starts"] == 2 and result["eval_seed"] == EpuckTask.eval_seed and result["seed"] == 0
    for rates in (result, result["random"]):
        assert rates["success_rate"] + rates["collision_rate"] + rates["timeout_rate"] == pytest.approx(1)
    assert result["network_input_pixels"] == 64 * 48 < result["pixels_read_per_decision"] == 320 * 240
    assert result["training_seconds"] > 0 and summary.exists()


@pytest.mark.skipif(not HAVE_SB3, reason='stable-baselines3 is not installed (pip install -e ".[sb3]")')
def test_a_saved_ppo_run_keeps_its_checkpoints_and_their_validation_curve(tmp_path):
    from stable_baselines3 import PPO

    flags = ["--n-envs", "2", "--n-steps", "64", "--batch-size", "64", "--n-epochs", "1"]
    (result,) = epuck_baselines.main(
        ["--method", "ppo", "--steps", "384", "--starts", "2", "--save", str(tmp_path / "run"),
         "--checkpoint-every", "128", "--validation-starts", "2", *flags]
    )
    run = tmp_path / "run"
    curve = json.loads((run / "curve.json").read_text())
    # a checkpoint at each rollout start past a mark (128, 256) and the last model (384)
    assert [point["steps"] for point in curve] == [128, 256, 384] == [p["steps"] for p in result["validation_curve"]]
    seconds = [point["seconds"] for point in curve]
    assert 0 < seconds[0] < seconds[1] < seconds[2] <= result["training_seconds"] + 1e-9
    assert all(point["validation_success"] in (0.0, 0.5, 1.0) for point in curve)  # of 2 starts
    assert json.loads((run / "summary.json").read_text())["steps"] == 384
    model = PPO.load(run / "model.zip", device="cpu")  # the last model, loadable
    assert model.num_timesteps == 384 and (run / "checkpoints" / "steps_128.zip").exists()
