"""The one phenotype parser: an evolved tree's XML, as the grammar writes it, back into a :class:`Node`.

A phenotype is the GE's output and is parsed once per new individual, so the grammar's own form (tags
back to back, no attributes, no whitespace) takes a fast path without lxml: the text is read as pieces
``<Tag``, ``</Tag`` and ``<Tag/`` up to each ``>``, each one lookup (:func:`entries`). Anything else, and
anything wrong, goes through :func:`~abte_dsl.bt.xml.parse_fragment`, the full checked parser, for its
checks and messages; the fast path accepts only what that accepts, and builds the same tree. The fast
path flattens the text first (:func:`flatten`: the nodes in preorder as ints, no object per node, with
the tree's shape on the way); :class:`Node` objects are built from that here, and the GE fitness's fused
program (:mod:`abte_dsl.runtime.fused`) is that flat tree itself.

May import: ``errors``, ``atomic`` and ``bt`` itself.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from .nodes import Palette
from .tree import Node
from .xml import parse_fragment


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


def node_shape(node: Node) -> Shape:
    """Width, depth and size of a tree in one pass over its levels."""
    level, width, depth, size = [node], 0, 0, 0
    while level:
        width, depth, size = max(width, len(level)), depth + 1, size + len(level)
        level = [c for n in level for c in n.children]
    return width, depth, size


OPEN, CLOSE, LEAF = 0, 1, 2  # what a piece of a compact phenotype is: its entry in Tokens.pieces is code·4 + this
MAX_FLAT_DEPTH = 200  # deeper trees are left to the full parser (the flat tree's users recurse)
SLOTS = 4096  # Tokens.slots: a power of two


class Tokens:
    """What each piece of a compact phenotype is, for the nodes of ``palette`` that need no attribute
    and have no special child rule and that ``codes`` numbers (other tags are absent, so a phenotype
    holding one is not compact): ``pieces`` maps ``<Tag``, ``</Tag`` and ``<Tag/`` to the tag's code
    times 4 plus :data:`OPEN`, :data:`CLOSE` or :data:`LEAF`; ``tags``, ``least`` and ``most`` give,
    by code, the tag and how many children it takes. The codes are the palette's order unless
    ``codes`` gives each tag its own (distinct, or ``None`` to leave it out): a user of the flat tree
    may then read what a node does from its code alone. ``slots`` holds the pieces' entries by
    :func:`slot`, so that a piece is found where it stands in the text, without cutting it out."""

    def __init__(self, palette: Palette, codes: Callable[[str], int | None] | None = None):
        self.pieces: dict[str, int] = {}
        self.tags: list[str | None] = []
        self.least: list[int] = []
        self.most: list[int] = []
        for tag, model in palette.items():
            least, most = model.children_range
            code = len(self.tags) if codes is None else codes(tag)
            if (model.ports or model.min_children is not None or model.max_children is not None
                    or not tag.isidentifier() or code is None):
                continue
            while len(self.tags) <= code:
                self.tags.append(None)
                self.least.append(0)
                self.most.append(0)
            self.tags[code], self.least[code] = tag, least
            self.most[code] = sys.maxsize if most is None else most
            self.pieces[f"<{tag}"], self.pieces[f"</{tag}"] = code * 4 + OPEN, code * 4 + CLOSE
            if least == 0:
                self.pieces[f"<{tag}/"] = code * 4 + LEAF
        slots: list[list[tuple[str, int]]] = [[] for _ in range(SLOTS)]
        for piece, entry in self.pieces.items():
            slots[slot(piece, 0, len(piece))].append((piece, entry))
        self.slots = [tuple(s) for s in slots]


def slot(text: str, start: int, end: int) -> int:
    """Where in :attr:`Tokens.slots` the piece ``text[start:end]`` (two characters or more) is: from its
    length, second and last characters."""
    return ((end - start) * 31 + ord(text[start + 1]) * 7 + ord(text[end - 1])) & (SLOTS - 1)


def entries(text: str, tokens: Tokens) -> list[int] | None:
    """Each piece of ``text`` (up to and without its ``>``) as its entry in ``tokens.pieces``, in order;
    ``None`` if one is no piece of ``tokens`` or text follows the last ``>``. Compiled, the pieces are
    found where they stand (:func:`entry_at`); plain Python cuts them out and looks them up, which
    there costs less."""
    if not COMPILED:
        parts = text.split(">")
        if parts.pop():
            return None
        get = tokens.pieces.get
        found = [get(part, -1) for part in parts]
        return None if -1 in found else found
    slots, found = tokens.slots, []
    pos, size = 0, len(text)
    while pos < size:
        end = text.find(">", pos)
        if end - pos < 2:  # no '>' left, or too short a piece
            return None
        entry = entry_at(text, pos, end, slots)
        if entry < 0:
            return None
        found.append(entry)
        pos = end + 1
    return found


def entry_at(text: str, start: int, end: int, slots: list[tuple[tuple[str, int], ...]]) -> int:
    """``tokens.pieces.get(text[start:end], -1)``, from :attr:`Tokens.slots`, without cutting the piece
    out of the text."""
    for piece, entry in slots[slot(text, start, end)]:
        if len(piece) == end - start and text.startswith(piece, start, end):
            return entry
    return -1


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
    least, most = tokens.least, tokens.most
    codes: list[int] = []
    ends: list[int] = []
    opened: list[int] = []  # the open nodes, outermost first
    levels = [0]  # nodes per level; the root's is 0
    depth = width = 0
    limit = MAX_FLAT_DEPTH
    for entry in found:
        kind, code = entry & 3, entry >> 2
        if kind == CLOSE:
            if not opened:
                return None
            i = opened.pop()
            opener = codes[i]
            if opener != code:
                return None
            children, j, n = 0, i + 1, len(codes)
            while j < n:  # its children are closed: hop over their subtrees
                children += 1
                j = ends[j]
            low, high = least[code], most[code]
            if not low <= children <= high:
                return None
            ends[i] = n
            depth -= 1
            continue
        here = levels[depth] = levels[depth] + 1
        if here > width:
            width = here
        codes.append(code)
        if kind == LEAF:
            ends.append(len(codes))
        else:
            ends.append(0)
            opened.append(len(codes) - 1)
            depth += 1
            if depth > limit:
                return None
            if depth == len(levels):
                levels.append(0)
    if opened or levels[0] != 1:
        return None
    deepest = len(levels) - 1
    while not levels[deepest]:  # a level opened for children that never came
        deepest -= 1
    return codes, ends, (width, deepest + 1, len(codes))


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
