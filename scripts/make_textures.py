#!/usr/bin/env python
"""Make the e-puck arena's wall and floor textures from scikit-image's bundled photos.

The command lives in experiments/make_textures.py (installed as `saccade-make-textures`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("make_textures"))
