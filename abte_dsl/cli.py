"""The ``abte`` command line. stdout carries only results; messages go to stderr.

Exit status: 0 done, 2 bad input (``path:line:col: message``, no traceback), 1 internal error.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import click

from . import btxml
from .errors import AbteError
from .nodes import BUILTINS, Palette, read_palette


PALETTE_FILE = "trees/nodes.xml"
COMMAND_FILE = "trees/command.xml"


class AbteGroup(click.Group):
    """Turns every :class:`AbteError` into its message on stderr and exit status 2."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except AbteError as err:
            click.echo(str(err), err=True)
            ctx.exit(2)


@click.group(cls=AbteGroup)
@click.version_option(package_name="abte_dsl")
def main() -> None:
    """Auction-Based Behavior Tree Evolution: auction, evolve, splice, simulate."""


palette_option = click.option(
    "--palette", "palettes", multiple=True, type=click.Path(dir_okay=False),
    help="A <TreeNodesModel> file declaring more nodes (default: the nearest trees/nodes.xml).")


def find_upwards(start: str | Path, relative: str) -> Path | None:
    """``relative`` (e.g. ``trees/nodes.xml``) in the folder of ``start`` or the nearest parent that has it,
    the way tools find their project's configuration."""
    here = Path(start).resolve()
    for folder in [here if here.is_dir() else here.parent, *here.parents]:
        if (folder / relative).is_file():
            return folder / relative
    return None


def load_palette(palettes: tuple[str, ...], near: str | Path | None = None) -> Palette:
    """Built-ins, the nearest project palette (``trees/nodes.xml`` above ``near``), then ``--palette`` files."""
    palette = BUILTINS
    found = find_upwards(near, PALETTE_FILE) if near is not None and not palettes else None
    for path in ([found] if found else []) + [Path(p) for p in palettes]:
        palette = palette | read_palette(path)
    return palette


def file_kind(path: Path) -> str:
    """What a file holds, judged by its content: ``grammar``, ``scenario`` or ``tree``."""
    try:
        head = path.read_bytes()[:4096].lstrip()
    except OSError as err:
        raise AbteError(f"cannot read file: {err.strerror}", btxml.Position(str(path))) from None
    if not head.startswith(b"<"):
        return "grammar"
    return "scenario" if b"<scenario" in head else "tree"


def check_file(path: Path, palette: Palette) -> list[str]:
    """Check one file; return its warnings, raise :class:`AbteError` on its first error."""
    kind = file_kind(path)
    if kind == "grammar":
        from . import grammar
        return grammar.check_file(path, palette)
    if kind == "scenario":
        from . import scenario
        return scenario.check_file(path, palette)
    btxml.read_tree(path, palette)
    return []


@main.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@palette_option
def check(files: tuple[str, ...], palettes: tuple[str, ...]) -> None:
    """Validate trees, scenarios and grammars (each judged by its content)."""
    failed = False
    for name in files:
        path = Path(name)
        try:
            warnings = check_file(path, load_palette(palettes, path))
        except AbteError as err:
            click.echo(str(err), err=True)
            failed = True
            continue
        for warning in warnings:
            click.echo(warning, err=True)
        click.echo(f"{name}: ok")
    if failed:
        sys.exit(2)


@main.command()
@click.argument("tree", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="Write here instead of stdout.")
@palette_option
def fmt(tree: str, output: str | None, palettes: tuple[str, ...]) -> None:
    """Print TREE as canonical BT.CPP v4 XML (compact syntax, TreeNodesModel for every custom node)."""
    palette = load_palette(palettes, tree)
    doc = btxml.read_tree(tree, palette)
    if output:
        btxml.write_tree(doc, output, palette)
    else:
        click.echo(btxml.to_xml(doc, palette), nl=False)


@main.command()
@click.argument("tree", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="OUT.svg, OUT.png or OUT.dot (the suffix picks the format).")
@click.option("--evolved", default="ExecutionBehaviors", show_default=True,
              help="The SubTree drawn as the evolved (dashed) part.")
@palette_option
def render(tree: str, output: str, evolved: str, palettes: tuple[str, ...]) -> None:
    """Draw TREE with graphviz in the paper's convention."""
    from . import render as drawing

    palette = load_palette(palettes, tree)
    drawing.render(btxml.read_tree(tree, palette), output, palette, evolved)


@main.command("splice")
@click.argument("command", type=click.Path(dir_okay=False))
@click.argument("subtree", type=click.Path(dir_okay=False))
@click.option("--slot", default="ExecutionBehaviors", show_default=True, help="The SubTree slot to fill.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="Write here instead of stdout.")
@palette_option
def splice_command(command: str, subtree: str, slot: str, output: str | None, palettes: tuple[str, ...]) -> None:
    """Splice SUBTREE (a node element or a BT.CPP file) into COMMAND's execution slot."""
    from .splice import read_subtree, splice

    palette = load_palette(palettes, command)
    final = splice(btxml.read_tree(command, palette), read_subtree(subtree, palette), palette, slot)
    if output:
        btxml.write_tree(final, output, palette)
    else:
        click.echo(btxml.to_xml(final, palette), nl=False)


# ---------------------------------------------------------------------------------------------- grammars

@main.group("grammar")
def grammar_group() -> None:
    """Check execution-layer grammars and sample their phenotypes."""


def _limit_options(command):
    command = click.option("--max-tree-depth", type=click.IntRange(1), default=7, show_default=True,
                           help="Deepest behavior tree a phenotype may be.")(command)
    return click.option("--max-derivation-depth", type=click.IntRange(1), default=17, show_default=True,
                        help="Deepest derivation tree.")(command)


@grammar_group.command("check")
@click.argument("path", type=click.Path(dir_okay=False))
@click.option("--samples", type=click.IntRange(0), default=100, show_default=True,
              help="Phenotypes to sample and check after the static checks.")
@click.option("--seed", type=int, default=0, show_default=True)
@_limit_options
@palette_option
def grammar_check(path: str, samples: int, seed: int, max_tree_depth: int, max_derivation_depth: int,
                  palettes: tuple[str, ...]) -> None:
    """Static checks of a grammar, then property checks on sampled phenotypes: each parses back under the
    grammar, is well-formed BT.CPP XML of palette nodes, and keeps the depth bounds."""
    import random

    from . import grammar, mapping, recogniser

    palette = load_palette(palettes, path)
    limits = mapping.Limits(max_derivation_depth, max_tree_depth)
    g = grammar.read_grammar(path)
    for warning in grammar.check_grammar(g, palette, max_derivation_depth, max_tree_depth):
        click.echo(warning, err=True)
    recog = recogniser.recogniser(g)
    size = mapping.MAX_GROWN if recog.fast else recogniser.AMBIGUOUS_SAMPLE_NODES
    genomes = mapping.sample_genomes(g, samples, random.Random(seed), limits, size)
    recogniser.check_samples(recog, genomes, palette, limits)
    bounds = f"derivation depth {max_derivation_depth}" + (f", tree depth {max_tree_depth}" if g.is_tree else "")
    xml = "are BT.CPP XML of palette nodes and " if g.is_tree else ""
    tree = f", minimum tree depth {g.min_tree_depth[g.start]}" if g.is_tree else ""
    click.echo(f"{path}: ok ({len(g.rules)} rule{'s' * (len(g.rules) != 1)}, start <{g.start}>, minimum "
               f"derivation depth {g.min_depth[g.start]}{tree}; {len(genomes)} samples parse back, "
               f"{xml}keep {bounds})")


@grammar_group.command("sample")
@click.argument("path", type=click.Path(dir_okay=False))
@click.option("-n", "count", type=click.IntRange(0), default=10, show_default=True, help="How many phenotypes.")
@click.option("--seed", type=int, default=0, show_default=True)
@_limit_options
def grammar_sample(path: str, count: int, seed: int, max_tree_depth: int, max_derivation_depth: int) -> None:
    """Print random phenotypes of a grammar, one per line."""
    import random

    from . import grammar, mapping

    limits = mapping.Limits(max_derivation_depth, max_tree_depth)
    g = grammar.read_grammar(path)
    grammar.check_grammar(g, None, max_derivation_depth, max_tree_depth)
    for phenotype in mapping.sample(g, count, random.Random(seed), limits):
        click.echo(phenotype)


def scenario_options(command):
    """``--tasks/--groups/--energy``: override the scenario (applied by ``read_scenario``)."""
    command = click.option("--energy", type=float, help="Every robot's initial energy E0.")(command)
    command = click.option("--groups", type=int, help="Replace the team by G generated groups.")(command)
    return click.option("--tasks", type=int, help="The first N listed tasks, or N generated ones.")(command)


def simulation_runtime(runtime: str | None, groot_port: int | None) -> str:
    """``--runtime``, where ``--groot`` implies ``btcpp``: only BT.CPP can publish to Groot2, so asking for
    it says which runtime is wanted; an explicit ``--runtime ours`` with it is a contradiction."""
    if groot_port is None:
        return runtime or "ours"
    if runtime not in (None, "btcpp"):
        raise click.UsageError("--groot publishes from BT.CPP: use --runtime btcpp, or leave out --groot")
    return "btcpp"


@main.command("simulate")
@click.argument("scenario_path", metavar="SCENARIO", type=click.Path(dir_okay=False))
@click.option("--trees", "trees_dir", required=True, type=click.Path(file_okay=False),
              help="Folder of per-robot trees, <robot id>.xml; a robot without one idles.")
@click.option("--tree-id", help="Run this tree of each file instead of its main tree.")
@click.option("--allocation", type=click.Path(dir_okay=False),
              help="The allocation (abte auction --json); without it robots claim the nearest idle task.")
@click.option("--trace", "trace_csv", type=click.Path(dir_okay=False), help="Write the trace as CSV here.")
@click.option("--json", "as_json", is_flag=True, help="Metrics and robots as JSON on stdout.")
@click.option("--runtime", type=click.Choice(["ours", "btcpp"]),
              help="Tick the trees in our runtime (default) or in the real BehaviorTree.CPP.")
@click.option("--groot", "groot_port", type=click.IntRange(1, 65534), metavar="PORT",
              help="Publish each robot's tree to Groot2: team robot k on PORT+2k (and the port after it). "
                   "Implies --runtime btcpp.")
@click.option("--tick-delay", type=click.FloatRange(0), default=0.0, metavar="SECONDS",
              help="Pause after each root tick, so Groot2 can follow the run.")
@scenario_options
@palette_option
def simulate_command(scenario_path: str, trees_dir: str, tree_id: str | None, allocation: str | None,
                     trace_csv: str | None, as_json: bool, runtime: str | None, groot_port: int | None,
                     tick_delay: float, tasks: int | None, groups: int | None, energy: float | None,
                     palettes: tuple[str, ...]) -> None:
    """Run the given per-robot trees in the scenario's world and print the metrics.

    With --runtime btcpp the trees run in BehaviorTree.CPP with the same leaves; the metrics are the
    same, and the trace holds only the leaves' records (BT.CPP shows Python no control-node ticks)."""
    import csv
    import dataclasses
    import io
    import json

    from . import atomic
    from .scenario import read_scenario
    from .simulate import groot_ports, read_allocation, read_trees, simulate

    runtime = simulation_runtime(runtime, groot_port)
    scenario = read_scenario(scenario_path, tasks=tasks, groups=groups, energy=energy)
    palette = load_palette(palettes, scenario_path)
    trees = read_trees(trees_dir, scenario, palette, tree_id)
    plan = read_allocation(allocation, scenario) if allocation else None
    if plan is None:
        click.echo("no --allocation: each robot claims the nearest idle task", err=True)
    for robot, port in groot_ports(scenario, trees, groot_port).items():
        click.echo(f"Groot2: {robot} on port {port}", err=True)
    result = simulate(scenario, trees, plan, claiming=plan is None, palette=palette, trace=trace_csv is not None,
                      runtime=runtime, groot_port=groot_port, tick_delay=tick_delay)
    if trace_csv:
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(["time", "robot", "node", "status", "event"])
        writer.writerows(dataclasses.astuple(r) for r in result.trace)
        atomic.write_text(trace_csv, out.getvalue())
    if as_json:
        click.echo(json.dumps({"metrics": result.metrics.as_dict(),
                               "robots": [dataclasses.asdict(r) for r in result.robots],
                               "tasks": dict(result.tasks)}, indent=2))
        return
    for key, value in result.metrics.as_dict().items():
        click.echo(f"{key:18} {value:.2f}" if isinstance(value, float) else f"{key:18} {value}")


# ---------------------------------------------------------------------------------------- the pipeline

command_option = click.option("--command", "command_path", type=click.Path(dir_okay=False),
                              help="The command tree (default: the nearest trees/command.xml).")
order_option = click.option("--order", type=click.Choice(["priority", "listed", "global"]),
                            help="Auction order (default: the scenario's).")


GREEDY_FILE = "trees/greedy.xml"


def project_paths(near: str, command_path: str | None, palettes: tuple[str, ...]) -> tuple:
    """Paths of the palette files, the command tree and the greedy tree a scenario runs with: given, or
    the nearest ``trees/…`` above it."""
    palette_files = tuple(palettes) or tuple(str(p) for p in [find_upwards(near, PALETTE_FILE)] if p)
    command = command_path or find_upwards(near, COMMAND_FILE)
    if command is None:
        raise AbteError(f"no {COMMAND_FILE} above this scenario", btxml.Position(near), "pass --command FILE")
    greedy = Path(command).parent / "greedy.xml"
    return palette_files, str(command), str(greedy) if greedy.is_file() else None


def load_project(scenario_path: str, command_path: str | None, palettes: tuple[str, ...], **overrides):
    """The scenario (with ``--tasks/--groups/--energy``) and the project files it runs with."""
    from .pipeline import read_project
    from .scenario import read_scenario

    scenario = read_scenario(scenario_path, **overrides)
    return scenario, read_project(*project_paths(scenario_path, command_path, palettes))


def auction_table(allocation) -> "rich.table.Table":
    from rich.table import Table

    table = Table(title=f"SSI auction ({allocation.order} order)")
    for column in ("robot", "type", "tasks", "won (bid, margin over the runner-up)"):
        table.add_column(column)
    rounds = {r.task.id: r for r in allocation.rounds}
    for a in allocation.assignments:
        won = ", ".join(f"{t.id} ({rounds[t.id].price:.2f}, +{rounds[t.id].margin:.2f})" if t.id in rounds else t.id
                        for t in a.tasks)
        table.add_row(a.robot, a.type, str(len(a.tasks)), won)
    return table


@main.command("auction")
@click.argument("scenario_path", metavar="SCENARIO", type=click.Path(dir_okay=False))
@order_option
@click.option("--json", "as_json", is_flag=True, help="The allocation as JSON on stdout.")
@command_option
@scenario_options
@palette_option
def auction_command(scenario_path, order, as_json, command_path, palettes, **overrides) -> None:
    """Run the command layer's auction only: who won what, and by how much."""
    import json

    from rich.console import Console

    from .command import auction_scenario

    scenario, project = load_project(scenario_path, command_path, palettes, **overrides)
    allocation = auction_scenario(scenario, project.command, project.palette, order).allocation
    if as_json:
        click.echo(json.dumps(allocation.to_json(), indent=2))
        return
    Console(width=160).print(auction_table(allocation))
    if allocation.unallocated:
        click.echo("unallocated (nobody can afford them): " + " ".join(t.id for t in allocation.unallocated))


@main.command("evolve")
@click.argument("scenario_path", metavar="SCENARIO", type=click.Path(dir_okay=False))
@click.option("--robot", "robot_id", required=True, help="The robot whose execution subtree to evolve.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="Write the subtree here instead of stdout.")
@click.option("--seed", type=int, help="GE seed (default: the scenario's).")
@click.option("--stats", type=click.Path(dir_okay=False), help="Per-generation records (.csv or .json).")
@order_option
@command_option
@scenario_options
@palette_option
def evolve_command(scenario_path, robot_id, output, seed, stats, order, command_path, palettes, **overrides) -> None:
    """Allocate by auction, then evolve one robot's execution subtree; fitness on stderr."""
    from . import atomic
    from .command import auction_scenario
    from .evolution import write_stats
    from .grammar import read_grammar
    from .pipeline import evolve_robot, with_seed

    scenario, project = load_project(scenario_path, command_path, palettes, **overrides)
    palette = project.palette
    scenario = with_seed(scenario, seed)
    scenario.robot(robot_id)
    tasks = auction_scenario(scenario, project.command, palette, order).allocation.plan().get(robot_id, ())
    if not tasks:
        raise AbteError(f"robot {robot_id} won no task", btxml.Position(scenario_path), "nothing to evolve")
    evolved = evolve_robot(scenario, read_grammar(scenario.grammar), robot_id, tasks)
    text = btxml.node_xml(btxml.parse_fragment(evolved.phenotype, palette)) + "\n"
    click.echo(f"{robot_id}: tasks {' '.join(tasks)}; fitness {evolved.fitness:.3f}", err=True)
    if stats:
        write_stats(evolved.history, stats)
    if output:
        atomic.write_text(output, text)
    else:
        click.echo(text, nl=False)


@main.command("run")
@click.argument("scenario_path", metavar="SCENARIO", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", default="out", show_default=True, type=click.Path(file_okay=False),
              help="Output folder (replaced as a whole when the run succeeds).")
@click.option("--method", type=click.Choice(["abte", "greedy", "geese"]), default="abte", show_default=True,
              help="ABTE, or a baseline: greedy (nearest task, fixed tree) or geese (one evolved tree for the team).")
@click.option("--seed", type=int, help="GE seed (default: the scenario's).")
@click.option("--workers", type=click.IntRange(1), default=1, show_default=True,
              help="Processes evolving robots in parallel.")
@click.option("--runtime", type=click.Choice(["ours", "btcpp"]), default="ours", show_default=True,
              help="Execute the final trees in our runtime or in the real BT.CPP.")
@click.option("--fail", "fail", multiple=True, metavar="ROBOT@TIME",
              help="Fault injection: ROBOT fails when its clock reaches TIME; its unfinished tasks are re-auctioned.")
@click.option("--no-images", is_flag=True, help="Skip the SVG/PNG drawings (no graphviz needed).")
@click.option("--json", "as_json", is_flag=True, help="Print the metrics as JSON instead of the summary.")
@order_option
@command_option
@scenario_options
@palette_option
def run_command(scenario_path, out_dir, method, seed, workers, runtime, fail, no_images, as_json, order, command_path,
                palettes, **overrides) -> None:
    """The whole pipeline: auction, evolve, splice, draw, simulate, report."""
    import json

    from rich.console import Console

    from .pipeline import RunOptions, run
    from .report import metrics_json, write_run

    scenario, project = load_project(scenario_path, command_path, palettes, **overrides)
    failures = tuple(parse_failure(text, scenario) for text in fail)
    if not no_images and shutil.which("dot") is None:
        click.echo("graphviz's `dot` is not installed: writing robots/<id>.dot instead of .svg/.png "
                   "(apt-get install graphviz)", err=True)
    options = RunOptions(method=method, seed=seed, workers=workers, order=order, runtime=runtime, failures=failures)
    err = Console(stderr=True)
    try:
        with progress_bars(err, {"abte": len(scenario.robots), "geese": 1}.get(method, 0)) as progress:
            result = run(scenario, project, options, progress)
        write_run(result, out_dir, project.command, project.palette, images=not no_images)
    except KeyboardInterrupt:
        err.print(f"interrupted: nothing was written to {out_dir}")
        sys.exit(130)
    if as_json:
        click.echo(json.dumps(metrics_json(result), indent=2))
        return
    Console(width=160).print(summary_table(result, out_dir))


def parse_failure(text: str, scenario) -> tuple[str, float]:
    """``R1-1@20`` -> (robot, time)."""
    robot, _, at = text.partition("@")
    try:
        scenario.robot(robot)
        return robot, float(at)
    except ValueError:
        raise AbteError(f"--fail {text}: '{at}' is not a time", hint="write ROBOT@TIME, e.g. R1-1@20") from None


def progress_bars(console, robots: int):
    """Rich progress on stderr: robots evolved, then the simulation."""
    from contextlib import contextmanager

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    @contextmanager
    def bars():
        with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                      console=console, transient=False) as progress:
            evolving = progress.add_task("evolving robots" if robots > 1 else "evolving", total=robots,
                                         visible=robots > 0)
            simulating = progress.add_task("simulating", total=1, visible=False)

            def hear(stage: str, detail: str) -> None:
                if stage == "evolved":
                    progress.advance(evolving)
                elif stage == "simulation":
                    progress.update(evolving, completed=robots)
                    progress.update(simulating, visible=True)
            yield hear
            progress.update(simulating, completed=1, visible=True)
    return bars()


def summary_table(result, out_dir: str):
    from rich.table import Table

    table = Table(title=f"{result.scenario.name}: {len(result.scenario.robots)} robots, "
                        f"{len(result.scenario.tasks)} tasks -> {out_dir}/")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in result.simulation.metrics.as_dict().items():
        table.add_row(key, f"{value:.2f}" if isinstance(value, float) else str(value))
    for stage, seconds in result.timings.items():
        table.add_row(f"time: {stage}", f"{seconds:.2f} s")
    return table


def range_option(ctx, param, value):
    """``--tasks-range``/``--groups-range`` parsed at the command line, so a bad range fails before any cell."""
    from . import experiment

    try:
        return experiment.parse_range(value) if value else None
    except AbteError as err:
        raise click.BadParameter(f"{err.message} ({err.hint})") from None


def methods_option(ctx, param, value):
    from .errors import did_you_mean
    from .pipeline import METHODS

    methods = tuple(dict.fromkeys(m.strip() for m in value.split(",") if m.strip()))
    for m in methods:
        if m not in METHODS:
            hint = did_you_mean(m, METHODS) or f"choose from {', '.join(METHODS)}"
            raise click.BadParameter(f"unknown method '{m}' ({hint})")
    if not methods:
        raise click.BadParameter("no method given")
    return methods


@main.command("experiment")
@click.argument("name", type=click.Choice(["energy-vs-tasks", "dissipation-vs-tasks", "coverage-vs-tasks",
                                           "coverage-vs-groups", "all"]))
@click.option("--out", "out_dir", default="experiments", show_default=True, type=click.Path(file_okay=False),
              help="Folder for results.csv and the plots; a rerun resumes from its results.csv.")
@click.option("--scenario", "scenario_path", type=click.Path(dir_okay=False),
              help="Scenario (default: the nearest scenarios/paper_tasks.xml).")
@click.option("--methods", default="abte,greedy", show_default=True, callback=methods_option,
              help="Comma-separated methods.")
@click.option("--seeds", type=click.IntRange(1), default=1, show_default=True, help="Seeds 1..K per cell.")
@click.option("--tasks-range", callback=range_option,
              help="Task counts, START:STOP[:STEP] or a,b,c (default: the figure's); "
                   "the groups sweep runs at the largest.")
@click.option("--groups-range", callback=range_option,
              help="Group counts, START:STOP[:STEP] or a,b,c (default: the figure's).")
@click.option("--energy", type=click.FloatRange(min=0, min_open=True), help="Every robot's E0 (default: the scenario's).")
@click.option("--workers", type=click.IntRange(1), default=1, show_default=True, help="Local worker processes.")
@click.option("--scheduler", help="Run the cells on the Dask cluster at this address (e.g. tcp://host:8786).")
@order_option
@command_option
@palette_option
def experiment_command(name, out_dir, scenario_path, methods, seeds, tasks_range, groups_range, energy, workers,
                       scheduler, order, command_path, palettes) -> None:
    """Reproduce the paper's sweeps, Figures 6-9: results.csv (one row per cell) and PNG/SVG plots."""
    from dataclasses import replace

    from rich.console import Console

    from . import experiment
    from .scenario import read_scenario

    scenario_path = scenario_path or find_upwards(".", "scenarios/paper_tasks.xml")
    if scenario_path is None:
        raise AbteError("no scenarios/paper_tasks.xml here", hint="pass --scenario FILE")
    palette_files, command, greedy = project_paths(scenario_path, command_path, palettes)
    absolute = lambda p: str(Path(p).resolve())
    job = experiment.CellJob(absolute(scenario_path), tuple(map(absolute, palette_files)), absolute(command),
                             absolute(greedy) if greedy else None, order, energy)
    names = [n for n in experiment.EXPERIMENTS if n != "all"] if name == "all" else [name]
    chosen = [experiment.EXPERIMENTS[n] for n in names]
    if tasks_range:  # the groups sweep runs at the largest count (Fig. 9: 120, the end of Fig. 8's range)
        chosen = [replace(e, tasks=tasks_range if e.x == "tasks" else (max(tasks_range),)) for e in chosen]
    if groups_range:
        chosen = [replace(e, groups=groups_range) if e.x == "groups" else e for e in chosen]
    cells = sorted({c for e in chosen for c in e.cells(methods, range(1, seeds + 1))})
    # Bad input shows here, once, as exit 2, rather than as a failure in every worker.
    read_scenario(scenario_path, tasks=max(c.tasks for c in cells), groups=max(c.groups for c in cells), energy=energy)
    out = Path(out_dir)
    err = Console(stderr=True)
    rows = experiment.run_sweep(cells, job, out / "results.csv", workers, scheduler,
                                lambda cell, done, total: err.print(f"[{done}/{total}] {cell}"), job.settings())
    swept = {c: rows[c] for c in cells}  # plots show this sweep's cells, not every row the folder holds
    for path in experiment.iter_plots(swept, [e.name for e in chosen], out, chosen):
        click.echo(str(path))
