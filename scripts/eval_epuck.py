#!/usr/bin/env python
"""Greedy rollouts of a trained e-puck model from seeded start poses, beside a random policy.

The command lives in experiments/eval_epuck.py (installed as `saccade-eval-epuck`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("eval_epuck"))
