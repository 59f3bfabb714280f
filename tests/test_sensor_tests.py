"""Sensor tests: the tree may read the robot's own range sensors beside its saccades."""

from __future__ import annotations

import numpy as np
import pytest

from learner import AgentConfig, tree
from learner.candidates import CandidateGenerator
from learner.history import History
from learner.percept import Percept
from learner.tree import SensorTest


def percept(readings):
    return Percept(np.zeros((8, 8, 3), np.uint8), None, History(0), np.asarray(readings))


def test_a_reading_falls_in_its_bin():
    test = SensorTest(1, (50, 70))
    assert [test.read(percept([0.0, metres])) for metres in (0.01, 0.0499, 0.05, 0.069, 0.07)] == [
        0, 0, 1, 1, 2,
    ]


def test_round_trip_and_bad_tests():
    test = SensorTest(3, (40, 60))
    assert tree.test_from_dict(test.to_dict()) == test
    with pytest.raises(ValueError, match="ascending bins"):
        SensorTest(0, (70, 50))
    with pytest.raises(ValueError, match="sensor vector has 2"):
        SensorTest(5, (50,)).read(percept([0.1, 0.1]))


def test_the_config_checks_and_round_trips_its_sensor_settings():
    config = AgentConfig(sensor_indices=(0, 7), sensor_bins_mm=(30, 60))
    assert AgentConfig.from_dict(config.to_dict()) == config
    with pytest.raises(ValueError, match="sensor_indices"):
        AgentConfig(sensor_indices=(-1,))
    with pytest.raises(ValueError, match="sensor_bins_mm"):
        AgentConfig(sensor_bins_mm=(70, 50))


def test_every_leaf_is_offered_the_sensors_not_yet_on_its_path():
    sensors = (SensorTest(0, (50, 70)), SensorTest(7, (50, 70)))
    generator = CandidateGenerator(64, 48, 5, 3, sensors=sensors)
    drawn = generator.draw((), np.random.default_rng(0))
    assert drawn[-2:] == sensors
    assert generator.draw((sensors[0],), np.random.default_rng(0))[-1:] == (sensors[1],)
