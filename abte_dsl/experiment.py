"""The paper's sweeps (Fig. 6-9) as cells run on local processes or a Dask cluster.

A cell is one (method, tasks, groups, seed) run. Each finished cell becomes one row of
``results.csv``; the file is rewritten atomically after every cell, rows in cell order, so a rerun skips
the finished cells (resumption), a crash loses at most the cells in flight, and a reader never sees a
half-written file. Metrics depend only on the cell and the project's files, so the same seeds give the same
metric columns whichever executor ran them; only ``wall_s`` differs.

A rerun may only resume rows made from the same files and settings: ``settings.json`` beside the results
records a digest of every input (scenario, grammar, trees, palettes, the settings as read with this
version's defaults, auction order, energy), and a sweep with other inputs refuses the folder instead of
mixing rows from two configurations in one figure.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import textwrap
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

from . import atomic
from .errors import AbteError, Position
from .executors import NO_WORKER_DEADLINE, executor
from .plugins import Plugins
from .methods import BOUND_METHODS, Method
from .world.simulate import Metrics

METRICS = tuple(f.name for f in fields(Metrics))
LABELS = {"energy_mean_pct": "energy consumed, mean over robots (%)",
          "energy_std_pct": "energy consumed, std over robots (%)",
          "dissipation_pct": "resource dissipation (% of E0 per task)",
          "coverage_pct": "high-priority coverage (%)"}
TASK_COUNTS = tuple(range(12, 121, 4))
GROUP_COUNTS = tuple(range(1, 16))
CONFIGS = ("auction", "evolution", "fitness", "simulation", "geese")  # the scenario's settings a cell depends on


@dataclass(frozen=True, order=True)
class Cell:
    method: str  # a Method's value (as read back from results.csv)
    tasks: int
    groups: int
    seed: int


@dataclass(frozen=True)
class Experiment:
    """One figure: what varies on the x axis, what is plotted (one panel per metric), and the paper's
    stated points (drawn on the first panel)."""

    name: str
    x: str  # "tasks" or "groups"
    metrics: tuple[str, ...]
    tasks: tuple[int, ...]
    groups: tuple[int, ...]
    paper: tuple[tuple[str, float, float], ...] = ()  # (method, x, y) stated in the paper's text
    ideal: float | None = None
    methods: tuple[str, ...] = (Method.ABTE.value, Method.GREEDY.value)  # compared when --methods is not given
    figure: str = ""  # the paper's figure, for the title
    band: str | None = None  # the metric whose mean over seeds is the band (default: the std over seeds)

    def __post_init__(self) -> None:
        unknown = sorted(set(self.metrics) - set(METRICS))
        if unknown:
            raise ValueError(f"experiment {self.name} plots {unknown}, which are not metrics of a simulation")

    def cells(self, methods: Iterable[str], seeds: Iterable[int]) -> list[Cell]:
        return sorted(Cell(m, t, g, s) for m in methods for t in self.tasks for g in self.groups for s in seeds)


EXPERIMENTS = {e.name: e for e in (
    Experiment("energy-vs-tasks", "tasks", ("energy_mean_pct",), TASK_COUNTS, (3,), figure="Fig. 6",
               band="energy_std_pct"),
    Experiment("dissipation-vs-tasks", "tasks", ("dissipation_pct",), TASK_COUNTS, (3,), ideal=5.0,
               figure="Fig. 7"),
    Experiment("coverage-vs-tasks", "tasks", ("coverage_pct",), TASK_COUNTS, (3,),
               paper=((Method.ABTE, 60, 100), (Method.ABTE, 120, 50), (Method.GREEDY, 28, 100),
                      (Method.GREEDY, 120, 24.4)), figure="Fig. 8"),
    Experiment("coverage-vs-groups", "groups", ("coverage_pct",), (120,), GROUP_COUNTS,
               paper=((Method.ABTE, 7, 100), (Method.GREEDY, 12, 100)), figure="Fig. 9"),
    # Beyond the paper: Fig. 8 and 9 with the proven ceiling and the insertion auction (abte_dsl.bound).
    Experiment("coverage-bound-vs-tasks", "tasks", ("coverage_pct",), TASK_COUNTS, (3,),
               paper=(("ssi", 60, 100), ("ssi", 120, 50)), methods=BOUND_METHODS, figure="Fig. 8"),
    Experiment("coverage-bound-vs-groups", "groups", ("coverage_pct",), (120,), GROUP_COUNTS,
               paper=(("ssi", 7, 100),), methods=BOUND_METHODS, figure="Fig. 9"),
)}
# A name on the command line that runs several figures.
SUITES = {"all": ("energy-vs-tasks", "dissipation-vs-tasks", "coverage-vs-tasks", "coverage-vs-groups"),
          "coverage-bound": ("coverage-bound-vs-tasks", "coverage-bound-vs-groups")}
ROBOTS_PER_GROUP = 4  # a generated group is one robot of each of the paper's four types
PAPER_AXES = {"tasks": (3,), "groups": (120,)}  # the fixed value of the paper's sweeps: 12 robots, 120 tasks
COLOURS = {Method.ABTE: "tab:red", Method.GREEDY: "tab:blue", Method.GEESE: "tab:green",
           Method.TEAM_GE: "tab:purple", "ssi": "tab:red", "insertion": "tab:orange", "bound": "black"}

COLUMNS = (*(f.name for f in fields(Cell)), *METRICS, "wall_s")


# ------------------------------------------------------------------------------------------ results file

def read_results(path: Path, methods: Iterable[str] = ()) -> dict[Cell, dict]:
    """The rows already in ``path`` (none if it does not exist), keyed by cell; a row's method is a
    built-in one, an allocator of the bound's, or one of ``methods`` (a plugin's).

    A last row cut mid-line (no newline at its end, or too few fields) is torn -- a copy or a disk that
    stopped short, since this module only ever renames whole files into place: its cell never finished, so
    it is left out and runs again. Any other bad row is an error naming its line and column.
    """
    if not path.exists():
        return {}
    lines = read_text(path, "results.csv").splitlines(keepends=True)
    if not lines or fields_of(lines[0]) != list(COLUMNS):
        raise AbteError("results.csv has other columns than this version writes", Position(str(path), 1, 1),
                        "choose another --out folder")
    if len(lines) > 1 and is_torn(lines[-1]):
        lines.pop()
    known = tuple(dict.fromkeys((*Method, *BOUND_METHODS, *methods)))
    return dict(read_row(path, number, line, known) for number, line in enumerate(lines[1:], 2))


def read_text(path: Path, what: str) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise AbteError(f"{what} is not UTF-8 text", Position(str(path), 1, 1),
                        f"byte {err.start} cannot be read; choose another --out folder") from None
    except OSError as err:
        raise AbteError(f"cannot read {what}: {err.strerror}", Position(str(path))) from None


def fields_of(line: str) -> list[str]:
    return next(csv.reader([line]), [])


def is_torn(line: str) -> bool:
    return not line.endswith("\n") or len(fields_of(line)) < len(COLUMNS)


def read_row(path: Path, line: int, text: str, methods: tuple[str, ...]) -> tuple[Cell, dict]:
    """One row as (cell, row); the row keeps the file's text, so a rewrite leaves it byte for byte."""
    values = fields_of(text)
    if len(values) != len(COLUMNS):
        raise AbteError(f"row has {len(values)} fields, expected {len(COLUMNS)}", Position(str(path), line, 1),
                        "delete the row to rerun its cell")
    for index, (name, value) in enumerate(zip(COLUMNS, values)):
        if not valid_field(name, value, methods):
            col = 1 + sum(len(v) + 1 for v in values[:index])
            kind = f"one of {', '.join(methods)}" if name == "method" else FIELD_KINDS.get(name, "a finite number")
            raise AbteError(f"{name} is {value!r}, not {kind}",
                            Position(str(path), line, col), "delete the row to rerun its cell")
    row = dict(zip(COLUMNS, values))
    return Cell(row["method"], int(row["tasks"]), int(row["groups"]), int(row["seed"])), row


FIELD_KINDS = {"method": "a method", "tasks": "a whole number >= 1",
               "groups": "a whole number >= 1", "seed": "a whole number"}


def valid_field(name: str, value: str, methods: tuple[str, ...]) -> bool:
    if name == "method":
        return value in methods
    if not value.isascii():  # int() and float() read every script's digits
        return False
    try:
        number = float(value) if name not in FIELD_KINDS else int(value)
    except ValueError:
        return False
    return math.isfinite(number) and (name == "seed" or name not in FIELD_KINDS or number >= 1)


def write_results(path: Path, rows: Mapping[Cell, dict]) -> None:
    out = io.StringIO()
    writer = csv.DictWriter(out, COLUMNS, lineterminator="\n")
    writer.writeheader()
    for cell in sorted(rows):
        writer.writerow({**asdict(cell), **{k: rows[cell][k] for k in (*METRICS, "wall_s")}})
    atomic.write_text(path, out.getvalue())


def format_row(metrics: Mapping, wall: float) -> dict:
    """Metrics as fixed-decimal text, so the CSV text is reproducible (and a resumed row byte-identical)."""
    row = {k: (f"{float(metrics[k]):.6f}" if isinstance(metrics[k], float) else str(metrics[k])) for k in METRICS}
    row["wall_s"] = f"{wall:.3f}"
    return row


READABLE = "settings"  # settings.json's settings as read, for a reader; compared by the digests beside them


def check_settings(path: Path, settings: Mapping, fresh: bool = False) -> None:
    """Record ``settings`` in ``path``, or refuse if the folder's rows were made with other ones (a
    ``fresh`` folder, with no rows yet, takes the new settings). The digests decide (the readable copy
    under :data:`READABLE` holds paths, which may move with the project); the copy is rewritten."""
    if path.exists() and not fresh:
        old = read_settings(path)
        changed = sorted(k for k in {*old, *settings} if k != READABLE and old.get(k) != settings.get(k))
        if changed:
            raise AbteError(f"the results here were made with other inputs ({', '.join(changed)} changed)",
                            Position(str(path), 1, 1), "choose another --out folder, or delete this one")
        if old.get(READABLE) == settings.get(READABLE):
            return
    atomic.write_text(path, json.dumps(dict(settings), indent=2, sort_keys=True) + "\n")


def read_settings(path: Path) -> dict:
    try:
        old = json.loads(read_text(path, "settings.json"))
    except json.JSONDecodeError as err:
        raise AbteError(f"settings.json is not JSON: {err.msg}", Position(str(path), err.lineno, err.colno),
                        "it records which inputs made this folder's results; choose another --out folder") from None
    if not isinstance(old, dict):
        raise AbteError("settings.json is not a JSON object", Position(str(path), 1, 1),
                        "choose another --out folder")
    return old


# ------------------------------------------------------------------------------------------- executors

def run_sweep(cells: list[Cell], evaluate: Callable[[Cell], dict], results: Path, workers: int = 1,
              scheduler: str | None = None, progress: Callable[[Cell, int, int, dict], None] | None = None,
              settings: Mapping | None = None, no_worker_deadline: float = NO_WORKER_DEADLINE) -> dict[Cell, dict]:
    """Run the cells not yet in ``results``, rewriting the file after each one; return every row in it.
    ``settings`` (see :meth:`CellJob.settings`) guard the folder against resuming from other inputs; they
    are recorded only once the executor is up, so a scheduler that cannot be reached leaves nothing."""
    rows = read_results(results, {c.method for c in cells})
    todo = [c for c in cells if c not in rows]
    with executor(workers, scheduler, no_worker_deadline) as run:
        if settings is not None:
            check_settings(results.with_name("settings.json"), settings, fresh=not rows)
        for done, (cell, metrics, wall) in enumerate(run(evaluate, todo), 1):
            rows[cell] = format_row(metrics, wall)
            write_results(results, rows)
            if progress:
                progress(cell, done, len(todo), rows[cell])
    return rows


# ---------------------------------------------------------------------------------------------- plots

def series(rows: Mapping[Cell, dict], exp: Experiment, metric: str) -> dict[str, tuple[list, list, list]]:
    """Per method: x values, the mean over seeds of ``metric`` and its band, for the cells on ``exp``'s
    axes: the sample std over seeds (0 with one seed), or the mean over seeds of ``exp.band`` (Fig. 6's
    ± σ over robots). On the groups axis x is the number of robots, as the paper's Fig. 9."""
    from statistics import mean, stdev

    grouped: dict[str, dict[int, list[tuple[float, float]]]] = {}
    for cell, row in rows.items():
        if cell.tasks in exp.tasks and cell.groups in exp.groups:
            x = cell.tasks if exp.x == "tasks" else ROBOTS_PER_GROUP * cell.groups
            grouped.setdefault(cell.method, {}).setdefault(x, []).append(
                (float(row[metric]), float(row[exp.band]) if exp.band else 0.0))
    out = {}
    for method, by_x in sorted(grouped.items()):
        xs = sorted(by_x)
        values = [[v for v, _ in by_x[x]] for x in xs]
        bands = ([mean(b for _, b in by_x[x]) for x in xs] if exp.band else
                 [stdev(v) if len(v) > 1 else 0.0 for v in values])
        out[method] = (xs, [mean(v) for v in values], bands)
    return out


def x_label(rows: Mapping[Cell, dict], exp: Experiment) -> str:
    """The x axis and the fixed value of the plotted cells, read from them: "tasks (12 robots)",
    "robots (120 tasks)"."""
    fixed = sorted({c.groups * ROBOTS_PER_GROUP if exp.x == "tasks" else c.tasks for c in rows
                    if c.tasks in exp.tasks and c.groups in exp.groups})
    held = ", ".join(map(str, fixed)) or "none"
    return f"tasks ({held} robots)" if exp.x == "tasks" else f"robots ({held} tasks)"


def draw(ax, rows: Mapping[Cell, dict], exp: Experiment, metric: str) -> dict[str, str]:
    """One panel: a line and a band per method, the band's meaning in the legend; returns each method's
    colour."""
    colours, band = {}, band_meaning(rows, exp)
    for method, (xs, means, bands) in series(rows, exp, metric).items():
        line, = ax.plot(xs, means, marker="o", markersize=3, label=f"{method}, mean", color=COLOURS.get(method))
        ax.fill_between(xs, [m - s for m, s in zip(means, bands)], [m + s for m, s in zip(means, bands)],
                        color=line.get_color(), alpha=0.2, label=f"{method}, {band}" if band else None)
        colours[method] = line.get_color()
    ax.set_xlabel(x_label(rows, exp))
    ax.set_ylabel(textwrap.fill(LABELS.get(metric, metric), 34))
    ax.grid(alpha=0.3)
    return colours


def band_meaning(rows: Mapping[Cell, dict], exp: Experiment) -> str | None:
    """What a band spans, and over how many: "± σ over the 12 robots (mean over 3 seeds)", "± σ over 5
    seeds"; None when there is no band (one seed, no robots' σ)."""
    plotted = [c for c in rows if c.tasks in exp.tasks and c.groups in exp.groups]
    seeds = len({c.seed for c in plotted})
    if exp.band:
        robots = sorted({ROBOTS_PER_GROUP * c.groups for c in plotted})
        over = f"the {robots[0]} robots" if len(robots) == 1 else "the robots"
        return f"± σ over {over}" + (f" (mean over {seeds} seeds)" if seeds > 1 else "")
    return f"± σ over {seeds} seeds" if seeds > 1 else None


def title(exp: Experiment) -> str:
    """The figure's title in words: "Fig. 7: energy consumed by the number of tasks"."""
    what = " and ".join(LABELS.get(m, m).split(" (")[0].split(",")[0] for m in exp.metrics)
    words = f"{what[:1].upper()}{what[1:]} by the number of {'tasks' if exp.x == 'tasks' else 'robots'}"
    return f"{exp.figure}: {words}" if exp.figure else words


def paper_settings(rows: Mapping[Cell, dict], exp: Experiment) -> bool:
    """The plotted cells hold the paper's fixed value (12 robots, or 120 tasks)."""
    plotted = [c for c in rows if c.tasks in exp.tasks and c.groups in exp.groups]
    held = {c.groups for c in plotted} if exp.x == "tasks" else {c.tasks for c in plotted}
    return bool(plotted) and held == set(PAPER_AXES[exp.x])


def mark_paper(ax, exp: Experiment, colours: Mapping[str, str]) -> None:
    for method, x, y in exp.paper:
        x = x if exp.x == "tasks" else ROBOTS_PER_GROUP * x
        ax.plot([x], [y], marker="x", color=colours.get(method, COLOURS.get(method, "black")), markersize=9,
                mew=2, linestyle="none", label=f"{method}, the paper's value")


def plot(rows: Mapping[Cell, dict], exp: Experiment, out_dir: Path, paper: bool = True) -> list[Path]:
    """``<name>.png`` and ``<name>.svg``: one panel per metric, mean with a band per method, the paper's
    points marked when ``paper`` (the run used the paper's scenario and settings) and the plotted cells
    hold the paper's fixed value. The SVG is byte-stable (fixed hash salt, no date)."""
    return save(figure(rows, exp, paper), out_dir, exp.name)


def figure(rows: Mapping[Cell, dict], exp: Experiment, paper: bool = True):
    """The figure :func:`plot` saves."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(exp.metrics), figsize=(6.4 * len(exp.metrics), 4.2), squeeze=False)
    for i, (ax, metric) in enumerate(zip(axes[0], exp.metrics)):
        colours = draw(ax, rows, exp, metric)
        if i == 0 and paper and paper_settings(rows, exp):
            mark_paper(ax, exp, colours)
        if exp.ideal is not None:
            ax.axhline(exp.ideal, color="green", linestyle="--", label=f"ideal {exp.ideal:g} %")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.suptitle(title(exp))
    return fig


def pyplot():
    """matplotlib's pyplot, drawing off screen, its SVGs byte-stable (a fixed hash salt)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.hashsalt"] = "abte"
    return plt


def save(fig, out_dir: Path, name: str) -> list[Path]:
    """``name.png`` and ``name.svg`` (no date in it), each written whole; the figure closed."""
    fig.tight_layout()
    paths = [out_dir / f"{name}{suffix}" for suffix in (".png", ".svg")]
    for path in paths:
        buf = io.BytesIO()
        fig.savefig(buf, format=path.suffix[1:], dpi=120, bbox_inches="tight",  # no label cut at the edge
                    metadata={"Date": None} if path.suffix == ".svg" else None)
        atomic.write_bytes(path, buf.getvalue())
    fig.clf()
    pyplot().close(fig)
    return paths


def parse_range(text: str) -> tuple[int, ...]:
    """``12:120:4`` (inclusive), ``1:15`` or ``12,40,60``: positive counts, sorted, each once."""
    hint = "write START:STOP[:STEP] or a,b,c with positive whole numbers"
    try:
        parts = [int(p) for p in text.split(":" if ":" in text else ",")]
    except ValueError:
        parts = None
    if parts is None or not text.isascii():  # int() reads every script's digits: '١:٤' would be 1:4
        raise AbteError(f"'{text}' is not a range", hint=hint)
    if ":" in text:
        if len(parts) > 3 or (len(parts) == 3 and parts[2] <= 0):
            raise AbteError(f"'{text}' is not a range", hint=hint)
        start, stop, step = (parts + [1])[:3]
        parts = list(range(start, stop + 1, step))
    if not parts or min(parts) < 1:
        raise AbteError(f"'{text}' is an empty range or has a count below 1", hint=hint)
    return tuple(sorted(set(parts)))


def iter_plots(rows: Mapping[Cell, dict], names: Iterable[str], out_dir: Path,
               experiments: Iterable[Experiment] = (), paper: bool = True) -> Iterator[Path]:
    """The plots of ``names``, with ranges as given in ``experiments`` (default: the figures'); ``paper``
    says whether the sweep ran with the paper's settings (see :func:`plot`)."""
    given = {e.name: e for e in experiments}
    for name in names:
        yield from plot(rows, given.get(name, EXPERIMENTS[name]), out_dir, paper)


# ------------------------------------------------------------------------------------------- one cell

@dataclass(frozen=True)
class CellJob:
    """Runs one cell from files (so it pickles to any worker, local or remote, which must see the same
    paths): the scenario with the cell's tasks and groups, the cell's seed, the chosen method; returns
    SPEC's metrics."""

    scenario: str
    palettes: tuple[str, ...]
    command: str
    greedy: str | None = None
    order: str | None = None
    energy: float | None = None
    time_limit: float = 60.0  # the bound's solver, per cell
    grammar: str | None = None  # instead of the scenario's
    plugins: Plugins = Plugins()  # the run's plugins (a worker imports them again by name)

    def __call__(self, cell: Cell) -> dict:
        from . import pipeline
        from .world.scenario import read_scenario

        project = pipeline.read_project(self.palettes, self.command, self.greedy)
        scenario = self._grammar(read_scenario(self.scenario, tasks=cell.tasks, groups=cell.groups, energy=self.energy,
                                               plugins=self.plugins))
        if cell.method in BOUND_METHODS:  # executed with the fixed tree, trees/greedy.xml's shape
            from .bound import allocation_metrics

            return allocation_metrics(scenario, cell.method, project.command, project.greedy, project.palette,
                                      self.time_limit)
        options = pipeline.RunOptions(method=cell.method, seed=cell.seed, order=self.order)
        return pipeline.run(scenario, project, options).simulation.metrics.as_dict()

    def settings(self) -> dict:
        """What the metrics depend on besides the cell: a digest of each input file's content (so moving
        the project keeps a folder resumable), of each configuration as read (the file's settings with
        this version's defaults for the rest, so a changed default is a changed input) and the overrides."""
        from .world.scenario import read_scenario

        scenario = self._grammar(read_scenario(self.scenario, plugins=self.plugins))
        files = {"scenario": self.scenario, "grammar": str(scenario.grammar), "command": self.command,
                 "greedy": self.greedy, **{f"palette{i}": p for i, p in enumerate(self.palettes, 1)}}
        order = self.order or scenario.auction.order
        readable = {"files": files, "order": order, "energy": self.energy,
                    **{k: json.loads(json.dumps(asdict(getattr(scenario, k)), default=str)) for k in CONFIGS}}
        return {**{k: digest(Path(p).read_bytes()) if p else None for k, p in files.items()},
                **{k: digest(repr(getattr(scenario, k)).encode()) for k in CONFIGS},
                "order": order, "energy": self.energy, READABLE: readable}


    def _grammar(self, scenario):
        return scenario if self.grammar is None else replace(scenario, grammar=Path(self.grammar))


def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]
