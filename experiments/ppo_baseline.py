"""PPO on the e-puck camera image: what a user of deep RL would pick instead of Saccade-Tree.

stable-baselines3's PPO with its ``CnnPolicy`` (the Nature-DQN convolutional network)
learns the e-puck task of :class:`experiments.epuck.EpuckTask` (the same actions,
rewards, 40-decision episodes and start distribution), observing the whole camera
image instead of a few FOAs:

- **downscaled** by area averaging from 320x240 to ``width`` x ``height`` (default
  64x48, a 5x5 camera block a pixel): 3 072 pixels, about what the defaults' two to
  three colour FOAs of r = 20 read (1 257 each), so both learners see as many pixels
  a decision, PPO spread over the whole view; the goal box and its posters stay a
  few pixels wide from across the room; 48 rows are above the 36 that the
  network's three convolutions need; the full image would cost 25x the network's
  compute on two shared cores;
- with the last ``frames`` images **stacked** on the colour axis (default 2): the
  image alone does not tell where the robot is, and Saccade-Tree's defaults
  remember the last action (a history test at the root); the previous image shows
  the last turn or step the same way. Atari's 4 would double the first layer's cost.

It observes the camera only, like Saccade-Tree (no IR readings, no pose). Training runs
``n_envs`` copies of the env in one process (no parallel workers: two shared cores),
and the greedy (``deterministic``) policy is evaluated from the held-out starts with
:func:`experiments.epuck.evaluate`, beside a random policy, as every other e-puck policy.

Pixels read a decision: every camera pixel (76 800) goes into the downscaling, and the
network sees ``width * height`` of them (3 072 by default, one new frame a decision;
the stacked one was read before). A colour FOA of radius ``r`` reads the ``pi r^2``
pixels of its disc (1 257 at r = 20, in a 41 x 41 square of 1 681), a few FOAs a decision.

A learning curve: with a run folder (``--save DIR``), the model is saved every
``--checkpoint-every`` steps (at a rollout's start, after the update before it) with the
training seconds then (the saving left out), and each checkpoint is evaluated after
training, greedily from the same 100 validation starts as the tree's curve
(:attr:`experiments.epuck.EpuckTask.phase_eval_starts`): the evaluations cost PPO no
training time and choose nothing. The folder holds ``model.zip`` (the last model),
``checkpoints/``, ``curve.json`` and ``summary.json``; ``scripts/curves_epuck.py`` draws
the curves beside the tree's.

Fine-tuning in a changed room (docs/variations.md, 'Relearning'): ``start_from`` a saved
``model.zip`` continues its network, optimiser state and settings on the env of ``room``
for another ``steps``, its learning rate decayed from the start again (rl-zoo's schedule
over the fine-tuning, as a new training would); the curve then starts with the saved model
itself at 0 steps.

Needs the ``sb3`` extra (``pip install -e ".[sb3]"``): :func:`require_sb3` says so in
one line otherwise. Hyperparameters are rl-zoo's PPO for Atari (docs/epuck.md,
"PPO on the camera image").
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import gymnasium
import numpy as np

from experiments.epuck import EpuckTask, evaluate, rates
from experiments.runkit import refuse, write_summary_file
from learner.jsonable import to_jsonable

CAMERA_PIXELS = 320 * 240
"""The e-puck camera's pixels, all of which the downscaling reads every decision."""


@dataclass(frozen=True)
class PpoSettings:
    """PPO's settings for the e-puck: the image it sees and rl-zoo's Atari hyperparameters."""

    steps: int = 101_221
    """Environment steps (decisions) of training; the default is as many as one run of
    train_epuck.py's defaults takes (seed 0; docs/epuck.md, "PPO on the camera image")."""
    width: int = 64
    """Width of the downscaled camera image, pixels (the camera's is 320)."""
    height: int = 48
    """Height of the downscaled camera image, pixels (the camera's is 240)."""
    frames: int = 2
    """Last camera images stacked into one observation."""
    n_envs: int = 8
    """Copies of the env stepped in turn, in one process."""
    n_steps: int = 128
    """Steps of each env copy per PPO update (n_envs * n_steps a rollout)."""
    batch_size: int = 256
    """Minibatch size of the PPO update."""
    n_epochs: int = 4
    """Passes over each rollout."""
    learning_rate: float = 2.5e-4
    """Adam step size, decayed linearly to 0 over training."""
    clip_range: float = 0.1
    """PPO's clipping of the probability ratio."""
    ent_coef: float = 0.01
    """Weight of the entropy bonus."""
    gamma: float = 0.99
    """Discount."""

    def problems(self) -> list[str]:
        """What is wrong with these settings, one phrase each (empty when they are usable)."""
        whole = ("steps", "width", "height", "frames", "n_envs", "n_steps", "batch_size", "n_epochs")
        found = [f"--{name.replace('_', '-')} must be >= 1" for name in whole if getattr(self, name) < 1]
        if min(self.width, self.height) < 36:
            found.append("--width and --height must be >= 36 (the CnnPolicy's three convolutions)")
        if not (self.learning_rate > 0 and 0 < self.clip_range and self.ent_coef >= 0):
            found.append("--learning-rate and --clip-range must be > 0 and --ent-coef >= 0")
        if not 0 < self.gamma <= 1:
            found.append("--gamma must lie in (0, 1]")
        return found


def require_sb3() -> None:
    """Refuse in one line (exit 2) where stable-baselines3 or torch is not installed."""
    modules = {"stable-baselines3": "stable_baselines3", "torch": "torch"}
    missing = [name for name, module in modules.items() if importlib.util.find_spec(module) is None]
    if missing:
        refuse(
            f"--method ppo needs {' and '.join(missing)}: "
            'pip install -e ".[sb3]" (docs/epuck.md, "PPO on the camera image")'
        )


class CameraFrames(gymnasium.ObservationWrapper):
    """The e-puck's camera image downscaled to ``width`` x ``height`` (area averaging), its
    last ``frames`` images stacked on the colour axis: a ``(height, width, 3 * frames)``
    uint8 image, oldest first. A reset fills the stack with its first image."""

    def __init__(self, env, width: int, height: int, frames: int):
        super().__init__(env)
        self.size, self.frames = (width, height), frames
        self.observation_space = gymnasium.spaces.Box(
            0, 255, (height, width, 3 * frames), np.uint8
        )
        self._stack: list[np.ndarray] = []

    def reset(self, **kwargs):
        self.forget()
        return super().reset(**kwargs)

    def forget(self) -> None:
        """Drop the stacked frames: the next image fills the stack (an episode's start)."""
        self._stack = []

    def observation(self, observation) -> np.ndarray:
        small = cv2.resize(observation["image"], self.size, interpolation=cv2.INTER_AREA)
        self._stack = (self._stack or [small] * self.frames)[1:] + [small]
        return np.concatenate(self._stack, axis=2)


class GreedyPpo:
    """A trained PPO model as a greedy (deterministic) policy for :func:`experiments.epuck.evaluate`."""

    def __init__(self, model):
        self.model = model

    def begin_episode(self) -> None:
        pass

    def act(self, observation) -> int:
        return int(self.model.predict(observation, deterministic=True)[0])


def camera_env(task: EpuckTask, settings: PpoSettings, room: dict | None = None):
    """``task``'s env (in the room ``room`` changes, if given) as PPO sees it."""
    return CameraFrames(task.make_env(**(room or {})), settings.width, settings.height, settings.frames)


def checkpoints(folder: Path, every: int):
    """An SB3 callback saving the model to ``folder/steps_N.zip`` at the first rollout start
    after every ``every`` steps (``files``: steps -> file), and the training seconds then
    (``times``: steps -> seconds since training started, the saving's own time left out)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Checkpoints(BaseCallback):
        def __init__(self):
            super().__init__()
            self.times: dict[int, float] = {}
            self.files: dict[int, Path] = {}
            self.next_mark, self.saving, self.started = every, 0.0, None

        def _on_training_start(self) -> None:
            self.started = time.perf_counter()

        def _on_rollout_start(self) -> None:
            if self.num_timesteps >= self.next_mark:
                self.save()
                self.next_mark = (self.num_timesteps // every + 1) * every

        def _on_step(self) -> bool:
            return True

        def save(self) -> None:
            """The model now, and the training seconds it took."""
            began = time.perf_counter()
            self.times[self.num_timesteps] = began - self.started - self.saving
            self.files[self.num_timesteps] = folder / f"steps_{self.num_timesteps}.zip"
            self.model.save(self.files[self.num_timesteps])
            self.saving += time.perf_counter() - began

    folder.mkdir(parents=True, exist_ok=True)
    return Checkpoints()


def train(task: EpuckTask, settings: PpoSettings, seed: int, verbose: int = 0, callback=None,
          room: dict | None = None, start_from: Path | None = None):
    """PPO (``CnnPolicy``) trained for at least ``settings.steps`` environment steps (whole
    rollouts: rounded up to a multiple of ``n_envs * n_steps``); the env copies are seeded
    ``seed, seed + 1, ...`` and torch runs on one CPU thread. ``verbose=1``: SB3's table
    after every rollout (steps, steps/s, mean training return). ``callback``: an SB3
    callback, e.g. :func:`checkpoints`. ``room``: the env's room (the training room if
    None); ``start_from``: a saved model to fine-tune instead of a new network."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.utils import LinearSchedule

    torch.set_num_threads(1)
    envs = make_vec_env(lambda: camera_env(task, settings, room), n_envs=settings.n_envs, seed=seed)
    if start_from is not None:
        model = PPO.load(start_from, env=envs, device="cpu", verbose=verbose)
        model.set_random_seed(seed)
    else:
        model = PPO(
            "CnnPolicy",
            envs,
            n_steps=settings.n_steps,
            batch_size=settings.batch_size,
            n_epochs=settings.n_epochs,
            learning_rate=LinearSchedule(settings.learning_rate, 0.0, 1.0),
            clip_range=settings.clip_range,
            ent_coef=settings.ent_coef,
            gamma=settings.gamma,
            seed=seed,
            device="cpu",
            verbose=verbose,
        )
    # a fine-tuning counts its steps from 0 too: its learning rate decays over them anew
    model.learn(total_timesteps=settings.steps, progress_bar=False, callback=callback,
                reset_num_timesteps=True)
    envs.close()
    return model


def validation_curve(task: EpuckTask, settings: PpoSettings, saved, times: dict,
                     room: dict | None = None) -> list[dict]:
    """Each saved checkpoint (``steps -> file``) evaluated greedily from ``task``'s validation
    starts (in ``room``, if given), in order of steps: ``[{"steps", "seconds",
    "validation_success"}, ...]``."""
    from stable_baselines3 import PPO

    env, curve = camera_env(task, settings, room), []
    for steps in sorted(saved):
        model = PPO.load(saved[steps], device="cpu")
        found = rates(GreedyPpo(model), env, task.phase_eval_starts, task.phase_eval_seed)
        curve.append({"steps": steps, "seconds": times[steps], "validation_success": found["success_rate"]})
    env.close()
    return curve


def run(task: EpuckTask, settings: PpoSettings, seed: int, verbose: int = 1, folder: Path | None = None,
        checkpoint_every: int = 8192, room: dict | None = None, start_from: Path | None = None) -> dict:
    """Train (or fine-tune ``start_from``, in the room ``room``: :func:`train`), then evaluate
    greedily from ``task``'s held-out starts beside a random policy, in that room (and,
    for a changed room, in the training room too). With ``folder``: checkpoints every
    ``checkpoint_every`` steps, their validation curve, the last model as ``model.zip`` and
    the result as ``summary.json`` there."""
    saver = None if folder is None else checkpoints(Path(folder) / "checkpoints", checkpoint_every)
    started, cpu_started = time.perf_counter(), time.process_time()
    model = train(task, settings, seed, verbose, saver, room, start_from)
    seconds, cpu_seconds = time.perf_counter() - started, time.process_time() - cpu_started
    if saver is not None:
        seconds -= saver.saving  # training time, as the checkpoints' times count it
        saver.save()  # the last model is the curve's last point
        if start_from is not None:  # where fine-tuning starts: the saved model in this room
            saver.files[0], saver.times[0] = Path(start_from), 0.0
    evaluation = evaluate(GreedyPpo(model), task.eval_starts, task.eval_seed, camera_env(task, settings, room))
    training_room = None if not room else rates(
        GreedyPpo(model), camera_env(task, settings), task.eval_starts, task.eval_seed
    )
    returns = [episode["r"] for episode in model.ep_info_buffer]  # the last 100 training episodes
    curve = None
    if saver is not None:
        model.save(Path(folder) / "model.zip")
        curve = validation_curve(task, settings, saver.files, saver.times, room)
        (Path(folder) / "curve.json").write_text(json.dumps(curve, indent=1))
    result = {
        **evaluation,
        "eval_seed": evaluation["seed"],
        "states": "ppo",
        "seed": seed,
        "settings": dataclasses.asdict(settings),
        "steps": int(model.num_timesteps),
        "training_seconds": seconds,
        "training_cpu_seconds": cpu_seconds,
        "steps_per_second": model.num_timesteps / seconds,
        "training_goal_rate_last_100_episodes": float(np.mean([r > 0 for r in returns]))
        if returns
        else None,
        "pixels_read_per_decision": CAMERA_PIXELS,
        "network_input_pixels": settings.width * settings.height,
        "validation_curve": curve,
        "room": to_jsonable(room or {}),
        "from": None if start_from is None else str(start_from),
        "training_room_success_rate": None if training_room is None else training_room["success_rate"],
    }
    if folder is not None:
        write_summary_file(Path(folder) / "summary.json", result)
    return result


def describe(result: dict) -> str:
    """One line for the terminal (and one more for a changed room: the training room's)."""
    after = result.get("training_room_success_rate")
    return (
        f"   ppo: greedy success {result['success_rate']:.0%}, collisions "
        f"{result['collision_rate']:.0%} from {result['starts']} held-out starts (random "
        f"{result['random']['success_rate']:.0%}); {result['steps']} steps in "
        f"{result['training_seconds']:.0f} s ({result['steps_per_second']:.0f}/s, "
        f"{result['training_cpu_seconds']:.0f} CPU s); {result['network_input_pixels']} pixels seen "
        f"of the {result['pixels_read_per_decision']} read a decision"
        + ("" if after is None else f"\n        in the training room after it: {after:.0%} of the same starts")
    )
