"""The page's tree drawings: the command layer once, with its execution slot marked, and each robot's
evolved subtree alone, at graphviz's own scale so a small tree stays small and a large one readable."""

from __future__ import annotations

import os
import shutil
from concurrent.futures import ThreadPoolExecutor

from ..bt import render
from ..bt import xml as btxml
from ..bt.splice import SLOT, splice
from ..bt.tree import Node


def has_slot(doc: btxml.Document) -> bool:
    return SLOT in doc.all_trees()


def command_layer(doc: btxml.Document) -> btxml.Document:
    """``doc`` with its slot emptied again: the command tree every robot shares."""
    return splice(doc, Node("AlwaysSuccess"), doc.palette())


def subtree(doc: btxml.Document) -> btxml.Document:
    """The evolved subtree alone, as a document of its own."""
    return btxml.document(doc.tree(SLOT), SLOT)


def drawings(docs: dict[str, btxml.Document]) -> dict[str, str]:
    """Each document as inline SVG text (empty without graphviz); one ``dot`` process each, side by side."""
    if shutil.which("dot") is None or not docs:
        return {}

    def draw(doc: btxml.Document) -> str:
        svg = render.to_dot(doc, doc.palette()).pipe(format="svg").decode()
        return svg[svg.index("<svg"):]

    with ThreadPoolExecutor(min(len(docs), os.cpu_count() or 1)) as pool:
        return dict(zip(docs, pool.map(draw, docs.values())))
