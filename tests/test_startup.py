"""``abte`` imports what a command needs: ``abte --help`` lists every command from the group's table
without importing one, and ``abte check`` loads the readers, not the pipeline. The figures are
``bench/startup.py``'s; here, what a fresh process imports, and the table against the commands."""

from __future__ import annotations

import copy
import inspect
import json
import subprocess
import sys
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from abte_dsl.cli import COMMANDS, main

ROOT = Path(__file__).resolve().parent.parent
# Run the command line as the ``abte`` script does, then write down every module the process imported.
PROBE = """
import json, sys
from abte_dsl.cli import main
try:
    main(sys.argv[2:])
except SystemExit as end:
    status = end.code
with open(sys.argv[1], "w") as out:
    json.dump({"status": status, "modules": sorted(sys.modules)}, out)
"""
STAGES = ("abte_dsl.experiment", "abte_dsl.pipeline", "abte_dsl.pages", "abte_dsl.baselines", "abte_dsl.report",
          "abte_dsl.world.simulate", "abte_dsl.runtime", "abte_dsl.team", "matplotlib")
COMMAND_MODULES = tuple(sorted({f"abte_dsl.cli.{listed.where.split(':')[0]}" for listed in COMMANDS.values()}))


def imported(tmp_path, *args: str) -> set[str]:
    """The modules ``abte ARGS`` imports, in a fresh process in the project root; it must succeed."""
    record = tmp_path / "modules.json"
    subprocess.run([sys.executable, "-c", PROBE, str(record), *args], cwd=ROOT, check=True, timeout=120,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    seen = json.loads(record.read_text())
    assert seen["status"] in (0, None), f"abte {' '.join(args)} exited {seen['status']}"
    return set(seen["modules"])


def within(modules: set[str], names) -> list[str]:
    """The modules that are one of ``names`` or inside one."""
    return sorted(m for m in modules if any(m == n or m.startswith(n + ".") for n in names))


def test_help_imports_no_command_and_no_stage(tmp_path):
    modules = imported(tmp_path, "--help")
    assert within(modules, ("abte_dsl",)) == ["abte_dsl", "abte_dsl.cli", "abte_dsl.cli.plugins", "abte_dsl.compiled",
                                             "abte_dsl.errors"]
    assert within(modules, ("rich_click",))  # the probe sees what the process imported


@pytest.mark.parametrize("args, needed, unneeded", [
    (("check", "scenarios/tiny.xml"), ("abte_dsl.cli.files", "abte_dsl.world.scenario.reader", "abte_dsl.ge.grammar"),
     ("abte_dsl.bt.xml", "abte_dsl.command", "rich.console", *STAGES)),
    (("check", "trees/command.xml"), ("abte_dsl.cli.files", "abte_dsl.bt.xml"),
     ("abte_dsl.world", "abte_dsl.ge.evolution", *STAGES)),
    (("auction", "--help"), ("abte_dsl.cli.runs", "abte_dsl.command.auction"), STAGES),
], ids=["check a scenario", "check a tree", "auction --help"])
def test_a_command_imports_what_it_needs(tmp_path, args, needed, unneeded):
    """Each imports its command's module, no other command's, and nothing of the stages it does not use."""
    modules = imported(tmp_path, *args)
    assert [n for n in needed if not within(modules, (n,))] == []
    others = [m for m in COMMAND_MODULES if m not in needed]
    assert within(modules, (*unneeded, *others)) == []


def first_paragraph(help_text: str) -> str:
    """What ``abte --help`` shows of a command's help (rich-click's rule): its first paragraph, on one line."""
    return inspect.cleandoc(help_text).split("\n\n")[0].replace("\n", " ").strip()


def test_the_table_shows_each_commands_own_help():
    ctx = click.Context(main)
    for name, listed in COMMANDS.items():
        command = main.get_command(ctx, name)
        assert command.name == name and listed.help == first_paragraph(command.help), name


def test_the_help_is_the_same_as_with_every_command_imported():
    ctx = click.Context(main)
    eager = copy.copy(main)
    eager.commands, eager.lazy = {name: main.get_command(ctx, name) for name in main.list_commands(ctx)}, {}
    runner = CliRunner(env={"COLUMNS": "100"})
    shown = runner.invoke(main, ["--help"], prog_name="abte").output
    assert shown == runner.invoke(eager, ["--help"], prog_name="abte").output
    assert all(f" {name} " in shown for name in COMMANDS)
