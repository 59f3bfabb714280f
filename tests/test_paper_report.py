"""The paired comparison of two variants over seeds in results.md (experiments/paper/report.py)."""

import numpy as np
import pytest
from scipy import stats

from experiments.paper.report import Report, paired


class Profile:
    seeds = (0, 1, 2, 3)


def record(variant, seed, sri):
    return {"experiment": "fig7a", "variant": variant, "seed": seed, "result": {"sri": sri}}


def test_a_difference_is_paired_by_seed_over_the_seeds_both_variants_ran():
    records = [record("f2", s, v) for s, v in ((0, 2.0), (1, 3.0), (2, 1.0), (3, 5.0))]
    records += [record("anchored", s, v) for s, v in ((2, 1.5), (0, 1.0), (1, 3.5))]  # no seed 3
    text = Report(records, None, "full", Profile()).difference("fig7a", "anchored", "f2", "sri")
    d = np.array([1.0 - 2.0, 3.5 - 3.0, 1.5 - 1.0])
    assert text.startswith(f"{d.mean():+.3g} (SE {d.std(ddof=1) / np.sqrt(3):.2g})")
    assert "below zero in 1 of 3 seeds" in text
    assert f"paired t-test p = {stats.ttest_1samp(d, 0.0).pvalue:.2g}" in text
    assert f"Wilcoxon signed-rank p = {stats.wilcoxon(d).pvalue:.2g}" in text


def test_the_paired_tests_are_the_textbook_ones():
    # d = 1, 2, 3: mean 2, SD 1, t = 2 sqrt(3) on 2 degrees of freedom, whose two-sided p is
    # 1 - t / sqrt(2 + t^2) (Student's t with 2 d.o.f. in closed form): 0.0742; the exact
    # signed-rank test with every difference positive: 2 / 2^3 = 0.25
    records = [record("f2", s, 0.0) for s in (0, 1, 2)]
    records += [record("anchored", s, float(s + 1)) for s in (0, 1, 2)]
    text = Report(records, None, "full", Profile()).difference("fig7a", "anchored", "f2", "sri")
    t = 2 * np.sqrt(3)
    assert f"paired t-test p = {1 - t / np.sqrt(2 + t * t):.2g}" in text and "p = 0.074" in text
    assert "Wilcoxon signed-rank p = 0.25" in text


@pytest.mark.parametrize("differences", [[0.4], []])
def test_below_two_seeds_there_is_no_test(differences):
    assert paired(differences) == f"n/a ({len(differences)} seed)"


def test_equal_variants_print_no_nan():
    assert "nan" not in paired([0.0, 0.0, 0.0])
