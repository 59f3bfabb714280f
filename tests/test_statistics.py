"""The statistics the project reports come from scipy: checked against their textbook forms."""

import math

import pytest

from experiments.epuck import wilson_interval


def test_the_wilson_interval_is_the_score_interval_of_its_formula():
    z = 1.959963984540054  # the 97.5 % point of the normal distribution
    for successes, n in ((184, 200), (12, 200), (1, 3), (50, 100)):
        rate = successes / n
        centre = (rate + z * z / (2 * n)) / (1 + z * z / n)
        half = z * math.sqrt(rate * (1 - rate) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        assert wilson_interval(successes, n) == pytest.approx((centre - half, centre + half))
    assert wilson_interval(0, 5)[0] == 0.0 and wilson_interval(5, 5)[1] == 1.0
    assert wilson_interval(0, 0) == (0.0, 1.0)
    low, high = wilson_interval(184, 200)
    assert (round(low * 100), round(high * 100)) == (87, 95)  # the docs' seed-0 interval
