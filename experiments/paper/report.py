"""results.md and the plots: mean ± std over seeds, bar charts, the report every figure writes into."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from scipy import stats


def values(records, experiment, variant, key) -> list[float]:
    """``key`` (dotted path) of every seed's result of one experiment's variant."""
    found = []
    for record in records:
        if record["experiment"] == experiment and record["variant"] == variant:
            value = record["result"]
            for part in key.split("."):
                value = value[part]
            found.append(float(value))
    return found


def mean_std(numbers) -> str:
    """``mean ± std`` (population std) of ``numbers``; ``n/a`` for none."""
    if not numbers:
        return "n/a"
    array = np.asarray(numbers, dtype=np.float64)
    return f"{array.mean():.3g} ± {array.std():.2g}"


def paired(differences) -> str:
    """The per-seed differences of two variants on one measure: mean, standard error (sample
    std / sqrt n), how many are below zero, the paired t-test's and the Wilcoxon signed-rank
    test's two-sided p-values; ``n/a`` below two seeds."""
    d = np.asarray(differences, dtype=np.float64)
    if d.size < 2:
        return f"n/a ({d.size} seed)"
    se = d.std(ddof=1) / np.sqrt(d.size)
    text = f"{d.mean():+.3g} (SE {se:.2g}), below zero in {(d < 0).sum()} of {d.size} seeds"
    if se > 0:
        text += f"; paired t-test p = {stats.ttest_1samp(d, 0.0).pvalue:.2g}"
    if np.any(d != 0):
        text += f", Wilcoxon signed-rank p = {stats.wilcoxon(d).pvalue:.2g}"
    return text


def bars(axes, labels, series, ylabel, paper=None):
    """Mean ± std bars (std over seeds), each seed's value as a dot, the paper's value as a tick."""
    positions = np.arange(len(labels))
    means = [np.mean(s) if s else np.nan for s in series]
    spreads = [np.std(s) if s else 0.0 for s in series]
    axes.bar(positions, means, yerr=spreads, capsize=4, color="tab:blue", alpha=0.6)
    for position, numbers in zip(positions, series, strict=True):
        axes.scatter([position] * len(numbers), numbers, color="k", s=8, zorder=3)
    if paper is not None:
        for position, value in zip(positions, paper, strict=True):
            if value is not None:
                axes.scatter([position], [value], marker="_", s=400, color="tab:red", zorder=4)
    axes.set_xticks(positions, labels)
    axes.set_ylabel(ylabel)


def save(figure, path: Path) -> None:
    """Write ``figure`` to ``path`` and close it."""
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


class Report:
    """Collects results.md's sections; the figures' report functions draw into ``out``.

    ``records`` are the runner's job records (experiment, variant, seed, result, job_seconds).
    """

    def __init__(self, records, out: Path, profile_name: str, profile):
        self.records, self.out, self.profile = records, out, profile
        self.lines = [
            "# Saccade-Tree: the paper's section III reproduced",
            "",
            f"Mode `{profile_name}`, seeds {', '.join(map(str, profile.seeds))}; "
            "mean ± std (population) "
            "over seeds. Images: the project's generated COIL-100 stand-in objects and the "
            "scikit-image natural scenes (docs/image_sources.md), not the paper's own images.",
            "",
        ]

    def done(self, experiment) -> bool:
        """Whether any job of ``experiment`` ran."""
        return any(r["experiment"] == experiment for r in self.records)

    def runs(self, experiment) -> list[dict]:
        """The records of ``experiment``'s jobs."""
        return [r for r in self.records if r["experiment"] == experiment]

    def values(self, experiment, variant, key) -> list[float]:
        """:func:`values` over this report's records."""
        return values(self.records, experiment, variant, key)

    def mean_std(self, experiment, variant, key) -> str:
        """:func:`mean_std` of :meth:`values`: one measure of a variant over seeds."""
        return mean_std(self.values(experiment, variant, key))

    def difference(self, experiment, variant, baseline, key) -> str:
        """:func:`paired` of ``variant`` minus ``baseline`` on ``key``, over the seeds both ran."""
        by_seed = {
            (r["variant"], r["seed"]): values([r], experiment, r["variant"], key)[0]
            for r in self.runs(experiment)
            if r["variant"] in (variant, baseline)
        }
        seeds = sorted(s for v, s in by_seed if v == variant and (baseline, s) in by_seed)
        return paired([by_seed[(variant, s)] - by_seed[(baseline, s)] for s in seeds])

    def bar_figure(self, experiment, variants, labels, keys, title, name):
        """Three bar panels (one per key) of ``experiment``'s variants; returns the values found."""
        found = {(v, k): self.values(experiment, v, k) for v in variants for k in keys}
        figure, axes = plt.subplots(1, 3, figsize=(10, 3.2))
        for panel, key in zip(axes, keys[:3], strict=True):
            bars(panel, labels, [found[(v, key)] for v in variants], key)
        figure.suptitle(title)
        save(figure, self.out / name)
        return found

    def table(self, title, rows, notes=()):
        """A results.md section: ``rows`` of (measure, paper, ours), then ``notes``."""
        self.lines += [f"## {title}", "", "| measure | paper | ours |", "|---|---|---|"]
        self.lines += [f"| {name} | {paper} | {ours} |" for name, paper, ours in rows]
        self.lines += ["", *notes, ""] if notes else [""]

    def write(self, wall: float) -> Path:
        """Write results.md with the total wall time; its path."""
        self.lines += [f"Total wall time: {wall:.0f} s.", ""]
        path = self.out / "results.md"
        path.write_text("\n".join(self.lines))
        return path
