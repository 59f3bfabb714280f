"""What one decision costs on a robot's CPU: the acting saccade tree against PPO's network.

``python -m benchmarks --sections decision-cost [--model RUN/model.json]``. Both policies
decide on the same camera images (greedy rollouts of the tree from fixed starts, replayed
in order, episode by episode, so the tree's tests of the previous image read what they
read in the rollout), each in a child process of its own pinned to one core with one
thread (OpenCV, BLAS, torch), timed in CPU seconds per decision:

- **the tree**: the words at the FOAs on its path (colour words, the word cache off: a
  robot never sees an image twice) and the traversal, from the camera image;
- **PPO**: stable-baselines3's ``CnnPolicy`` (``ActorCriticCnnPolicy``, what ``PPO`` acts
  with) on what experiments/ppo_baseline.py feeds it (the image downscaled by area to 64x48,
  the last two frames stacked) and its ``predict(..., deterministic=True)``. A decision
  costs the same whatever the weights, so an untrained network of the trained one's shape
  is timed.

Beside the times: the pixels each touches a decision, the policy's size in bytes (the
tree's JSON; the network's float32 parameters) and each child's peak resident memory
above its size once imported (``VmHWM`` - ``VmRSS`` before loading, Linux). Where
stable-baselines3 or torch is missing the PPO side says so in one line. The teacher of a
teacher-student model is not timed: it is not saved with the model (it learns, it never acts).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

#: Start seeds of the rollouts whose camera images both policies decide on (not the
#: held-out 1000-1199 nor the validation 2000-2099).
IMAGE_SEEDS = range(3000, 3020)


def _memory_kb(field: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    return 0


def _one_core() -> None:
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    import cv2
    from threadpoolctl import threadpool_limits

    cv2.setNumThreads(1)
    threadpool_limits(1)


def _episodes(agent, env) -> list[list]:
    """The camera observations of the tree's greedy rollouts from ``IMAGE_SEEDS``."""
    episodes = []
    for seed in IMAGE_SEEDS:
        observation, _ = env.reset(seed=seed)
        agent.begin_episode()
        seen = []
        for _ in range(40):
            seen.append(observation)
            observation, _, terminated, truncated, _ = env.step(agent.act(observation))
            if terminated or truncated:
                break
        episodes.append(seen)
    return episodes


def _child(side: str, model: str, rounds: int) -> dict:
    """Time ``side``'s decisions on the images (in this process, one core)."""
    _one_core()
    from experiments.epuck import EpuckTask
    from learner import SaccadeTreeAgent

    data = json.loads(Path(model).read_text())
    data["config"] = {**data["config"], "cache_size": 0}  # every image is new on a robot
    agent = SaccadeTreeAgent.from_dict(data)
    env = EpuckTask().make_env()
    episodes = _episodes(agent, env)
    before = _memory_kb("VmRSS")
    if side == "tree":
        decide, size, pixels = _tree(agent, data)
    else:
        decide, size, pixels = _ppo(env)
    seconds = []
    for _ in range(rounds):
        for images in episodes:
            start_episode = True
            for observation in images:
                started = time.process_time()
                decide(observation, start_episode)
                seconds.append(time.process_time() - started)
                start_episode = False
    return {"side": side, "decisions": len(seconds), "median_us": float(np.median(seconds)) * 1e6,
            "mean_us": float(np.mean(seconds)) * 1e6, "size_bytes": size, "pixels": pixels(),
            "peak_kb": _memory_kb("VmHWM") - before}


def _tree(agent, data: dict):
    extractor = agent.extractor_
    extractor.reset_counters()
    counts = {"decisions": 0}

    def decide(observation, start_episode: bool) -> None:
        if start_episode:
            agent.begin_episode()
        agent.decide(observation)
        counts["decisions"] += 1

    size = len(json.dumps({key: data[key] for key in ("tree", "q_table", "codebook", "config")}))
    return decide, size, lambda: extractor.pixels_processed / max(counts["decisions"], 1)


def _ppo(env):
    import torch
    from stable_baselines3.common.policies import ActorCriticCnnPolicy
    from stable_baselines3.common.vec_env import VecTransposeImage

    from experiments.ppo_baseline import CAMERA_PIXELS, CameraFrames, PpoSettings

    torch.set_num_threads(1)
    torch.manual_seed(0)
    settings = PpoSettings()
    frames = CameraFrames(env, settings.width, settings.height, settings.frames)
    # channels first, as PPO's VecTransposeImage hands images to the network
    space = VecTransposeImage.transpose_space(frames.observation_space)
    policy = ActorCriticCnnPolicy(space, env.action_space, lambda _: 0.0)

    def decide(observation, start_episode: bool) -> None:
        if start_episode:
            frames.forget()
        image = np.transpose(frames.observation(observation), (2, 0, 1))
        policy.predict(image, deterministic=True)

    size = 4 * sum(parameter.numel() for parameter in policy.parameters())
    return decide, size, lambda: CAMERA_PIXELS


def _ppo_missing() -> str:
    """Why the PPO side cannot run, in one line ("" where it can)."""
    import importlib.util

    missing = [name for name in ("stable_baselines3", "torch") if importlib.util.find_spec(name) is None]
    return "" if not missing else (
        f"PPO side skipped: {' and '.join(missing)} not installed (pip install -e \".[sb3]\")"
    )


def run(quick: bool = False, model: str | None = None) -> dict:
    """Both sides in child processes, one after the other, on the same images."""
    rows, checks, notes = [], [], []
    model = model or _default_model(notes)
    rounds = 1 if quick else 5
    missing = _ppo_missing()
    sides = ["tree"] if missing else ["tree", "ppo"]
    if missing:
        notes.append(missing)
    found = {}
    for side in sides:
        output = subprocess.run(
            [sys.executable, "-m", "benchmarks.decision_cost", side, str(model), str(rounds)],
            check=True, capture_output=True, text=True,
        ).stdout
        found[side] = json.loads(output.strip().splitlines()[-1])
    for side, result in found.items():
        label = "the acting tree" if side == "tree" else "PPO CnnPolicy (64x48, 2 frames)"
        rows += [
            _row(f"{label}: a decision, median", result["median_us"], "us", f"{result['decisions']} decisions, one core"),
            _row(f"{label}: pixels touched a decision", result["pixels"], "px", ""),
            _row(f"{label}: policy size", result["size_bytes"], "bytes", ""),
            _row(f"{label}: peak memory over its imports", result["peak_kb"] * 1024, "bytes", "VmHWM - VmRSS"),
        ]
    if "ppo" in found:
        ratio = found["ppo"]["median_us"] / found["tree"]["median_us"]
        rows.append(_row("PPO's decision / the tree's", ratio, "x", "median CPU time, same images"))
        checks.append({"check": "the tree at least 5x cheaper a decision than PPO", "value": ratio,
                       "target": ">= 5", "passed": ratio >= 5})
    return {"rows": rows, "checks": checks, "data": {"model": str(model), **found}, "notes": notes}


def _row(measure: str, value: float, unit: str, note: str) -> dict:
    return {"section": "decision-cost", "measure": measure, "value": value, "unit": unit, "note": note}


def _default_model(notes: list) -> Path:
    """A model to time where none is given: ``runs/epuck/model.json`` if a main job left one,
    else a CI-sized one trained here (its tree is smaller than the main job's)."""
    found = Path("runs") / "epuck" / "model.json"
    if found.exists():
        return found
    from experiments import train_epuck

    out = Path("runs") / "benchmark-decision-cost"
    train_epuck.main(["--out", str(out), "--max-iterations", "2", "--max-episodes", "8",
                      "--phase-eval-starts", "0", "--eval-starts", "2", "--quiet", "--no-log"])
    notes.append(f"decision-cost: no --model given and no runs/epuck/model.json: timed {out}/model.json, "
                 "a CI-sized model (give the main job's with --model)")
    return out / "model.json"


if __name__ == "__main__":
    print(json.dumps(_child(sys.argv[1], sys.argv[2], int(sys.argv[3]))))
