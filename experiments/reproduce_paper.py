"""``saccade-reproduce-paper``: the paper's section III but the e-puck, over several seeds.

The code is the package :mod:`experiments.paper` (one module per figure); this module
is the command's entry point, its ``main`` that of :mod:`experiments.paper.runner`.
"""

from experiments.paper.runner import main

__all__ = ["main"]

if __name__ == "__main__":
    main()
