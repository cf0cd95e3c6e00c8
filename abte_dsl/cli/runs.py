"""The commands that run a scenario: simulate, auction, evolve, run (the whole pipeline) and experiment.

Each reads a scenario, finds the project files it runs with (:mod:`.project`), and hands them to the
stage that does the work; what is here is option parsing and the tables and progress shown. The stages
are imported by the commands that run them, so defining the options imports only the names they offer
(``abte run --help`` imports no pipeline, ``abte experiment --help`` no sweep).
"""

from __future__ import annotations

import os
import shutil
import signal
import sys
from contextlib import contextmanager
from pathlib import Path

import rich_click as click

from ..command.auction import Order
from ..errors import AbteError, Position, check_choice
from ..methods import BOUND_METHODS, Method, method_names
from ..world.options import Runtime, SimulationOptions
from .project import (
    Finite,
    LazyChoice,
    Whole,
    choice,
    command_option,
    find_upwards,
    load_palette,
    load_project,
    palette_option,
    plugins,
    project_paths,
    scenario_options,
)
from .terminal import console, run_progress, summary_table, sweep_progress


def runtime_options(command):
    """``--runtime/--groot/--tick-delay``: which runtime ticks the trees in the world, and Groot2."""
    command = click.option("--tick-delay", type=Finite(0, 60), default=0.0, metavar="SECONDS",
                           help="Pause after each root tick, so Groot2 can follow the run.")(command)
    command = click.option("--groot", "groot_port", type=Whole(1, 65534), metavar="PORT",
                           help="Publish each robot's tree to Groot2 while it runs: team robot k on PORT+2k "
                                "(and the port after it), on 127.0.0.1.")(command)
    return click.option("--runtime", type=choice(Runtime),
                        help="Tick the trees in our runtime (default) or in the real BehaviorTree.CPP.")(command)


def simulation_options(runtime: str | None, groot_port: int | None, tick_delay: float, trace: bool = True,
                       failures: tuple[tuple[str, float], ...] = ()) -> SimulationOptions:
    """``--runtime/--groot/--tick-delay`` as one record. BT.CPP's own Groot2 publisher listens on every
    interface, and is told so."""
    if groot_port is not None and runtime == Runtime.BTCPP:
        click.echo("--groot with --runtime btcpp: BT.CPP's publisher listens on every network interface", err=True)
    return SimulationOptions(runtime=runtime or Runtime.OURS, trace=trace, failures=failures, groot_port=groot_port,
                             tick_delay=tick_delay)


@click.command("simulate")
@click.argument("scenario_path", metavar="SCENARIO", type=click.Path(dir_okay=False))
@click.option("--trees", "trees_dir", required=True, type=click.Path(file_okay=False),
              help="Folder of per-robot trees, <robot id>.xml; a robot without one idles.")
@click.option("--tree-id", help="Run this tree of each file instead of its main tree.")
@click.option("--allocation", type=click.Path(dir_okay=False),
              help="The allocation (abte auction --json); without it robots claim the nearest idle task.")
@click.option("--trace", "trace_path", type=click.Path(dir_okay=False), help="Write the trace as CSV here.")
@click.option("--json", "as_json", is_flag=True, help="Metrics and robots as JSON on stdout.")
@runtime_options
@scenario_options
@palette_option
def simulate_command(scenario_path: str, trees_dir: str, tree_id: str | None, allocation: str | None,
                     trace_path: str | None, as_json: bool, runtime: str | None, groot_port: int | None,
                     tick_delay: float, tasks: int | None, groups: int | None, energy: float | None,
                     palettes: tuple[str, ...]) -> None:
    """Run the given per-robot trees in the scenario's world and print the metrics.

    With --runtime btcpp the trees run in BehaviorTree.CPP with the same leaves; the metrics are the
    same, and the trace holds only the leaves' records (BT.CPP shows Python no control-node ticks)."""
    import dataclasses
    import json

    from .. import atomic
    from ..world.scenario import read_scenario
    from ..world.simulate import groot_ports, read_allocation, read_trees, simulate, trace_csv

    options = simulation_options(runtime, groot_port, tick_delay, trace=trace_path is not None)
    scenario = read_scenario(scenario_path, tasks=tasks, groups=groups, energy=energy, plugins=plugins())
    palette = load_palette(palettes, scenario_path)
    trees = read_trees(trees_dir, scenario, palette, tree_id)
    plan = read_allocation(allocation, scenario) if allocation else None
    if plan is None:
        click.echo("no --allocation: each robot claims the nearest idle task", err=True)
    for robot, port in groot_ports(scenario, trees, groot_port).items():
        click.echo(f"Groot2: {robot} on port {port}", err=True)
    result = simulate(scenario, trees, plan, palette=palette, options=options)
    if trace_path:
        atomic.write_text(trace_path, trace_csv(result.trace))
    if as_json:
        click.echo(json.dumps({"metrics": result.metrics.as_dict(),
                               "robots": [dataclasses.asdict(r) for r in result.robots],
                               "tasks": dict(result.tasks)}, indent=2))
        return
    for key, value in result.metrics.as_dict().items():
        click.echo(f"{key:18} {value:.2f}" if isinstance(value, float) else f"{key:18} {value}")


# ---------------------------------------------------------------------------------------- the pipeline

order_option = click.option("--order", type=choice(Order), metavar="ORDER",  # the choices wrap in the help text
                            help=f"Auction order: {', '.join(map(str, Order))} (default: the scenario's).")
bids_option = click.option("--bids", is_flag=True,
                           help="Keep every bid of every round, not only its summary (winner, price, runner-up, "
                                "how many bid): robots x tasks of them.")


def auction_table(allocation):
    from rich.table import Table

    table = Table(title=f"SSI auction ({allocation.order} order)")
    for column in ("robot", "type", "tasks", "won (bid, margin over the runner-up)"):
        table.add_column(column)
    rounds = {r.task.id: r for r in allocation.rounds}
    for a in allocation.assignments:
        won = ", ".join(won_cell(t.id, rounds.get(t.id)) for t in a.tasks)
        table.add_row(a.robot, a.type, str(len(a.tasks)), won)
    return table


def won_cell(task: str, sale) -> str:
    """``T3 (8.93, +4.60)``; a task won by the only bid has no runner-up: ``T3 (8.93, only bid)``."""
    if sale is None or sale.price is None:
        return task
    margin = "only bid" if sale.margin is None else f"+{sale.margin:.2f}"
    return f"{task} ({sale.price:.2f}, {margin})"


@click.command("auction")
@click.argument("scenario_path", metavar="SCENARIO", type=click.Path(dir_okay=False))
@order_option
@click.option("--json", "as_json", is_flag=True, help="The allocation as JSON on stdout.")
@bids_option
@command_option
@scenario_options
@palette_option
def auction_command(scenario_path, order, as_json, bids, command_path, palettes, **overrides) -> None:
    """Run the command layer's auction only: who won what, and by how much."""
    import json

    from ..command.layer import auction_scenario

    scenario, project = load_project(scenario_path, command_path, palettes, **overrides)
    allocation = auction_scenario(scenario, project.command, project.palette, order, bids=bids).allocation
    if as_json:
        click.echo(json.dumps(allocation.to_json(), indent=2))
        return
    console().print(auction_table(allocation))
    if allocation.unallocated:
        click.echo("unallocated (nobody can afford them): " + " ".join(t.id for t in allocation.unallocated))


@click.command("evolve")
@click.argument("scenario_path", metavar="SCENARIO", type=click.Path(dir_okay=False))
@click.option("--robot", "robot_id", required=True, help="The robot whose execution subtree to evolve.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="Write the subtree here instead of stdout.")
@click.option("--seed", type=Whole(), help="GE seed (default: the scenario's).")
@click.option("--stats", type=click.Path(dir_okay=False), help="Per-generation records (.csv or .json).")
@order_option
@command_option
@scenario_options
@palette_option
def evolve_command(scenario_path, robot_id, output, seed, stats, order, command_path, palettes, **overrides) -> None:
    """Allocate by auction, then evolve one robot's execution subtree; fitness on stderr."""
    from .. import atomic
    from ..bt import xml as btxml
    from ..command.layer import auction_scenario
    from ..ge.evolution import write_stats
    from ..ge.grammar import read_grammar
    from ..pipeline import evolve_robot, with_seed

    scenario, project = load_project(scenario_path, command_path, palettes, **overrides)
    palette = project.palette
    scenario = with_seed(scenario, seed)
    scenario.robot(robot_id)
    tasks = auction_scenario(scenario, project.command, palette, order).allocation.plan().get(robot_id, ())
    if not tasks:
        raise AbteError(f"robot {robot_id} won no task", Position(scenario_path), "nothing to evolve")
    evolved = evolve_robot(scenario, read_grammar(scenario.grammar), robot_id, tasks)
    text = btxml.node_xml(evolved.subtree(palette)) + "\n"
    click.echo(f"{robot_id}: tasks {' '.join(tasks)}; fitness {evolved.fitness:.3f}", err=True)
    if stats:
        write_stats(evolved.history, stats)
    if output:
        atomic.write_text(output, text)
    else:
        click.echo(text, nl=False)


@click.command("run")
@click.argument("scenario_path", metavar="SCENARIO", type=click.Path(dir_okay=False))
@click.option("--out", "out_dir", default="out", show_default=True, type=click.Path(file_okay=False),
              help="Output folder (replaced as a whole when the run succeeds).")
@click.option("--method", default=Method.ABTE.value, show_default=True, callback=lambda ctx, param, value:
              methods_option(ctx, param, value)[0],
              help="ABTE, or a baseline: greedy (nearest task, fixed tree), geese (GEESE: per-robot populations "
                   "evolved online), team-ge (one evolved tree for the team) or a plugin's method.")
@click.option("--seed", type=Whole(), help="GE seed (default: the scenario's).")
@click.option("--workers", type=Whole(1, 256),
              help="Processes evolving robots in parallel (default: one a core this process may use, at most one "
                   "a robot); the results are the same with any number.")
@click.option("--scheduler", metavar="ADDR",
              help="Evolve the robots on the Dask cluster at this address (e.g. tcp://host:8786), or on a local "
                   "cluster of N processes made for the run (local:N); the results are those of a local run.")
@runtime_options
@click.option("--fail", "fail", multiple=True, metavar="ROBOT@TIME", callback=lambda ctx, param, value:
              tuple(failure_option(text) for text in value),
              help="Fault injection: ROBOT fails when its clock reaches TIME; its unfinished tasks are re-auctioned.")
@click.option("--no-images", is_flag=True, help="Skip the SVG/PNG drawings (no graphviz needed).")
@click.option("--no-btlog", is_flag=True, help="Skip the robots' .btlog replays (BT.CPP's FileLogger2 files).")
@click.option("--json", "as_json", is_flag=True, help="Print the metrics as JSON instead of the summary.")
@click.option("--compare", default="", metavar="METHODS",
              callback=lambda ctx, param, value: methods_option(ctx, param, value) if value else (),
              help="Also run these baselines (e.g. greedy,geese) on the same scenario and seed, into "
                   "OUT/compare/<method>/; the report sets them side by side.")
@order_option
@bids_option
@command_option
@scenario_options
@palette_option
def run_command(scenario_path, out_dir, method, seed, workers, scheduler, runtime, groot_port, tick_delay, fail, no_images,
                no_btlog, as_json, compare, order, bids, command_path, palettes, **overrides) -> None:
    """The whole pipeline: auction, evolve, splice, draw, simulate, report."""
    import dataclasses
    import json

    from .. import atomic
    from ..pipeline import RunOptions, run
    from ..report import metrics_json, write_files

    scenario, project = load_project(scenario_path, command_path, palettes, warn=True, **overrides)
    workers = workers or min(len(os.sched_getaffinity(0)), max(1, len(scenario.robots)))
    failures = known_failures(fail, scenario)
    inputs = run_inputs(scenario_path, scenario, command_path, palettes)
    if not no_images and shutil.which("dot") is None:
        click.echo("graphviz's `dot` is not installed: writing robots/<id>.dot instead of .svg/.png "
                   "(apt-get install graphviz)", err=True)
    simulation = simulation_options(runtime, groot_port, tick_delay, failures=failures)
    if scheduler:
        from ..executors import LOCAL, check_address, local_workers

        local_workers(scheduler) if scheduler.startswith(LOCAL) else check_address(scheduler)
    options = RunOptions(method=method, seed=seed, workers=workers, order=order, bids=bids, scheduler=scheduler,
                         simulation=dataclasses.replace(simulation, btlog=not no_btlog))
    err = console(stderr=True)
    try:
        # the folder is checked (or refused) before any work, swapped in on success, removed on any failure
        with terminated_as_interrupt(), atomic.OutputFolder(out_dir, inputs) as staging:
            evolving = {Method.ABTE: len(scenario.robots), Method.RANDOM_SEARCH: len(scenario.robots),
                        Method.GENERATION_0: len(scenario.robots), Method.TEAM_GE: 1}.get(method, 0)
            with run_progress(err, evolving) as progress:
                result = run(scenario, project, options, progress)
            others = {m: compared(scenario, project, options, m, err) for m in compare if m != method}
            write_files(result, staging, project.command, project.palette, images=not no_images, compare=others)
    except KeyboardInterrupt as stop:
        err.print(f"interrupted: nothing was written to {out_dir}")
        sys.exit(143 if isinstance(stop, Terminated) else 130)
    if as_json:
        click.echo(json.dumps(metrics_json(result), indent=2))
        return
    console().print(summary_table(result, out_dir))


def compared(scenario, project, options, method: str, err):
    """A baseline's run on the same scenario, seed and simulation options, for ``--compare``."""
    from dataclasses import replace

    from ..pipeline import run

    err.print(f"comparing: {method}")
    with run_progress(err, {Method.GEESE: 1}.get(method, 0)) as progress:
        return run(scenario, project, replace(options, method=method), progress)


def run_inputs(scenario_path: str, scenario, command_path: str | None, palettes: tuple[str, ...]) -> tuple:
    """Every file a run reads, which its output folder may therefore not hold."""
    palette_files, command, greedy = project_paths(scenario_path, command_path, palettes)
    return (scenario_path, scenario.grammar, *palette_files, command, *([greedy] if greedy else []))


def known_failures(fail: tuple[tuple[str, float], ...], scenario) -> tuple[tuple[str, float], ...]:
    """``--fail`` after :func:`failure_option`, each robot one of the scenario's."""
    from ..errors import did_you_mean

    ids = [r.id for r in scenario.robots]
    for robot, _ in fail:
        if robot not in ids:
            raise AbteError(f"no robot '{robot}' in {scenario.path}", Position("--fail"),
                            did_you_mean(robot, ids, lambda s: f"'{s}'"))
    return tuple(fail)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program stands so that it cleans up as after Ctrl-C."""


@contextmanager
def terminated_as_interrupt():
    """While a run works, SIGTERM unwinds like Ctrl-C (the staging folder is removed, exit 143)."""
    def stop(signum, frame):
        raise Terminated()

    try:
        previous = signal.signal(signal.SIGTERM, stop)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def failure_option(text: str) -> tuple[str, float]:
    """``R1-1@20`` -> (robot, time), the time finite and not negative; a usage error naming ``--fail``."""
    import math

    robot, at, time = text.partition("@")
    hint = "write ROBOT@TIME, e.g. R1-1@20"
    if not robot or not at:
        raise click.BadParameter(f"{text!r} has no time ({hint})", param_hint="'--fail'")
    try:
        value = float(time)
    except ValueError:
        value = None
    if value is None or not time.isascii():  # float() reads every script's digits: '١٢' would be 12
        raise click.BadParameter(f"{time!r} in {text!r} is not a time ({hint})", param_hint="'--fail'")
    if not math.isfinite(value) or value < 0:
        raise click.BadParameter(f"{time!r} in {text!r} must be a finite time >= 0 ({hint})",
                                 param_hint="'--fail'")
    return robot, value


def range_option(ctx, param, value):
    """``--tasks-range``/``--groups-range`` parsed at the command line, so a bad range fails before any cell."""
    from ..experiment import parse_range

    try:
        return parse_range(value) if value else None
    except AbteError as err:
        raise click.BadParameter(f"{err.message} ({err.hint})") from None


def methods_option(ctx, param, value):
    """The methods of ``--methods``: the pipeline's, or the allocators of ``coverage-bound``; none given,
    each figure's own (None)."""
    if value is None:
        return None
    methods = tuple(dict.fromkeys(m.strip() for m in value.split(",") if m.strip()))
    for m in methods:
        if m in BOUND_METHODS or m in tuple(Method):
            continue
        try:
            check_choice(m, method_names(plugins()), "method", str)
        except AbteError as err:
            raise click.BadParameter(f"{err.message} ({err.hint})") from None
    if not methods:
        raise click.BadParameter("no method given")
    return methods


def experiment_names() -> list[str]:
    """What ``abte experiment NAME`` may name: a figure's sweep, a suite of them, or a comparison."""
    from ..comparison import COMPARISONS
    from ..experiment import EXPERIMENTS, SUITES

    return [*EXPERIMENTS, *SUITES, *COMPARISONS]


@click.command("experiment")
@click.argument("name", metavar="NAME", type=LazyChoice(experiment_names))
@click.option("--out", "out_dir", default="experiments", show_default=True, type=click.Path(file_okay=False),
              help="Folder for results.csv and the plots; a rerun resumes from its results.csv.")
@click.option("--scenario", "scenario_path", type=click.Path(dir_okay=False),
              help="Scenario (default: the nearest scenarios/paper_tasks.xml).")
@click.option("--methods", callback=methods_option,
              help=f"Comma-separated methods (default: the figure's; {Method.ABTE},{Method.GREEDY} for the paper's, "
                   f"{','.join(BOUND_METHODS)} for coverage-bound).")
@click.option("--seeds", type=Whole(1, 1000), default=1, show_default=True, help="Seeds 1..K per cell.")
@click.option("--tasks-range", callback=range_option,
              help="Task counts, START:STOP[:STEP] or a,b,c (default: the figure's); "
                   "the groups sweep runs at the largest.")
@click.option("--groups-range", callback=range_option,
              help="Group counts, START:STOP[:STEP] or a,b,c (default: the figure's).")
@click.option("--energy", type=Finite(min=0, max=1e12, min_open=True), help="Every robot's E0 (default: the scenario's).")
@click.option("--grammar", "grammar_path", type=click.Path(dir_okay=False),
              help="The GE's grammar (default: the scenario's).")
@click.option("--workers", type=Whole(1, 256), default=1, show_default=True, help="Local worker processes.")
@click.option("--time-limit", type=Finite(min=0, max=1e6, min_open=True), default=60.0, show_default=True,
              metavar="SECONDS", help="The bound's solver time per cell.")
@click.option("--scheduler", help="Run the cells on the Dask cluster at this address (e.g. tcp://host:8786).")
@order_option
@command_option
@palette_option
def experiment_command(name, out_dir, scenario_path, methods, seeds, tasks_range, groups_range, energy, grammar_path,
                       workers, time_limit, scheduler, order, command_path, palettes) -> None:
    """Reproduce the paper's sweeps, Figures 6-9: results.csv (one row per cell) and PNG/SVG plots.

    NAME is a figure's sweep, a suite of them, or a comparison of methods (docs/cli.md lists them all)."""
    from dataclasses import replace

    from .. import experiment
    from ..comparison import COMPARISONS
    from ..world.scenario import check_grammar_of, read_scenario

    if name in COMPARISONS:
        return compare_command(COMPARISONS[name], out_dir, scenario_path, methods, seeds, workers, scheduler, order,
                               command_path, palettes)
    scenario_path = scenario_path or find_upwards(".", "scenarios/paper_tasks.xml")
    if scenario_path is None:
        raise AbteError("no scenarios/paper_tasks.xml in this folder or above it", Position("--scenario"),
                        "pass --scenario FILE, or run in a checkout of the project, which holds the paper's")
    palette_files, command, greedy = project_paths(scenario_path, command_path, palettes)
    absolute = lambda p: str(Path(p).resolve())
    job = experiment.CellJob(absolute(scenario_path), tuple(map(absolute, palette_files)), absolute(command),
                             absolute(greedy) if greedy else None, order, energy, time_limit,
                             absolute(grammar_path) if grammar_path else None, plugins())
    chosen = [experiment.EXPERIMENTS[n] for n in experiment.SUITES.get(name, (name,))]
    methods = methods or tuple(dict.fromkeys(m for e in chosen for m in e.methods))
    if tasks_range:  # the groups sweep runs at the largest count (Fig. 9: 120, the end of Fig. 8's range)
        chosen = [replace(e, tasks=tasks_range if e.x == "tasks" else (max(tasks_range),)) for e in chosen]
    if groups_range:
        chosen = [replace(e, groups=groups_range) if e.x == "groups" else e for e in chosen]
    cells = sorted({c for e in chosen for c in e.cells(methods, range(1, seeds + 1))})
    # Bad input shows here, once, as exit 2, rather than as a failure in every worker.
    scenario = read_scenario(scenario_path, tasks=max(c.tasks for c in cells), groups=max(c.groups for c in cells),
                             energy=energy, plugins=plugins())
    check_grammar_of(scenario, load_palette(palettes, scenario_path) | scenario.plugins.models(), grammar_path)
    out = Path(out_dir)
    try:
        with sweep_progress(console(stderr=True), len(cells)) as progress:
            rows = experiment.run_sweep(cells, job, out / "results.csv", workers, scheduler, progress, job.settings())
        swept = {c: rows[c] for c in cells}  # plots show this sweep's cells, not every row the folder holds
        paper = Path(scenario_path).name == "paper_tasks.xml" and energy is None  # the paper's points only then
        for path in experiment.iter_plots(swept, [e.name for e in chosen], out, chosen, paper):
            click.echo(str(path))
    except KeyboardInterrupt:
        click.echo(f"interrupted: finished cells are in {out / 'results.csv'}; the same command resumes", err=True)
        sys.exit(130)


def compare_command(comparison, out_dir, scenario_path, methods, seeds, workers, scheduler, order, command_path,
                    palettes) -> None:
    """``abte experiment NAME`` for a comparison: every scenario's cells, then the summary and the plot.
    Its scenarios are the nearest ``scenarios/`` folder's (or ``--scenario``'s folder's)."""
    from .. import comparison as compare
    from ..experiment import CellJob
    from ..world.scenario import check_grammar_of, read_scenario

    folder = Path(scenario_path).parent if scenario_path else find_upwards(".", "scenarios")
    if folder is None:
        raise AbteError("no scenarios folder in this folder or above it", Position("--scenario"),
                        "pass --scenario FILE in the folder of the comparison's scenarios, or run in a checkout "
                        "of the project")
    absolute = lambda p: str(Path(p).resolve())
    jobs, cells = {}, {}
    for name, own in comparison.scenarios:
        path = Path(folder) / name
        scenario = read_scenario(path, plugins=plugins())  # bad input shows here, once, as exit 2
        check_grammar_of(scenario, load_palette(palettes, path) | scenario.plugins.models())
        if scenario.groups is None:
            raise AbteError("a comparison's scenario generates its team", Position(str(path)),
                            'write <team groups="G"/>: each cell reads the scenario with its tasks and groups')
        palette_files, command, greedy = project_paths(str(path), command_path, palettes)
        jobs[name] = CellJob(absolute(path), tuple(map(absolute, palette_files)), absolute(command),
                             absolute(greedy) if greedy else None, order, plugins=plugins())
        cells[name] = compare.cells_of(methods or own, len(scenario.tasks), scenario.groups, seeds)
    out = Path(out_dir)
    try:
        with sweep_progress(console(stderr=True), sum(map(len, cells.values()))) as progress:
            rows = compare.run_comparison(comparison, jobs, cells, out, workers, scheduler, progress)
    except KeyboardInterrupt:
        click.echo(f"interrupted: finished cells are in {out}/*/results.csv; the same command resumes", err=True)
        sys.exit(130)
    for path in compare.write_summary(comparison, compare.summary(comparison, rows), out):
        click.echo(str(path))
