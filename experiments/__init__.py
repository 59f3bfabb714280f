"""The experiments built on the library: tasks, run folders, evaluation, figures.

:mod:`learner` (the algorithm), :mod:`sim` (the environments) and
:mod:`recording` (the MCAP log) know nothing of each other's experiments; this
package puts them together: the config command line and run folder
(:mod:`experiments.runkit`), pictures (:mod:`experiments.plots`), the e-puck task
and its evaluation (:mod:`experiments.epuck`), one module per command
(:mod:`experiments.commands` lists them) and the paper's reproduction.
docs/architecture.md draws the packages and the data flow.
"""
