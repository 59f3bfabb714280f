#!/usr/bin/env python
"""The main job: an e-puck learns with Saccade-Tree to reach the goal box (paper Fig. 8).

The command lives in experiments/train_epuck.py (installed as `saccade-train-epuck`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("train_epuck"))
