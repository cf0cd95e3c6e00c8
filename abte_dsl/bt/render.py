"""Drawing behavior trees with graphviz, in the paper's convention.

Sequence is a box with ``→``, Fallback a box with ``?``, Parallel ``⇉``; decorators show their name in a
rounded box, conditions are ellipses and actions rectangles. SubTrees are drawn inline inside a cluster;
the evolved execution layer (the ``ExecutionBehaviors`` slot by default) is a dashed cluster, so the
fixed command layer and the evolved part look different, as in the paper's Fig. 5. Node ids come from
tree paths, never from object identity, so the DOT text is stable and can be golden-tested.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import graphviz

from .. import atomic
from ..errors import AbteError, Position
from .nodes import BUILTINS, Palette
from .tree import Node
from .tree import Path as TreePath
from .xml import Document

SYMBOLS = {
    "Sequence": "→", "SequenceWithMemory": "→*", "ReactiveSequence": "R→", "AsyncSequence": "→~",
    "Fallback": "?", "ReactiveFallback": "R?", "AsyncFallback": "?~",
    "Parallel": "⇉", "ParallelAll": "⇉∀",
}
STYLE = {
    "Control": {"shape": "box", "style": "filled", "fillcolor": "#dfe8f5", "fontsize": "18"},
    "Decorator": {"shape": "box", "style": "rounded,filled", "fillcolor": "#f5ecd7"},
    "Condition": {"shape": "ellipse", "style": "filled", "fillcolor": "#e3f2df"},
    "Action": {"shape": "box", "style": "filled", "fillcolor": "#ffffff"},
    "SubTree": {"shape": "box", "style": "dashed"},
}
FORMATS = (".svg", ".png", ".dot")


def to_dot(doc: Document, palette: Palette = BUILTINS, evolved: str = "ExecutionBehaviors") -> graphviz.Digraph:
    """The graph of ``doc``'s main tree, SubTrees expanded in clusters (``evolved`` dashed)."""
    palette = doc.palette(palette)
    graph = graphviz.Digraph(doc.main or "tree", graph_attr={"ordering": "out", "rankdir": "TB", "nodesep": "0.25"},
                             node_attr={"fontname": "Helvetica", "fontsize": "12", "height": "0.3"})
    _draw(graph, doc.main_tree, (), doc, palette, evolved)
    return graph


def _draw(graph, node: Node, path: TreePath, doc: Document, palette: Palette, evolved: str) -> str:
    key = node_id(path)
    if node.tag == "SubTree":
        return _draw_subtree(graph, node, path, doc, palette, evolved)
    model = palette.get(node.tag)
    kind = model.kind if model else "Action"
    graph.node(key, label(node), **STYLE[kind])
    for i, child in enumerate(node.children):
        graph.edge(key, _draw(graph, child, path + (i,), doc, palette, evolved))
    return key


def _draw_subtree(graph, node: Node, path: TreePath, doc: Document, palette: Palette, evolved: str) -> str:
    """A SubTree is drawn as its tree inside a cluster; the edge from the parent enters the tree's root."""
    tree_id = node.get("ID")
    dashed = tree_id == evolved
    with graph.subgraph(name=f"cluster_{node_id(path)}") as cluster:
        cluster.attr(label=f"{tree_id} (evolved)" if dashed else tree_id, style="dashed" if dashed else "solid",
                     color="#b03030" if dashed else "#777777", fontname="Helvetica", fontsize="11")
        return _draw(cluster, doc.tree(tree_id), path + (0,), doc, palette, evolved)


def node_id(path: TreePath) -> str:
    return "n" + "_".join(["0", *map(str, path)])


def label(node: Node) -> str:
    text = SYMBOLS.get(node.tag, node.tag)
    name = node.get("name")
    if name and name != node.tag:
        text += f"\n{name}"
    ports = node.ports
    if ports and node.tag not in SYMBOLS:
        text += "\n" + " ".join(f"{k}={v}" for k, v in ports.items())
    return text


def render(doc: Document, output: str | Path, palette: Palette = BUILTINS, evolved: str = "ExecutionBehaviors") -> Path:
    """Write ``doc`` as ``.svg``, ``.png`` or ``.dot`` (chosen by the suffix), atomically."""
    output = Path(output)
    suffix = output.suffix.lower()
    if suffix not in FORMATS:
        raise AbteError(f"cannot render to '{output.suffix}'", Position(str(output)), "use .svg, .png or .dot")
    graph = to_dot(doc, palette, evolved)
    if suffix == ".dot":
        atomic.write_text(output, graph.source)
        return output
    if shutil.which("dot") is None:
        raise AbteError("graphviz's `dot` is not installed", Position(str(output)),
                        "install it (apt-get install graphviz, brew install graphviz) or write a .dot file")
    atomic.write_bytes(output, graph.pipe(format=suffix[1:]))
    return output
