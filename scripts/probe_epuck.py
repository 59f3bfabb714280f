#!/usr/bin/env python
"""Can a partition of fixed features carry the e-puck task? A supervised probe, in minutes.

The command lives in experiments/probe_epuck.py (installed as `saccade-probe-epuck`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("probe_epuck"))
