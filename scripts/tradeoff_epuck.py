#!/usr/bin/env python
"""Success against FOAs read a decision: students of several sizes and tests from one teacher.

The command lives in experiments/tradeoff_epuck.py (installed as `saccade-tradeoff-epuck`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("tradeoff_epuck"))
