"""The ``abte`` command line. stdout carries only results; messages go to stderr.

Exit status: 0 done, 2 bad input (``path:line:col: message``, no traceback), 1 internal error.

The commands live with what they work on: :mod:`.files` (check, fmt, render, splice, grammar) takes
single files, :mod:`.runs` (simulate, auction, evolve, run, experiment) runs scenarios, :mod:`.team` a
real team, and :mod:`.project` finds the project files they need. This module builds the ``abte``
group from the table :data:`PANELS` and imports a command's module only when the command runs
(click's lazy group): ``abte --help`` lists every command from the table alone, and ``abte check``
loads the file commands and what checking needs, not the pipeline. So no command module imports this
one back, and ``abte`` starts in a fraction of what importing every stage takes (``bench/startup.py``).
The command line is the top stage: it may import every other one.
"""

from __future__ import annotations

import importlib
import sys
from typing import NamedTuple

import rich_click as click

from ..errors import AbteError
from .plugins import CommandPlugins


class Listed(NamedTuple):
    """A command as the group knows it before its module is imported: where it is defined
    (``module:attribute`` in this package) and the first paragraph of its help, which ``abte --help``
    shows (a test holds it to the command's own)."""

    where: str
    help: str


# The commands as a user reaches for them: running and studying, the files one edits, one stage alone.
PANELS = {
    "Run and study": {
        "run": Listed("runs:run_command", "The whole pipeline: auction, evolve, splice, draw, simulate, report."),
        "report": Listed("report:report_command", "Rebuild report.html from a run folder's files (metrics, "
                         "allocation, trace, evolution, trees)."),
        "experiment": Listed("runs:experiment_command", "Reproduce the paper's sweeps, Figures 6-9: results.csv "
                             "(one row per cell) and PNG/SVG plots."),
        "bound": Listed("bound:bound_command", "Pose the scenario's allocation to a solver: the best allocation "
                        "found, the proven upper bound on the high-priority tasks done in time, and the gap. "
                        "`abte simulate --allocation` executes the result."),
        "team": Listed("team:team_command", "Run the team, one process per robot, over the network bus: same "
                       "allocation and metrics as abte run."),
        "robot": Listed("team:robot_command", "One robot of the team as a process: handshake over the bus, evolve, "
                        "splice, mission, re-auctions."),
    },
    "Edit and check files": {
        "check": Listed("files:check", "Validate trees and scenarios (.xml) and grammars (.bnf); other names are "
                        "judged by their content."),
        "fmt": Listed("files:fmt", "Print TREE as canonical BT.CPP v4 XML (compact syntax, TreeNodesModel for every "
                      "custom node)."),
        "render": Listed("files:render", "Draw TREE with graphviz in the paper's convention."),
        "splice": Listed("files:splice_command", "Splice SUBTREE (a node element or a BT.CPP file) into COMMAND's "
                         "execution slot."),
        "grammar": Listed("files:grammar_group", "Check execution-layer grammars and sample their phenotypes."),
    },
    "Inspect one stage": {
        "auction": Listed("runs:auction_command", "Run the command layer's auction only: who won what, and by how "
                          "much."),
        "evolve": Listed("runs:evolve_command", "Allocate by auction, then evolve one robot's execution subtree; "
                         "fitness on stderr."),
        "simulate": Listed("runs:simulate_command", "Run the given per-robot trees in the scenario's world and "
                           "print the metrics."),
    },
}
COMMANDS = {name: listed for panel in PANELS.values() for name, listed in panel.items()}
LISTING = "abte.listing"  # set in a context's meta while its help is drawn


class AbteGroup(click.RichGroup):
    """Turns every :class:`AbteError` into its message on stderr and exit status 2. Usage errors stay plain
    ``Error: …`` lines (rich help, but errors a script or an editor can read), and Ctrl-C exits 130.

    The commands of ``lazy`` (name → :class:`Listed`) are imported when one is asked for by name; while
    the group's help is drawn, each not yet imported stands in as a bare command with its listed help."""

    def __init__(self, *args, lazy: dict[str, Listed] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.lazy = dict(lazy or {})

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted({*super().list_commands(ctx), *self.lazy})

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name in self.commands or name not in self.lazy:
            return super().get_command(ctx, name)
        if ctx.meta.get(LISTING):
            return click.Command(name, help=self.lazy[name].help)
        module, _, attribute = self.lazy[name].where.partition(":")
        return getattr(importlib.import_module(f"{__name__}.{module}"), attribute)

    def format_help(self, ctx: click.Context, formatter) -> None:
        ctx.meta[LISTING] = True
        try:
            super().format_help(ctx, formatter)
        finally:
            del ctx.meta[LISTING]

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        try:
            status = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click.exceptions.ClickException as err:
            err.show()
            sys.exit(err.exit_code)
        except click.exceptions.Abort:
            click.echo("interrupted", err=True)
            sys.exit(130)
        sys.exit(status if isinstance(status, int) else 0)

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except AbteError as err:
            click.echo(str(err), err=True)
            ctx.exit(2)


def panels(group):
    """The panels of :data:`PANELS` on the group, in the table's order (decorators apply last first)."""
    for title, commands in reversed(PANELS.items()):
        group = click.command_panel(title, commands=list(commands))(group)
    return group


# The help's layout (what click.rich_config would set: that decorator imports rich, which only help needs).
HELP = {"rich_help_config": click.RichHelpConfiguration(max_width=100, text_markup=None)}


@click.group(cls=AbteGroup, lazy=COMMANDS, context_settings=HELP)
@panels
@click.version_option(package_name="abte_dsl")
@click.option("--plugin", "plugin_modules", multiple=True, metavar="MODULE",
              help="Load the plugin of this module (its attribute 'plugin', or MODULE:ATTRIBUTE), beside the "
                   "installed ones and those of ABTE_PLUGINS (docs/extending.md).")
@click.pass_context
def main(ctx: click.Context, plugin_modules: tuple[str, ...]) -> None:
    """Auction-Based Behavior Tree Evolution: auction, evolve, splice, simulate."""
    ctx.obj = CommandPlugins(plugin_modules)


# What the command modules define, importable from here as before; each module imported on first use.
_EXPORTS = {
    "project": ("COMMAND_FILE", "GREEDY_FILE", "PALETTE_FILE", "command_option", "find_upwards", "load_palette",
                "load_project", "palette_option", "project_paths", "scenario_options"),
    "files": ("check", "check_file", "file_kind", "fmt", "grammar_group", "render", "splice_command"),
    "runs": ("auction_command", "evolve_command", "experiment_command", "order_option", "run_command",
             "simulate_command"),
    "report": ("report_command",),
}
_HOME = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = ["AbteGroup", "COMMANDS", "Listed", "PANELS", "main", *_HOME]


def __getattr__(name: str):
    """A name of a command module (``from abte_dsl.cli import load_project``), imported on first use."""
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_HOME[name]}"), name)
