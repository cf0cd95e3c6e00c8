"""docs/cli.md is true: every ``$ abte ...`` line of its ``sh`` blocks runs, and shows what the doc shows.

A block's commands run in order through click's runner, in a folder laid out like the project root (the
``project`` fixture: links to its ``grammars/``, ``scenarios/``, ``tests/`` and ``trees/``), so paths mean what they mean at the root
and what the examples write (``out/...``) lands in a temporary folder. The lines under a command are its
terminal output, stdout and stderr as the runner interleaves them: a line ``...`` stands for any number
of lines, ``...`` inside a line for any text. ``# exit N`` after a command is its exit status (default 0).
The doc also names every command and every option the CLI has.
"""

from __future__ import annotations

import glob
import re
import shlex
from dataclasses import dataclass
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from abte_dsl.cli import main

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "cli.md"
EXIT = re.compile(r"#\s*exit\s+(\d+)\s*$")
TERMINAL = {"COLUMNS": "80", "FORCE_COLOR": None, "TTY_COMPATIBLE": None, "TTY_INTERACTIVE": None}


@dataclass(frozen=True)
class Example:
    line: int  # in docs/cli.md
    command: str
    status: int
    output: tuple[str, ...]  # the lines shown under the command; empty: not checked


def blocks(text: str) -> list[tuple[int, list[str]]]:
    """``(line of the fence, lines)`` of every ``sh`` block."""
    found, inside, start, lines = [], False, 0, []
    for number, line in enumerate(text.splitlines(), 1):
        if not inside and line.strip() == "```sh":
            inside, start, lines = True, number, []
        elif inside and line.strip() == "```":
            found.append((start, lines))
            inside = False
        elif inside:
            lines.append(line)
    return found


def examples(start: int, lines: list[str]) -> list[Example]:
    """The ``$ abte ...`` commands of one block, each with its exit status and the output shown under it."""
    out: list[Example] = []
    for offset, line in enumerate(lines, start + 1):
        if line.startswith("$ "):
            status = EXIT.search(line)
            out.append(Example(offset, line[2:], int(status.group(1)) if status else 0, ()))
        elif out:
            last = out[-1]
            out[-1] = Example(last.line, last.command, last.status, last.output + (line,))
    return out


BLOCKS = [(start, examples(start, lines)) for start, lines in blocks(DOC.read_text(encoding="utf-8"))]
BLOCKS = [(start, found) for start, found in BLOCKS if found and all(e.command.startswith("abte ") for e in found)]


def pattern(shown: tuple[str, ...]) -> re.Pattern:
    """A regex for the shown lines: ``...`` alone is any lines, ``...`` in a line any text."""
    parts = []
    for line in shown:
        if line.strip() == "...":
            parts.append(r"(?:[^\n]*\n)*?")
        else:
            parts.append(".*?".join(map(re.escape, line.rstrip().split("..."))) + r"\n")
    return re.compile("".join(parts))


def argv(command: str) -> list[str]:
    """The arguments after ``abte``, with ``*`` patterns expanded as the shell does."""
    words = shlex.split(command, comments=True)[1:]
    return [w for word in words for w in (sorted(glob.glob(word)) or [word] if "*" in word else [word])]


def test_the_doc_has_runnable_examples():
    commands = {e.command.split()[1] for _, found in BLOCKS for e in found}
    assert {"check", "fmt", "grammar", "auction", "evolve", "splice", "render", "run", "simulate"} <= commands


@pytest.mark.parametrize("start, found", BLOCKS, ids=[f"line {s}: {f[0].command[:40]}" for s, f in BLOCKS])
def test_example_block_runs_as_shown(project, start, found):
    runner = CliRunner(env=TERMINAL)
    for example in found:
        result = runner.invoke(main, argv(example.command), catch_exceptions=False)
        where = f"docs/cli.md:{example.line}: $ {example.command}"
        assert result.exit_code == example.status, f"{where}\nexit {result.exit_code}\n{result.output}"
        if example.output:
            actual = "".join(line.rstrip() + "\n" for line in result.output.splitlines())
            assert pattern(example.output).fullmatch(actual), f"{where}\nshown:\n" + "\n".join(
                example.output) + f"\nactual:\n{actual}"


def commands(group: click.Group, prefix: str = "abte") -> dict[str, click.Command]:
    """Every leaf command by its full name (``abte grammar check``)."""
    found, ctx = {}, click.Context(group)
    for name in group.list_commands(ctx):
        command = group.get_command(ctx, name)
        if isinstance(command, click.Group):
            found |= commands(command, f"{prefix} {name}")
        else:
            found[f"{prefix} {name}"] = command
    return found


def sections(text: str) -> dict[str, str]:
    """``## abte ...`` sections of the doc by their heading."""
    parts = re.split(r"^## (abte [a-z ]+)\n", text, flags=re.M)
    return dict(zip(parts[1::2], parts[2::2]))


@pytest.mark.parametrize("name, command", sorted(commands(main).items()))
def test_every_command_and_option_is_documented(name, command):
    section = sections(DOC.read_text(encoding="utf-8")).get(name)
    assert section is not None, f"docs/cli.md has no section '## {name}'"
    options = [max(p.opts, key=len) for p in command.params if isinstance(p, click.Option)]
    missing = [o for o in options if f"`{o}" not in section]
    assert not missing, f"'## {name}' does not document {missing}"
