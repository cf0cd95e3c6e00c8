"""The one phenotype parser: an evolved tree's XML, as the grammar writes it, back into a :class:`Node`.

A phenotype is the GE's output and is parsed once per new individual, so the grammar's own form (tags
back to back, no attributes, no whitespace) takes a fast path without lxml: the text splits at ``>``
into ``<Tag``, ``</Tag`` and ``<Tag/``, and each piece is one dictionary lookup. Anything else, and
anything wrong, goes through :func:`~abte_dsl.bt.xml.parse_fragment`, the full checked parser, for its
checks and messages; the fast path accepts only what that accepts, and builds the same tree.

May import: ``errors``, ``atomic`` and ``bt`` itself.
"""

from __future__ import annotations

from .nodes import Palette
from .tree import Node
from .xml import parse_fragment


class PhenotypeParser:
    """``PhenotypeParser(palette)(text) -> Node``, with the palette's lookup table built once."""

    def __init__(self, palette: Palette):
        self.palette = palette
        self.tokens = _tokens(palette)

    def __call__(self, text: str) -> Node:
        node = _parse_compact(text, self.tokens)
        return node if node is not None else parse_fragment(text, self.palette)


def parse_phenotype(text: str, palette: Palette) -> Node:
    """One phenotype; :class:`PhenotypeParser` for many with the same palette."""
    return PhenotypeParser(palette)(text)


def _tokens(palette: Palette) -> dict[str, tuple[str, int, float] | str | Node]:
    """What each piece of a compact phenotype is: an opening tag (``(tag, least, most)`` children), a
    closing one (the tag) or a leaf (one shared, immutable :class:`Node`). Only for nodes that need no
    attribute and have no special child rule; other tags are absent, so they take the full parser."""
    tokens: dict[str, tuple[str, int, float] | str | Node] = {}
    for tag, model in palette.items():
        least, most = model.children_range
        if model.ports or model.min_children is not None or model.max_children is not None or not tag.isidentifier():
            continue
        tokens[f"<{tag}"], tokens[f"</{tag}"] = (tag, least, float("inf") if most is None else most), tag
        if least == 0:
            tokens[f"<{tag}/"] = Node(tag)
    return tokens


def _parse_compact(text: str, tokens: dict) -> Node | None:
    """Tags back to back, nothing between them, one lookup per tag; ``None`` for anything else."""
    parts = text.split(">")
    if parts.pop():
        return None
    stack: list = []  # (what the open tag maps to, the children of its parent so far)
    kids: list[Node] = []
    for part in parts:
        entry = tokens.get(part)
        if entry is None:
            return None
        if entry.__class__ is Node:
            kids.append(entry)
        elif entry.__class__ is tuple:
            stack.append((entry, kids))
            kids = []
        else:
            if not stack:
                return None
            (tag, least, most), outer = stack.pop()
            if tag != entry or not least <= len(kids) <= most:
                return None
            outer.append(Node(tag, (), tuple(kids)))
            kids = outer
    return kids[0] if not stack and len(kids) == 1 else None
