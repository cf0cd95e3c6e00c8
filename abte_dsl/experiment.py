"""The paper's sweeps (Fig. 6-9) as cells run on local processes or a Dask cluster.

A cell is one (method, tasks, groups, seed) run. Each finished cell becomes one row of
``results.csv``; the file is rewritten atomically after every cell, rows in cell order, so a rerun skips
the finished cells (resumption) and a crash loses at most the cells in flight. Metrics depend only on the
cell and the scenario, so the same seeds give the same metric columns whichever executor ran them; only
``wall_s`` differs.
"""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from . import atomic
from .errors import AbteError, Position

METRICS = ("energy_mean_pct", "energy_std_pct", "dissipation_pct", "coverage_pct",
           "tasks_accomplished", "tasks_timed_out", "tasks_total", "distance", "makespan")
TASK_COUNTS = tuple(range(12, 121, 4))
GROUP_COUNTS = tuple(range(1, 16))


@dataclass(frozen=True, order=True)
class Cell:
    method: str
    tasks: int
    groups: int
    seed: int


@dataclass(frozen=True)
class Experiment:
    """One figure: what varies on the x axis, what is plotted, and the paper's stated points."""

    name: str
    x: str  # "tasks" or "groups"
    metrics: tuple[str, ...]
    tasks: tuple[int, ...]
    groups: tuple[int, ...]
    ylabel: str
    paper: tuple[tuple[str, float, float], ...] = ()  # (method, x, y) stated in the paper's text
    ideal: float | None = None

    def cells(self, methods: Iterable[str], seeds: Iterable[int]) -> list[Cell]:
        return sorted(Cell(m, t, g, s) for m in methods for t in self.tasks for g in self.groups for s in seeds)


EXPERIMENTS = {e.name: e for e in (
    Experiment("energy-vs-tasks", "tasks", ("energy_mean_pct", "energy_std_pct"), TASK_COUNTS, (3,),
               "energy consumed (%)"),
    Experiment("dissipation-vs-tasks", "tasks", ("dissipation_pct",), TASK_COUNTS, (3,),
               "resource dissipation (% of E0 per task)", ideal=5.0),
    Experiment("coverage-vs-tasks", "tasks", ("coverage_pct",), TASK_COUNTS, (3,),
               "high-priority coverage (%)",
               paper=(("abte", 60, 100), ("abte", 120, 50), ("greedy", 28, 100), ("greedy", 120, 24.4))),
    Experiment("coverage-vs-groups", "groups", ("coverage_pct",), (120,), GROUP_COUNTS,
               "high-priority coverage (%)", paper=(("abte", 7, 100), ("greedy", 12, 100))),
)}

COLUMNS = (*(f.name for f in fields(Cell)), *METRICS, "wall_s")


# ------------------------------------------------------------------------------------------ results file

def read_results(path: Path) -> dict[Cell, dict]:
    """The rows already in ``path`` (none if it does not exist), keyed by cell."""
    if not path.exists():
        return {}
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) != COLUMNS:
            raise AbteError("results.csv has other columns than this version writes", Position(str(path), 1, 1),
                            "choose another --out folder")
        rows = list(reader)
    return {Cell(r["method"], int(r["tasks"]), int(r["groups"]), int(r["seed"])): r for r in rows}


def write_results(path: Path, rows: dict[Cell, dict]) -> None:
    out = io.StringIO()
    writer = csv.DictWriter(out, COLUMNS, lineterminator="\n")
    writer.writeheader()
    for cell in sorted(rows):
        writer.writerow({**asdict(cell), **{k: rows[cell][k] for k in (*METRICS, "wall_s")}})
    atomic.write_text(path, out.getvalue())


def format_row(metrics: dict, wall: float) -> dict:
    """Metrics rounded to fixed decimals, so the CSV text is reproducible."""
    row = {k: (f"{float(metrics[k]):.6f}" if isinstance(metrics[k], float) else str(metrics[k])) for k in METRICS}
    row["wall_s"] = f"{wall:.3f}"
    return row


# ------------------------------------------------------------------------------------------- executors

def timed(evaluate: Callable[[Cell], dict], cell: Cell) -> tuple[Cell, dict, float]:
    start = time.perf_counter()
    metrics = evaluate(cell)
    return cell, metrics, time.perf_counter() - start


@contextmanager
def executor(workers: int = 1, scheduler: str | None = None):
    """A function ``run(evaluate, cells)`` yielding ``(cell, metrics, wall)`` as cells finish: inline for one
    worker, local processes for several, or the Dask cluster at ``scheduler``."""
    if scheduler:
        from dask.distributed import Client, as_completed as dask_completed

        client = Client(scheduler)
        try:
            yield lambda ev, cells: (f.result() for f in dask_completed(
                [client.submit(timed, ev, c, pure=False, key=f"cell-{c.method}-{c.tasks}-{c.groups}-{c.seed}")
                 for c in cells]))
        finally:
            client.close()
    elif workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            yield lambda ev, cells: (f.result() for f in as_completed([pool.submit(timed, ev, c) for c in cells]))
    else:
        yield lambda ev, cells: (timed(ev, c) for c in cells)


def run_sweep(cells: list[Cell], evaluate: Callable[[Cell], dict], results: Path, workers: int = 1,
              scheduler: str | None = None, progress: Callable[[Cell, int, int], None] | None = None) -> dict[Cell, dict]:
    """Run the cells not yet in ``results``, rewriting the file after each one."""
    rows = read_results(results)
    todo = [c for c in cells if c not in rows]
    with executor(workers, scheduler) as run:
        for done, (cell, metrics, wall) in enumerate(run(evaluate, todo), 1):
            rows[cell] = format_row(metrics, wall)
            write_results(results, rows)
            if progress:
                progress(cell, done, len(todo))
    return rows


# ---------------------------------------------------------------------------------------------- plots

def series(rows: dict[Cell, dict], exp: Experiment, metric: str) -> dict[str, tuple[list, list, list]]:
    """Per method: x values, mean and sample std over seeds of ``metric``."""
    from statistics import mean, stdev

    grouped: dict[str, dict[int, list[float]]] = {}
    for cell, row in rows.items():
        if cell.tasks in exp.tasks and cell.groups in exp.groups:
            grouped.setdefault(cell.method, {}).setdefault(getattr(cell, exp.x), []).append(float(row[metric]))
    out = {}
    for method, by_x in sorted(grouped.items()):
        xs = sorted(by_x)
        out[method] = (xs, [mean(by_x[x]) for x in xs], [stdev(by_x[x]) if len(by_x[x]) > 1 else 0.0 for x in xs])
    return out


def plot(rows: dict[Cell, dict], exp: Experiment, out_dir: Path) -> list[Path]:
    """``<name>.png`` and ``<name>.svg``: mean with a std band per method, the paper's points marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.hashsalt"] = "abte"
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for metric in exp.metrics[:1]:
        for method, (xs, means, stds) in series(rows, exp, metric).items():
            line, = ax.plot(xs, means, marker="o", markersize=3, label=method)
            ax.fill_between(xs, [m - s for m, s in zip(means, stds)], [m + s for m, s in zip(means, stds)],
                            color=line.get_color(), alpha=0.2)
    for method, x, y in exp.paper:
        ax.plot([x], [y], marker="x", color="black", markersize=8, linestyle="none")
        ax.annotate(f"paper {method}", (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
    if exp.ideal is not None:
        ax.axhline(exp.ideal, color="gray", linestyle="--", label=f"ideal {exp.ideal:g} %")
    ax.set_xlabel("tasks" if exp.x == "tasks" else "groups of 4 robots")
    ax.set_ylabel(exp.ylabel)
    ax.set_title(exp.name)
    ax.grid(alpha=0.3)
    ax.legend()
    paths = []
    for suffix in (".png", ".svg"):
        buf = io.BytesIO()
        fig.savefig(buf, format=suffix[1:], dpi=120, metadata={"Date": None} if suffix == ".svg" else None)
        atomic.write_bytes(out_dir / f"{exp.name}{suffix}", buf.getvalue())
        paths.append(out_dir / f"{exp.name}{suffix}")
    plt.close(fig)
    return paths


def parse_range(text: str) -> tuple[int, ...]:
    """``12:120:4`` (inclusive), ``1:15`` or ``12,40,60``."""
    try:
        if ":" in text:
            parts = [int(p) for p in text.split(":")]
            start, stop, step = (parts + [1])[:3]
            return tuple(range(start, stop + 1, step))
        return tuple(int(p) for p in text.split(","))
    except ValueError:
        raise AbteError(f"'{text}' is not a range", hint="write START:STOP[:STEP] or a,b,c") from None


def iter_plots(rows: dict[Cell, dict], names: Iterable[str], out_dir: Path,
               experiments: Iterable[Experiment] = ()) -> Iterator[Path]:
    """The plots of ``names``, with ranges as given in ``experiments`` (default: the figures')."""
    given = {e.name: e for e in experiments}
    for name in names:
        yield from plot(rows, given.get(name, EXPERIMENTS[name]), out_dir)


# ------------------------------------------------------------------------------------------- one cell

@dataclass(frozen=True)
class CellJob:
    """Runs one cell from files (so it pickles to any worker, local or remote): the scenario with the cell's
    tasks and groups, the cell's seed, the chosen method; returns SPEC's metrics."""

    scenario: str
    palettes: tuple[str, ...]
    command: str
    greedy: str | None = None
    order: str | None = None

    def __call__(self, cell: Cell) -> dict:
        from . import pipeline
        from .scenario import read_scenario

        project = pipeline.read_project(self.palettes, self.command, self.greedy)
        scenario = read_scenario(self.scenario, tasks=cell.tasks, groups=cell.groups)
        options = pipeline.RunOptions(method=cell.method, seed=cell.seed, order=self.order)
        return pipeline.run(scenario, project, options).simulation.metrics.as_dict()
