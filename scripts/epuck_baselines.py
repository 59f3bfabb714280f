#!/usr/bin/env python
"""Tabular Q-learning on the e-puck task: what the task needs against what foveal words give.

The command lives in experiments/epuck_baselines.py (installed as `saccade-epuck-baselines`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("epuck_baselines"))
