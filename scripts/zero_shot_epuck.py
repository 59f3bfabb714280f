#!/usr/bin/env python
"""The zero-shot table of docs/variations.md: trained models in every named room, beside the training room.

The command lives in experiments/zero_shot_epuck.py (installed as `saccade-zero-shot-epuck`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("zero_shot_epuck"))
