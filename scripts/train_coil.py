#!/usr/bin/env python
"""Saccade-Tree (or RLVC) object recognition: paper section III.C and Fig. 7b.

The command lives in experiments/train_coil.py (installed as `saccade-train-coil`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("train_coil"))
