"""Comparisons of methods on fixed scenarios, seed by seed, with the spread and a paired test.

A sweep (:mod:`abte_dsl.experiment`) varies the tasks or the team; a comparison holds each scenario as it
is written and runs every method on it for seeds 1..K, so that each seed is a pair: the same world, the
same futures, two methods. ``abte experiment dynamic`` is the one shipped: ABTE's GE against the baselines
of its search (``random-search`` with the GE's budget of trees, ``generation-0``), the methods ABTE is
compared with (``greedy``, ``geese``) and a hand-written tree (``expert``), on Dynamic Disaster Rescue and
two variants of it, and on the paper's static world.

Each scenario's cells are a sweep of their own (``OUT/<scenario>/results.csv``, resumed as sweeps are), so
a comparison reuses the sweeps' executors, local or on Dask. Then, per scenario and method, each metric's
mean, sample standard deviation, minimum and maximum over the seeds, and for the pair of methods
compared (the GE and random search) the mean of the seed-by-seed differences and the two-sided p-value
of the Wilcoxon signed-rank test (SciPy's, exact for these sizes; 1.0 when every difference is zero),
into ``summary.md`` and ``summary.json``, and the coverage per seed as ``<name>.png`` and ``.svg``.
"""

from __future__ import annotations

import json
import statistics
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from . import atomic
from .experiment import Cell, CellJob, pyplot, run_sweep, save
from .methods import Method

SEARCH = (Method.ABTE, Method.RANDOM_SEARCH, Method.GENERATION_0)
DYNAMIC = (*SEARCH, Method.GREEDY, Method.GEESE, Method.EXPERT)
METRICS = ("coverage_pct", "tasks_accomplished", "energy_mean_pct")
WORDS = {"coverage_pct": "coverage (%)", "tasks_accomplished": "tasks done", "energy_mean_pct": "energy used (%)"}


@dataclass(frozen=True)
class Comparison:
    """The scenarios (file names in the project's ``scenarios/``), each with the methods run on it, and
    the pair of methods the paired test compares."""

    name: str
    scenarios: tuple[tuple[str, tuple[str, ...]], ...]
    paired: tuple[str, str] = (Method.ABTE, Method.RANDOM_SEARCH)
    title: str = ""


COMPARISONS = {c.name: c for c in (
    Comparison("dynamic", (("dynamic_rescue.xml", DYNAMIC), ("dynamic_collapses.xml", DYNAMIC),
                           ("dynamic_energy.xml", DYNAMIC), ("disaster_rescue.xml", (*SEARCH, Method.GREEDY,
                                                                                     Method.GEESE))),
               title="Dynamic Disaster Rescue: what the GE contributes"),
)}


def run_comparison(comparison: Comparison, jobs: Mapping[str, CellJob], cells: Mapping[str, list[Cell]], out: Path,
                   workers: int = 1, scheduler: str | None = None,
                   progress: Callable | None = None) -> dict[str, dict[Cell, dict]]:
    """Each scenario's cells as a sweep into ``out/<scenario>/``; every scenario's rows."""
    return {name: {c: row for c, row in run_sweep(cells[name], jobs[name], out / Path(name).stem / "results.csv",
                                                 workers, scheduler, progress, jobs[name].settings()).items()
                   if c in set(cells[name])}
            for name in cells}


def cells_of(methods, tasks: int, groups: int, seeds: int) -> list[Cell]:
    return sorted(Cell(m, tasks, groups, s) for m in methods for s in range(1, seeds + 1))


@dataclass(frozen=True)
class Spread:
    mean: float
    sd: float
    low: float
    high: float

    @classmethod
    def of(cls, values: list[float]) -> Spread:
        return cls(statistics.mean(values), statistics.stdev(values) if len(values) > 1 else 0.0, min(values),
                   max(values))


def summary(comparison: Comparison, rows: Mapping[str, Mapping[Cell, dict]]) -> dict:
    """Per scenario: each method's spread of each metric over the seeds, and the paired test."""
    out = {}
    for scenario, cells in rows.items():
        methods = {}
        for cell, row in sorted(cells.items()):
            methods.setdefault(cell.method, {}).setdefault(cell.seed, row)
        spreads = {m: {k: Spread.of([float(r[k]) for r in by_seed.values()]) for k in METRICS}
                   for m, by_seed in methods.items()}
        out[scenario] = {"seeds": sorted({c.seed for c in cells}), "methods": spreads,
                         "paired": paired(comparison.paired, methods)}
    return out


def paired(pair: tuple[str, str], methods: Mapping[str, Mapping[int, dict]], metric: str = "coverage_pct") -> dict | None:
    """The first method of ``pair`` less the second, seed by seed: their mean and the Wilcoxon p-value."""
    first, second = (methods.get(m) for m in pair)
    if not first or not second:
        return None
    seeds = sorted(first.keys() & second.keys())
    diffs = [float(first[s][metric]) - float(second[s][metric]) for s in seeds]
    return {"methods": list(pair), "metric": metric, "seeds": len(seeds), "mean_difference": statistics.mean(diffs),
            "p": wilcoxon(diffs)}


def wilcoxon(diffs: list[float]) -> float:
    """The two-sided p-value of the Wilcoxon signed-rank test of ``diffs`` against zero (SciPy's)."""
    if not any(diffs):
        return 1.0
    from scipy.stats import wilcoxon as test

    return float(test(diffs, zero_method="wilcox", alternative="two-sided").pvalue)


def table(comparison: Comparison, digest: dict) -> str:
    """The summary as Markdown: one row per scenario and method, mean ± sd (min–max) of each metric,
    then the paired test per scenario."""
    head = ["scenario", "method", *(WORDS[k] for k in METRICS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for scenario, part in digest.items():
        for method, spreads in part["methods"].items():
            cells = [f"{s.mean:.1f} ± {s.sd:.1f} ({s.low:.1f}–{s.high:.1f})" for s in spreads.values()]
            lines.append(f"| {Path(scenario).stem} | {method} | " + " | ".join(cells) + " |")
    lines += ["", "| scenario | seeds | " + f"{comparison.paired[0]} − {comparison.paired[1]}, coverage (points) | "
              "Wilcoxon p (two-sided) |", "|---|---:|---:|---:|"]
    for scenario, part in digest.items():
        test = part["paired"]
        if test:
            lines.append(f"| {Path(scenario).stem} | {test['seeds']} | {test['mean_difference']:+.1f} | {test['p']:.3g} |")
    return "\n".join(lines) + "\n"


def write_summary(comparison: Comparison, digest: dict, out: Path) -> list[Path]:
    """``summary.md``, ``summary.json`` and the plot; their paths."""
    as_json = {s: {**part, "methods": {m: {k: vars(v) for k, v in sp.items()} for m, sp in part["methods"].items()}}
               for s, part in digest.items()}
    atomic.write_text(out / "summary.md", f"# {comparison.title or comparison.name}\n\n" + table(comparison, digest))
    atomic.write_text(out / "summary.json", json.dumps(as_json, indent=2, sort_keys=True) + "\n")
    return [out / "summary.md", out / "summary.json", *plot(comparison, digest, out)]


def plot(comparison: Comparison, digest: dict, out: Path) -> list[Path]:
    """``<name>.png`` and ``.svg``: per scenario, each method's coverage per seed (points) and its mean
    (a bar), the spread over seeds as it is."""
    fig, axes = pyplot().subplots(1, len(digest), figsize=(4.2 * len(digest), 4.2), squeeze=False, sharey=True)
    for ax, (scenario, part) in zip(axes[0], digest.items()):
        methods = list(part["methods"])
        means = [part["methods"][m]["coverage_pct"].mean for m in methods]
        ax.bar(range(len(methods)), means, color="#cfd8dc", edgecolor="#455a64")
        for i, m in enumerate(methods):
            spread = part["methods"][m]["coverage_pct"]
            ax.errorbar([i], [spread.mean], yerr=[[spread.mean - spread.low], [spread.high - spread.mean]], fmt="none",
                        ecolor="#263238", capsize=3)
        ax.set_xticks(range(len(methods)), methods, rotation=35, ha="right")
        ax.set_title(f"{Path(scenario).stem} ({len(part['seeds'])} seeds)")
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel("high-priority coverage (%): mean, range over seeds")
    fig.suptitle(comparison.title or comparison.name)
    return save(fig, out, comparison.name)
