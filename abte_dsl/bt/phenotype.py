"""The one phenotype parser: an evolved tree's XML, as the grammar writes it, back into a :class:`Node`.

A phenotype is the GE's output and is parsed once per new individual, so the grammar's own form (tags
back to back, no attributes, no whitespace) takes a fast path without lxml: the text splits at ``>``
into ``<Tag``, ``</Tag`` and ``<Tag/``, and each piece is one dictionary lookup. Anything else, and
anything wrong, goes through :func:`~abte_dsl.bt.xml.parse_fragment`, the full checked parser, for its
checks and messages; the fast path accepts only what that accepts, and builds the same tree. The fast
path is a fold (:func:`fold_compact`): it builds :class:`Node` objects here, and the GE fitness's fused
closures in :mod:`abte_dsl.runtime.fused`, from the same pieces, with the tree's shape on the way.

May import: ``errors``, ``atomic`` and ``bt`` itself.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from .nodes import Palette
from .tree import Node
from .xml import parse_fragment


Shape = tuple[int, int, int]  # width (most nodes on one level), depth, size, as Node defines them


class PhenotypeParser:
    """``PhenotypeParser(palette)(text) -> Node``, with the palette's lookup table built once."""

    def __init__(self, palette: Palette):
        self.palette = palette
        self.tokens = compact_tokens(palette, lambda tag: Node(tag), _node)

    def __call__(self, text: str) -> Node:
        return self.parse(text)[0]

    def parse(self, text: str) -> tuple[Node, Shape]:
        """The tree and its width, depth and size."""
        folded = fold_compact(text, self.tokens)
        if folded is None:
            node = parse_fragment(text, self.palette)
            return node, node_shape(node)
        return folded


def parse_phenotype(text: str, palette: Palette) -> Node:
    """One phenotype; :class:`PhenotypeParser` for many with the same palette."""
    return PhenotypeParser(palette)(text)


def node_shape(node: Node) -> Shape:
    """Width, depth and size of a tree in one pass over its levels."""
    level, width, depth, size = [node], 0, 0, 0
    while level:
        width, depth, size = max(width, len(level)), depth + 1, size + len(level)
        level = [c for n in level for c in n.children]
    return width, depth, size


Build = Callable[[list], object]  # a node from its children
Tokens = dict[str, tuple[str, int, int, Build] | str | object]


def compact_tokens(palette: Palette, leaf: Callable[[str], object], node: Callable[[str], Build],
                   accept: Callable[[str], bool] = lambda tag: True) -> Tokens:
    """What each piece of a compact phenotype is: an opening tag (``(tag, least, most, build)``: the
    children it takes, and ``node(tag)``, which builds it from them), a closing one (the tag) or a leaf
    (``leaf(tag)``, built once and shared; a leaf written ``<Tag></Tag>`` is the same leaf). Only for
    the ``accept``-ed nodes that need no attribute and have no special child rule; other tags are
    absent, so a phenotype holding one is not compact."""
    tokens: Tokens = {}
    for tag, model in palette.items():
        least, most = model.children_range
        if (model.ports or model.min_children is not None or model.max_children is not None
                or not tag.isidentifier() or not accept(tag)):
            continue
        value = leaf(tag) if least == 0 else None
        build = (lambda kids, value=value: value) if most == 0 and value is not None else node(tag)
        tokens[f"<{tag}"], tokens[f"</{tag}"] = (tag, least, sys.maxsize if most is None else most, build), tag
        if value is not None:
            tokens[f"<{tag}/"] = value
    return tokens


def fold_compact(text: str, tokens: Tokens) -> tuple[object, Shape] | None:
    """A compact phenotype (tags back to back, nothing between them) folded bottom-up: a leaf is its
    token's value, a node its ``build`` of its children; with the tree's shape. One lookup per tag;
    ``None`` for anything that is not compact or not a tree of ``tokens``. (Nodes are counted per level
    as their parent closes, not as each piece comes: the loop runs once per piece; a tree's levels have
    no gap, so its depth is one more than the deepest level any node closed into.)"""
    parts = text.split(">")
    if parts.pop():
        return None
    stack: list = []  # (what the open tag maps to, the children of its parent so far)
    kids: list = []
    levels = [0] * (len(parts) + 1)  # nodes per level below the root; no tree is deeper than its pieces
    depth = deepest = 0
    width = size = 1  # the root
    try:
        for part in parts:
            entry = tokens[part]
            kind = type(entry)
            if kind is tuple:
                stack.append((entry, kids))
                kids = []
                depth += 1
            elif kind is str:
                (tag, least, most, build), outer = stack.pop()
                count = len(kids)
                if tag != entry or not least <= count <= most:
                    return None
                if count:
                    size += count
                    here = levels[depth] = levels[depth] + count
                    if here > width:
                        width = here
                    if depth > deepest:
                        deepest = depth
                outer.append(build(kids))
                kids = outer
                depth -= 1
            else:
                kids.append(entry)
    except (KeyError, IndexError):  # a piece that is no token; a closing tag with nothing open
        return None
    if stack or len(kids) != 1:
        return None
    return kids[0], (width, deepest + 1, size)


def _node(tag: str) -> Build:
    return lambda kids: Node(tag, (), tuple(kids))
