"""What the commands show on the terminal: the run's summary table, the progress bars of a run and of an
experiment. Tables go to stdout, bars to stderr; both fit an 80-column terminal.

Plain text where colour would be noise: ``NO_COLOR`` set (https://no-color.org) or output that is not a
terminal (a pipe, a file, CI's log) gets no colour and no cursor movement; the bars are then printed
once, as they ended.
"""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table


def console(stderr: bool = False) -> Console:
    """A console on stdout or stderr, plain under ``NO_COLOR`` or when not a terminal."""
    stream = sys.stderr if stderr else sys.stdout
    plain = "NO_COLOR" in os.environ or not stream.isatty()
    return Console(file=stream, color_system=None if plain else "auto", highlight=not plain,
                   force_terminal=False if plain else None)


def summary_table(result, out_dir: str) -> Table:
    """The run's metrics with their units, and the time each stage took (the names and units are the
    page's, whose package the run has imported to write it)."""
    from ..pages.metrics import METRICS, value

    scenario = result.scenario
    table = Table(title=f"{scenario.name}: {len(scenario.robots)} robots, {len(scenario.tasks)} tasks",
                  caption=f"written to {out_dir}/report.html")
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_column("unit")
    metrics = result.simulation.metrics.as_dict()
    for key, (name, unit) in METRICS.items():
        table.add_row(name, value(metrics, key), unit)
    for stage, seconds in result.timings.items():
        table.add_row(f"time: {stage}", f"{seconds:.2f}", "s")
    return table


def _bars(err: Console, *columns) -> Progress:
    return Progress(TextColumn("{task.description}"), BarColumn(bar_width=24), MofNCompleteColumn(), *columns,
                    console=err, transient=False)


@contextmanager
def run_progress(err: Console, robots: int):
    """Robots evolved, then the simulation; each bar shows its own elapsed time. Yields ``hear(stage,
    detail)`` for :func:`abte_dsl.pipeline.run`."""
    with _bars(err, TimeElapsedColumn()) as progress:
        evolving = progress.add_task("evolving robots" if robots > 1 else "evolving", total=robots,
                                     visible=robots > 0)
        simulating = progress.add_task("simulating", total=1, visible=False, start=False)

        def hear(stage: str, detail: str) -> None:
            if stage == "evolved":
                progress.advance(evolving)
            elif stage == "simulation":
                progress.update(evolving, completed=robots)
                progress.start_task(simulating)
                progress.update(simulating, visible=True)
        yield hear
        progress.start_task(simulating)
        progress.update(simulating, completed=1, visible=True)


@contextmanager
def sweep_progress(err: Console, total: int):
    """An experiment's cells: done of total, time left, and the last cell's result. Yields
    ``hear(cell, done, total, row)`` for :func:`abte_dsl.experiment.run_sweep`. The bar appears with the
    first finished cell, so a sweep refused before any cell prints nothing but its error."""
    progress = _bars(err, TimeRemainingColumn(), TextColumn("{task.fields[last]}"))
    cells = progress.add_task("cells", total=total, last="")

    def hear(cell, done: int, todo: int, row: dict) -> None:
        if not progress.live.is_started:
            progress.start()
        last = (f"{cell.method} {cell.tasks} tasks {cell.groups} groups seed {cell.seed}: "
                f"coverage {float(row['coverage_pct']):.0f} %")
        progress.update(cells, completed=total - todo + done, last=last)
    try:
        yield hear
    finally:
        if progress.live.is_started:
            progress.stop()
