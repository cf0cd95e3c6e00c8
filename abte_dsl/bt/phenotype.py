"""The one phenotype parser: an evolved tree's XML, as the grammar writes it, back into a :class:`Node`.

A phenotype is the GE's output and is parsed once per new individual, so the grammar's own form (tags
back to back, no attributes, no whitespace) takes a fast path without lxml: the text is read as pieces
``<Tag``, ``</Tag`` and ``<Tag/`` up to each ``>``, each known in one pass (:func:`entries`). Anything else, and
anything wrong, goes through :func:`~abte_dsl.bt.xml.parse_fragment`, the full checked parser, for its
checks and messages; the fast path accepts only what that accepts, and builds the same tree. The fast
path flattens the text first (:func:`flatten`: the nodes in preorder as ints, no object per node, with
the tree's shape on the way); :class:`Node` objects are built from that here, and the GE fitness's fused
program (:mod:`abte_dsl.runtime.fused`) is that flat tree itself.

May import: ``errors``, ``atomic`` and ``bt`` itself.
"""

from __future__ import annotations

import sys
from array import array
from collections.abc import Callable, Iterable
from xml.sax.saxutils import escape

from .nodes import NodeModel, Palette
from .tree import Node
from .xml import parse_fragment

QUOTE = {'"': "&quot;"}  # what an attribute value escapes besides & < >


Shape = tuple[int, int, int]  # width (most nodes on one level), depth, size, as Node defines them


COMPILED = not __file__.endswith(".py")  # this module, as the process imported it


class PhenotypeParser:
    """``PhenotypeParser(palette)(text) -> Node``, with the palette's lookup table built once."""

    def __init__(self, palette: Palette):
        self.palette = palette
        self.tokens = Tokens(palette)

    def __call__(self, text: str) -> Node:
        return self.parse(text)[0]

    def parse(self, text: str) -> tuple[Node, Shape]:
        """The tree and its width, depth and size."""
        flat = flatten(text, self.tokens)
        if flat is None:
            node = parse_fragment(text, self.palette)
            return node, node_shape(node)
        codes, ends, shape = flat
        return nodes(codes, ends, self.tokens.tags), shape


def parse_phenotype(text: str, palette: Palette) -> Node:
    """One phenotype; :class:`PhenotypeParser` for many with the same palette."""
    return PhenotypeParser(palette)(text)


def compact(node: Node) -> str:
    """A tree as a phenotype: its tags back to back, leaves self-closed (the form grammars write)."""
    attrs = "".join(f' {k}="{escape(v, QUOTE)}"' for k, v in node.attrs)
    if not node.children:
        return f"<{node.tag}{attrs}/>"
    return f"<{node.tag}{attrs}>{''.join(compact(c) for c in node.children)}</{node.tag}>"


def node_shape(node: Node) -> Shape:
    """Width, depth and size of a tree in one pass over its levels."""
    level, width, depth, size = [node], 0, 0, 0
    while level:
        width, depth, size = max(width, len(level)), depth + 1, size + len(level)
        level = [c for n in level for c in n.children]
    return width, depth, size


OPEN, CLOSE, LEAF = 0, 1, 2  # what a piece of a compact phenotype is: its entry in Tokens.pieces is code·4 + this
MAX_FLAT_DEPTH = 200  # deeper trees are left to the full parser (the flat tree's users recurse)
ASCII = 128  # Tokens.step's row width: a piece with another character is no piece of the tokens, compiled


class Tokens:
    """What each piece of a compact phenotype is, for the nodes of ``palette`` that need no attribute
    (every port has a default) and have no special child rule and that ``codes`` numbers (other tags
    are absent, so a phenotype holding one is not compact), and for the ``forms`` given, opening tags
    with fixed attributes: ``pieces`` maps ``<Tag``, ``</Tag`` and ``<Tag/`` to the tag's code
    times 4 plus :data:`OPEN`, :data:`CLOSE` or :data:`LEAF`; ``tags``, ``least`` and ``most`` give,
    by code, the tag and how many children it takes. The codes are the palette's order unless
    ``codes`` gives each tag its own (distinct, or ``None`` to leave it out): a user of the flat tree
    may then read what a node does from its code alone. ``step`` and ``accept`` are the pieces as a
    trie read one character at a time (see :func:`entries`): from node ``t``, character ``c`` leads to
    ``step[t * ASCII + c]`` (-1: no piece goes on so), and a piece ending at ``t`` is ``accept[t]``
    (-1: none); the root is node 0."""

    def __init__(self, palette: Palette, codes: Callable[[str], int | None] | None = None,
                 forms: Iterable[tuple[str, str, int]] = ()):
        self.pieces: dict[str, int] = {}
        self.tags: list[str | None] = []
        self.least: list[int] = []
        self.most: list[int] = []
        self.family: list[int] = []  # by code: the code its closing piece carries (its own, or its form's tag's)
        for tag, model in palette.items():
            code = len(self.tags) if codes is None else codes(tag)
            if (any(port.default is None for port in model.ports) or model.min_children is not None
                    or model.max_children is not None or not tag.isidentifier() or code is None):
                continue
            self._code(tag, model, code, code)
            self.pieces[f"<{tag}"], self.pieces[f"</{tag}"] = code * 4 + OPEN, code * 4 + CLOSE
            if model.children_range[0] == 0:
                self.pieces[f"<{tag}/"] = code * 4 + LEAF
        self._forms(palette, forms)
        self.step, self.accept = _trie(self.pieces)

    def _code(self, tag: str, model: NodeModel, code: int, family: int) -> None:
        while len(self.tags) <= code:
            self.tags.append(None)
            self.least.append(0)
            self.most.append(0)
            self.family.append(len(self.family))
        least, most = model.children_range
        self.tags[code], self.least[code], self.family[code] = tag, least, family
        self.most[code] = sys.maxsize if most is None else most

    def _forms(self, palette: Palette, forms: Iterable[tuple[str, str, int]]) -> None:
        """Opening tags written with fixed attributes (``<RetryUntilSuccessful num_attempts="3"``), each a
        piece of its own code; they close with their tag's closing piece, whose code is the tag's first
        form's unless the tag has a plain one."""
        for tag, attributes, code in forms:
            closing = self.pieces.get(f"</{tag}")
            family = code if closing is None else closing >> 2
            self._code(tag, palette[tag], code, family)
            self.pieces[f"<{tag}{attributes}"] = code * 4 + OPEN
            self.pieces.setdefault(f"</{tag}", family * 4 + CLOSE)


def _trie(pieces: dict[str, int]) -> tuple[array, array]:
    """:attr:`Tokens.step` and :attr:`Tokens.accept` for ``pieces`` (those of ASCII characters)."""
    children: list[dict[int, int]] = [{}]
    accept = [-1]
    for piece, entry in pieces.items():
        if not piece.isascii():
            continue
        node = 0
        for c in piece.encode():
            if c not in children[node]:
                children[node][c] = len(children)
                children.append({})
                accept.append(-1)
            node = children[node][c]
        accept[node] = entry
    step = array("i", [-1]) * (ASCII * len(children))
    for node, kids in enumerate(children):
        for c, child in kids.items():
            step[node * ASCII + c] = child
    return step, array("i", accept)


def entries(text: str, tokens: Tokens) -> list[int] | None:
    """Each piece of ``text`` (up to and without its ``>``) as its entry in ``tokens.pieces``, in order;
    ``None`` if one is no piece of ``tokens`` or text follows the last ``>``. Compiled, the text is
    read once, a character at a time, down the pieces' trie; plain Python cuts the pieces out and looks
    them up, which there costs less."""
    if not COMPILED:
        parts = text.split(">")
        if parts.pop():
            return None
        get = tokens.pieces.get
        found = [get(part, -1) for part in parts]
        return None if -1 in found else found
    if not text.isascii():
        return None
    step, accept, found = tokens.step, tokens.accept, []
    node = 0
    data = text.encode()
    for c in data:
        if c == 62:  # ">"
            entry = accept[node]
            if entry < 0:
                return None
            found.append(entry)
            node = 0
        else:
            node = step[node * ASCII + c]
            if node < 0:
                return None
    return None if node else found


Flat = tuple[list[int], list[int], Shape]  # a tree in preorder: each node's tag code, where its subtree ends


def flatten(text: str, tokens: Tokens) -> Flat | None:
    """A compact phenotype (tags back to back, nothing between them) as a flat tree: its nodes in
    preorder as tag codes (``tokens.tags``), with the index just past each node's subtree (its
    children are ``i + 1`` and, from each child ``j``, ``ends[j]``, up to ``ends[i]``); with the tree's
    shape. No object per node; ``None`` for anything that is not compact, not a tree of
    ``tokens`` or deeper than :data:`MAX_FLAT_DEPTH`. A leaf written ``<Tag></Tag>`` is ``<Tag/>``."""
    found = entries(text, tokens)
    if found is None:
        return None
    least, most, family = tokens.least, tokens.most, tokens.family
    codes: list[int] = []
    ends: list[int] = []
    opened = [0] * 201  # opened[d]: the open node at depth d; 201 = MAX_FLAT_DEPTH + 1 (compiled, a C array)
    levels = [0] * 201  # nodes per level, the root's first
    depth = width = reached = n = 0  # depth: the nodes open; n: the nodes so far
    limit = MAX_FLAT_DEPTH
    for entry in found:
        kind, code = entry & 3, entry >> 2
        if kind == CLOSE:
            if not depth:
                return None
            depth -= 1
            i = opened[depth]
            if family[codes[i]] != code:
                return None
            children, j = 0, i + 1
            while j < n:  # its children are closed: hop over their subtrees
                children += 1
                j = ends[j]
            low, high = least[code], most[code]
            if not low <= children <= high:
                return None
            ends[i] = n
            continue
        levels[depth] += 1
        if levels[depth] > width:
            width = levels[depth]
        codes.append(code)
        n += 1
        if kind == LEAF:
            ends.append(n)
        else:
            if depth == limit:
                return None
            ends.append(0)
            opened[depth] = n - 1
            depth += 1
            if depth > reached:
                reached = depth
    if depth or levels[0] != 1:
        return None
    deepest = reached
    while not levels[deepest]:  # a level opened for children that never came
        deepest -= 1
    return codes, ends, (width, deepest + 1, n)


def nodes(codes: list[int], ends: list[int], tags: list[str]) -> Node:
    """The :class:`Node` tree of a flat one (:func:`flatten`), built from its last node back."""
    built: list[Node | None] = [None] * len(codes)
    for i in range(len(codes) - 1, -1, -1):
        kids, j = [], i + 1
        while j < ends[i]:
            kids.append(built[j])
            j = ends[j]
        built[i] = Node(tags[codes[i]], (), tuple(kids))
    return built[0]
