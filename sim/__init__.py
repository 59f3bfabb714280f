"""Gymnasium environments of saccade-tree and their image sources.

Importing :mod:`sim` registers every environment of :data:`sim.registration.ENVIRONMENTS`:
``SaccadeTree/VisualGridworld-v0``, ``SaccadeTree/ObjectRecognition-v0`` and
``SaccadeTree/EpuckServo-v0``, and the named e-puck rooms of
:data:`sim.registration.VARIATIONS` (``SaccadeTree/EpuckServo-<name>-v0``). Knows nothing
of the learner.
"""

from sim.registration import register_envs

register_envs()
