#!/usr/bin/env python
"""Animated GIF of a trained e-puck model driving from held-out start poses (README, docs).

The command lives in experiments/epuck_video.py (installed as `saccade-epuck-video`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("epuck_video"))
