#!/usr/bin/env python
"""Every experiment of the paper's section III but the e-puck, over several seeds, in parallel.

The command lives in experiments/reproduce_paper.py (installed as `saccade-reproduce-paper`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("reproduce_paper"))
