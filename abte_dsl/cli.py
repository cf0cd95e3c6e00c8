"""The ``abte`` command line. stdout carries only results; messages go to stderr.

Exit status: 0 done, 2 bad input (``path:line:col: message``, no traceback), 1 internal error.
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from . import btxml
from .errors import AbteError
from .nodes import BUILTINS, Palette, find_palette, read_palette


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


def load_palette(palettes: tuple[str, ...], near: str | Path | None = None) -> Palette:
    """Built-ins, the nearest project palette (``trees/nodes.xml`` above ``near``), then ``--palette`` files."""
    palette = BUILTINS
    found = find_palette(near) if near is not None and not palettes else None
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
