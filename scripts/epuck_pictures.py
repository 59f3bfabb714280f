#!/usr/bin/env python
"""The pictures of docs/epuck.md: an overhead view and the robot camera at a few poses.

The command lives in experiments/epuck_pictures.py (installed as `saccade-epuck-pictures`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("epuck_pictures"))
