"""The page's tree drawings: the command layer once, with its execution slot marked, and each robot's
evolved subtree alone, at graphviz's own scale so a small tree stays small and a large one readable."""

from __future__ import annotations

import re
import shutil
import subprocess
from concurrent.futures import Executor, Future

from ..bt import render
from ..bt import xml as btxml
from ..bt.splice import SLOT, splice
from ..bt.tree import Node
from ..errors import AbteError


def has_slot(doc: btxml.Document) -> bool:
    return SLOT in doc.all_trees()


def command_layer(doc: btxml.Document) -> btxml.Document:
    """``doc`` with its slot emptied again: the command tree every robot shares."""
    return splice(doc, Node("AlwaysSuccess"), doc.palette())


def subtree(doc: btxml.Document) -> btxml.Document:
    """The evolved subtree alone, as a document of its own."""
    return btxml.document(doc.tree(SLOT), SLOT)


def drawings(docs: dict[str, btxml.Document], pool: Executor) -> Future[dict[str, str]]:
    """Each document as inline SVG text, to come from ``pool`` (none without graphviz). One ``dot`` process
    draws them all: a process's start costs more than a small drawing."""
    sources = {name: render.to_dot(doc, doc.palette()).source for name, doc in docs.items()}
    return pool.submit(draw, sources if shutil.which("dot") else {})


def draw(sources: dict[str, str]) -> dict[str, str]:
    """The SVG of each distinct DOT source, by name; dot numbers the graphs after the first of its input
    (``page0,1_graph0``), which each drawing gets back as its own ``graph0``."""
    distinct = list(dict.fromkeys(sources.values()))
    if not distinct:
        return {}
    out = subprocess.run(["dot", "-Tsvg"], input="".join(distinct).encode(), check=True, capture_output=True)
    svgs = [re.sub(r'id="page\d+,\d+_graph', 'id="graph', svg[svg.index("<svg"):], count=1)
            for svg in out.stdout.decode().split("<?xml")[1:]]
    if len(svgs) != len(distinct):
        raise AbteError(f"dot drew {len(svgs)} of {len(distinct)} trees", hint=out.stderr.decode().strip())
    drawn = dict(zip(distinct, svgs))
    return {name: drawn[source] for name, source in sources.items()}
