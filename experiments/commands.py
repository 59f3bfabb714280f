"""The console commands ``pip install`` puts on the path, one per experiment module.

Each runs that module's ``main()`` on ``sys.argv`` and exits 0 (or with the
status ``main()`` returns, where it returns one); ``scripts/<name>.py`` runs the
same command from a checkout.
"""

from __future__ import annotations

import importlib

COMMANDS = {
    "train-epuck": "train_epuck",
    "eval-epuck": "eval_epuck",
    "audit-epuck": "audit_epuck",
    "probe-epuck": "probe_epuck",
    "tradeoff-epuck": "tradeoff_epuck",
    "curves-epuck": "curves_epuck",
    "zero-shot-epuck": "zero_shot_epuck",
    "epuck-baselines": "epuck_baselines",
    "epuck-video": "epuck_video",
    "epuck-pictures": "epuck_pictures",
    "train-gridworld": "train_gridworld",
    "train-coil": "train_coil",
    "reproduce-paper": "reproduce_paper",
    "sweep-epuck": "sweep_epuck",
    "replay": "replay",
    "draw-tree": "draw_tree",
    "make-textures": "make_textures",
}
"""``saccade-<command>`` -> the module of :mod:`experiments` whose ``main()`` it runs."""


def run(module: str) -> int:
    """Run ``experiments.<module>.main()`` on the command line; its exit status."""
    status = importlib.import_module(f"experiments.{module}").main()
    return status if isinstance(status, int) and not isinstance(status, bool) else 0


def _command(module: str):
    def command() -> int:
        return run(module)

    command.__doc__ = f"``experiments.{module}.main()`` as a console command."
    return command


globals().update({module: _command(module) for module in COMMANDS.values()})
