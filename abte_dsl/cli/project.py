"""The project a command works in: the nearest ``trees/nodes.xml`` and ``trees/command.xml`` above the file
it is given (or the files named by ``--palette``/``--command``), the scenario with ``--tasks/--groups/
--energy`` applied, and the plugins the command line loads.

Where no project folder is above the file (a scenario of one's own, an installed package), the palette,
command tree and greedy tree shipped inside the package (:data:`SHIPPED`, copies of the project's
``trees/`` that a test holds equal) are used, so that ``pip install`` and a scenario anywhere work.

Shared by the command modules, so it imports none of them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from functools import cached_property
from importlib.resources import files
from pathlib import Path

import rich_click as click

from ..bt.nodes import BUILTINS, Palette
from ..errors import AbteError, Position
from ..plugins import Plugins
from .plugins import command_plugins

PALETTE_FILE = "trees/nodes.xml"
COMMAND_FILE = "trees/command.xml"
GREEDY_FILE = "trees/greedy.xml"
SHIPPED = Path(str(files("abte_dsl")))  # the package's folder: its trees/ holds the shipped files


def project_file(near: str | Path | None, relative: str) -> Path:
    """``relative`` (``trees/nodes.xml``) in the nearest project folder above ``near``, else the package's."""
    return (find_upwards(near, relative) if near is not None else None) or SHIPPED / relative


def choice(names) -> click.Choice:
    """A click choice of an enum's values (click would match an enum's member names)."""
    return click.Choice([str(name) for name in names])


class LazyChoice(click.Choice):
    """A click choice among names that a heavier module defines, asked of ``names`` the first time they
    are needed (to check a value, or to list them): defining the option imports nothing of that module."""

    def __init__(self, names: Callable[[], Iterable[str]]):
        self.names, self.case_sensitive = names, True

    @cached_property
    def choices(self) -> tuple[str, ...]:
        return tuple(self.names())


palette_option = click.option(
    "--palette", "palettes", multiple=True, type=click.Path(dir_okay=False),
    help="A <TreeNodesModel> file declaring more nodes (default: the nearest trees/nodes.xml, else the "
         "package's own).")


command_option = click.option("--command", "command_path", type=click.Path(dir_okay=False),
                              help="The command tree (default: the nearest trees/command.xml, else the package's own).")


def ascii_number(kind: click.ParamType, value, param, ctx):
    """``value`` if it is no text or ASCII text: Python's ``int`` and ``float`` read the digits of every
    script (``int('١٢')`` is 12, ``float('１.５')`` 1.5), which no option of ours means."""
    if isinstance(value, str) and not value.isascii():
        kind.fail(f"{value!r} is not a number (write the digits 0-9)", param, ctx)
    return value


class Whole(click.IntRange):
    """A :class:`click.IntRange` (no bounds unless given) of ASCII digits only."""

    def convert(self, value, param, ctx):
        return super().convert(ascii_number(self, value, param, ctx), param, ctx)


class Finite(click.FloatRange):
    """A :class:`click.FloatRange` of ASCII digits that also refuses NaN and the infinities (NaN passes
    every range test)."""

    def convert(self, value, param, ctx):
        number = super().convert(ascii_number(self, value, param, ctx), param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return number


def scenario_options(command):
    """``--tasks/--groups/--energy``: override the scenario (applied by ``read_scenario``), in the limits
    of docs/limits.md."""
    from ..world.scenario.limits import MAX_NUMBER, MAX_ROBOTS, MAX_TASKS

    command = click.option("--energy", type=Finite(0, MAX_NUMBER, min_open=True),
                           help="Every robot's initial energy E0.")(command)
    command = click.option("--groups", type=Whole(1, MAX_ROBOTS),
                           help="Replace the team by G generated groups.")(command)
    return click.option("--tasks", type=Whole(1, MAX_TASKS),
                        help="The first N listed tasks, or N generated ones.")(command)


def find_upwards(start: str | Path, relative: str) -> Path | None:
    """``relative`` (e.g. ``trees/nodes.xml``) in the folder of ``start`` or the nearest parent that has it,
    the way tools find their project's configuration."""
    here = Path(start).resolve()
    for folder in [here if here.is_dir() else here.parent, *here.parents]:
        if (folder / relative).is_file():
            return folder / relative
    return None


def plugins() -> Plugins:
    """The plugins the running command uses (:class:`~.plugins.CommandPlugins` of its group)."""
    return command_plugins().get()


def plugin_modules() -> tuple[str, ...]:
    """The modules ``--plugin`` names, for the ``abte`` processes a command starts (the environment,
    ``ABTE_PLUGINS`` included, they inherit)."""
    return command_plugins().modules


def load_palette(palettes: tuple[str, ...], near: str | Path | None = None) -> Palette:
    """Built-ins, the nearest project palette (``trees/nodes.xml`` above ``near``), then ``--palette``
    files, then the plugins' leaves."""
    from ..bt.palettes import read_palette  # it reads Groot2 projects too: trees, which a scenario's check needs not

    palette = BUILTINS
    found = project_file(near, PALETTE_FILE) if near is not None and not palettes else None
    for path in ([found] if found else []) + [Path(p) for p in palettes]:
        palette = palette | read_palette(path)
    return palette | plugins().models()


def project_paths(near: str, command_path: str | None, palettes: tuple[str, ...]) -> tuple:
    """Paths of the palette files, the command tree and the greedy tree a scenario runs with: given, or
    the nearest ``trees/…`` above it, or the package's."""
    palette_files = tuple(palettes) or (str(project_file(near, PALETTE_FILE)),)
    command = command_path or project_file(near, COMMAND_FILE)
    greedy = Path(command).parent / "greedy.xml"
    return palette_files, str(command), str(greedy) if greedy.is_file() else None


def load_project(scenario_path: str, command_path: str | None, palettes: tuple[str, ...], warn: bool = False,
                 **overrides):
    """The scenario (with ``--tasks/--groups/--energy``) and the project files it runs with, checked as
    ``abte check`` checks them (its grammar too) before any work; ``warn`` prints the warnings on stderr."""
    from dataclasses import replace

    from ..pipeline import read_project
    from ..world.scenario import check_grammar_of, read_scenario_warned

    scenario, warnings = read_scenario_warned(scenario_path, plugins=plugins(), **overrides)
    project = read_project(*project_paths(scenario_path, command_path, palettes))
    project = replace(project, palette=project.palette | scenario.plugins.models())
    warnings += check_grammar_of(scenario, project.palette)
    for warning in warnings if warn else ():
        click.echo(warning, err=True)
    return scenario, project

