"""Gymnasium environments of saccade-tree and their image sources.

Importing :mod:`sim` registers ``SaccadeTree/VisualGridworld-v0``,
``SaccadeTree/ObjectRecognition-v0`` and ``SaccadeTree/EpuckServo-v0``.
Knows nothing of the learner.
"""

import gymnasium

from sim.registration import register_envs

register_envs()
if "SaccadeTree/EpuckServo-v0" not in gymnasium.registry:
    gymnasium.register(id="SaccadeTree/EpuckServo-v0", entry_point="sim.epuck:EpuckServoEnv", max_episode_steps=100)
