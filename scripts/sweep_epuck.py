#!/usr/bin/env python
"""A Ray Tune grid search over the e-puck settings and seeds, each trial a whole train_epuck run.

The command lives in experiments/sweep_epuck.py (installed as `saccade-sweep-epuck`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("sweep_epuck"))
