"""The commands that work on one file at a time: check, fmt, render, splice, and the grammar group.

None of them needs a scenario; each finds its node palette near the file it is given. Each imports the
readers it uses when it runs (``abte check`` of a scenario loads no tree reader).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import rich_click as click

from .. import atomic
from ..bt.nodes import Palette
from ..errors import AbteError, Position
from .project import Whole, load_palette, palette_option, plugins


GRAMMAR_START = re.compile(rb"\A\s*(?:#[^\n]*\s*)*<[^<>|\s\"']+>\s*::=")
XML_TOP = re.compile(rb"(?:\s+|<\?.*?\?>|<!--.*?-->)*<([A-Za-z_][\w.:-]*)", re.S)


def file_kind(path: Path) -> str:
    """What a file holds: ``grammar`` for ``.bnf``, ``scenario`` or ``tree`` for ``.xml`` (by its top
    element); for any other name, judged by its content, and refused when it is none of these."""
    from ..bt.xmlsafe import MAX_BYTES, as_utf8

    suffix = path.suffix.lower()
    if suffix == ".bnf":
        return "grammar"
    head = as_utf8(atomic.read_bytes(path, MAX_BYTES)[:4096], partial=True).removeprefix(b"\xef\xbb\xbf")
    if suffix != ".xml" and GRAMMAR_START.match(head):
        return "grammar"
    top = XML_TOP.match(head)
    if suffix == ".xml" or top or head.startswith(b"<?xml"):
        return "scenario" if top and top[1] == b"scenario" else "tree"
    raise AbteError("neither a tree, a scenario nor a grammar", Position(str(path)),
                    "abte check reads trees and scenarios (.xml) and grammars (.bnf)")


def check_file(path: Path, palette: Palette) -> list[str]:
    """Check one file; return its warnings, raise :class:`AbteError` with every error found."""
    kind = file_kind(path)
    if kind == "grammar":
        from ..ge import grammar
        return grammar.check_file(path, palette)
    if kind == "scenario":
        from ..world import scenario
        return scenario.check_file(path, palette, plugins())
    from ..bt import xml as btxml
    return list(btxml.read_tree(path, palette).warnings)


@click.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@palette_option
def check(files: tuple[str, ...], palettes: tuple[str, ...]) -> None:
    """Validate trees and scenarios (.xml) and grammars (.bnf); other names are judged by their content."""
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


@click.command()
@click.argument("tree", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="Write here instead of stdout.")
@palette_option
def fmt(tree: str, output: str | None, palettes: tuple[str, ...]) -> None:
    """Print TREE as canonical BT.CPP v4 XML (compact syntax, TreeNodesModel for every custom node)."""
    from ..bt import xml as btxml

    palette = load_palette(palettes, tree)
    doc = btxml.read_tree(tree, palette)
    if output:
        btxml.write_tree(doc, output, palette)
    else:
        click.echo(btxml.to_xml(doc, palette), nl=False)


@click.command()
@click.argument("tree", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="OUT.svg, OUT.png or OUT.dot (the suffix picks the format).")
@click.option("--evolved", default="ExecutionBehaviors", show_default=True,
              help="The SubTree drawn as the evolved (dashed) part.")
@palette_option
def render(tree: str, output: str, evolved: str, palettes: tuple[str, ...]) -> None:
    """Draw TREE with graphviz in the paper's convention."""
    from ..bt import render as drawing
    from ..bt import xml as btxml

    palette = load_palette(palettes, tree)
    drawing.render(btxml.read_tree(tree, palette), output, palette, evolved)


@click.command("splice")
@click.argument("command", type=click.Path(dir_okay=False))
@click.argument("subtree", type=click.Path(dir_okay=False))
@click.option("--slot", default="ExecutionBehaviors", show_default=True, help="The SubTree slot to fill.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="Write here instead of stdout.")
@palette_option
def splice_command(command: str, subtree: str, slot: str, output: str | None, palettes: tuple[str, ...]) -> None:
    """Splice SUBTREE (a node element or a BT.CPP file) into COMMAND's execution slot."""
    from ..bt import xml as btxml
    from ..bt.splice import read_subtree, splice

    palette = load_palette(palettes, command)
    final = splice(btxml.read_tree(command, palette), read_subtree(subtree, palette), palette, slot)
    if output:
        btxml.write_tree(final, output, palette)
    else:
        click.echo(btxml.to_xml(final, palette), nl=False)


# ---------------------------------------------------------------------------------------------- grammars

@click.group("grammar")
def grammar_group() -> None:
    """Check execution-layer grammars and sample their phenotypes."""


MAX_SAMPLES = 100_000


def _limit_options(command):
    from ..ge.grammar import DERIVATION_DEPTH_LIMIT, TREE_DEPTH_LIMIT

    command = click.option("--max-tree-depth", type=Whole(1, TREE_DEPTH_LIMIT), default=7, show_default=True,
                           help="Deepest behavior tree a phenotype may be.")(command)
    return click.option("--max-derivation-depth", type=Whole(1, DERIVATION_DEPTH_LIMIT), default=17,
                        show_default=True, help="Deepest derivation tree.")(command)


@grammar_group.command("check")
@click.argument("path", type=click.Path(dir_okay=False))
@click.option("--samples", type=Whole(0, MAX_SAMPLES), default=100, show_default=True,
              help="Phenotypes to sample and check after the static checks.")
@click.option("--seed", type=Whole(), default=0, show_default=True)
@_limit_options
@palette_option
def grammar_check(path: str, samples: int, seed: int, max_tree_depth: int, max_derivation_depth: int,
                  palettes: tuple[str, ...]) -> None:
    """Static checks of a grammar, then property checks on sampled phenotypes: each parses back under the
    grammar, is well-formed BT.CPP XML of palette nodes, and keeps the depth bounds."""
    import random

    from ..ge import grammar, mapping, recogniser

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
@click.option("-n", "count", type=Whole(0, MAX_SAMPLES), default=10, show_default=True, help="How many phenotypes.")
@click.option("--seed", type=Whole(), default=0, show_default=True)
@_limit_options
def grammar_sample(path: str, count: int, seed: int, max_tree_depth: int, max_derivation_depth: int) -> None:
    """Print random phenotypes of a grammar, one per line."""
    import random

    from ..ge import grammar, mapping

    limits = mapping.Limits(max_derivation_depth, max_tree_depth)
    g = grammar.read_grammar(path)
    grammar.check_grammar(g, None, max_derivation_depth, max_tree_depth)
    for phenotype in mapping.sample(g, count, random.Random(seed), limits):
        click.echo(phenotype)

