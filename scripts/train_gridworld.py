#!/usr/bin/env python
"""Saccade-Tree (or RLVC) on the visual gridworld: paper section III.A-B, Figs. 1, 2, 3, 5.

The command lives in experiments/train_gridworld.py (installed as `saccade-train-gridworld`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("train_gridworld"))
