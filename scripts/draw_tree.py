#!/usr/bin/env python
"""Redraw a saved model's tree.png (folded) and tree.html (the whole tree) with other cut-offs.

The command lives in experiments/draw_tree.py (installed as `saccade-draw-tree`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("draw_tree"))
