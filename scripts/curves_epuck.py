#!/usr/bin/env python
"""Learning curves of the saccade tree and PPO on one figure, against env steps and seconds.

The command lives in experiments/curves_epuck.py (installed as `saccade-curves-epuck`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("curves_epuck"))
