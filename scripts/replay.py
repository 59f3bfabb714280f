#!/usr/bin/env python
"""Summarise a recorded run and render its decisions as a video.

The command lives in experiments/replay.py (installed as `saccade-replay`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("replay"))
