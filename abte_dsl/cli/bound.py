"""``abte bound``: the allocation problem's proven ceiling, and the best allocation the solver found."""

from __future__ import annotations

import json
from pathlib import Path

import click

from ..errors import AbteError, Position
from .project import Finite, plugins, scenario_options


def summary(scenario, result) -> list[str]:
    """What the solve found and proved, one statement a line."""
    pct = lambda n: 100.0 * n / result.timed if result.timed else 100.0
    proof = "proven" if result.proven else "not proven: the numbers were rounded for the solver"
    scope = ("every allocation (a detour through another task never helps here)" if result.detours_never_help
             else "allocations that list only tasks done in time (a detour through another task can help here)")
    return [f"{scenario.name}: {len(scenario.robots)} robots, {len(scenario.tasks)} tasks, {result.timed} timed",
            f"found   {result.found} timed tasks in time ({pct(result.found):.1f} %), energy {result.energy:.6g}",
            f"bound   {result.bound} ({pct(result.bound):.1f} %), {proof}, over {scope}",
            f"gap     {100 * result.gap:.1f} % ({how(result)}, {result.wall:.1f} s)"]


def how(result) -> str:
    if result.status == "FIRST_BOUND_MET":
        return "the auctions' allocation meets the first bound, no search needed"
    if result.status == "TIME_LIMIT":
        return "the time limit came before the solver could start: the auctions' allocation and the first bound"
    return f"CP-SAT {result.status}"


DEFAULT_OUTPUT = "allocation.json"


@click.command("bound")
@click.argument("scenario_path", metavar="SCENARIO", type=click.Path(dir_okay=False))
@click.option("--time-limit", type=Finite(min=0, min_open=True), default=60.0, show_default=True,
              metavar="SECONDS", help="Stop the solver after this long (building the model included).")
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help=f"Write the found allocation here, in abte auction --json's format (default: {DEFAULT_OUTPUT}, "
                   "which is never replaced unless named).")
@scenario_options
def bound_command(scenario_path: str, time_limit: float, output: str, **overrides) -> None:
    """Pose the scenario's allocation to a solver: the best allocation found, the proven upper bound on
    the high-priority tasks done in time, and the gap. `abte simulate --allocation` executes the result."""
    from .. import atomic
    from ..bound import solve
    from ..world.scenario import read_scenario

    if output is None and Path(DEFAULT_OUTPUT).exists():
        raise AbteError(f"{DEFAULT_OUTPUT} exists", Position(DEFAULT_OUTPUT),
                        f"pass -o {DEFAULT_OUTPUT} to replace it, or -o FILE to write elsewhere")
    output = output or DEFAULT_OUTPUT
    scenario = read_scenario(scenario_path, plugins=plugins(), **overrides)
    result = solve(scenario, time_limit)
    atomic.write_text(output, json.dumps(result.allocation(scenario).to_json(rounds=False), indent=2) + "\n")
    for line in summary(scenario, result):
        click.echo(line)
    click.echo(f"allocation -> {output}", err=True)
