"""The paper's section III but the e-puck, reproduced over several seeds (``saccade-reproduce-paper``).

One module per figure (``fig2`` ... ``fig7b``, ``recognition``), each exposing a
:class:`~experiments.paper.runner.Figure` named ``FIGURE``: its variants, expected
cost, run function and report section. :mod:`experiments.paper.runner` finds
them, runs their jobs and writes the output folder; :mod:`experiments.paper.common`
holds the settings and training helpers several figures share, and
:mod:`experiments.paper.report` the results.md tables and the plot helpers. Adding a
figure is adding one module here. docs/results.md reports the numbers.
"""
