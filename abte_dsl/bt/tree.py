"""The one tree type: an immutable behavior-tree node as written in BT.CPP v4 compact XML.

A :class:`Node` is its tag (the registration ID, ``Sequence`` or ``MoveToTask``), its attributes in the
canonical order (``ID``, ``name``, ports alphabetically, then ``_``-prefixed editor metadata), its
children and where it was read from (the place, and the order of its attributes there). Neither takes
part in equality, so a tree read from a file equals the same tree built in code. Paths are tuples of child indices from the root; they give the
stable ids that rendering and golden files rely on.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from dataclasses import replace as _replace
from typing import TYPE_CHECKING

from ..errors import NOWHERE, Position

if TYPE_CHECKING:
    import networkx as nx

Path = tuple[int, ...]
Match = str | Callable[["Node"], bool]


def attribute_order(key: str) -> tuple[int, str]:
    """Canonical attribute order: ``ID``, ``name``, ports, then ``_`` metadata, each alphabetical."""
    rank = {"ID": 0, "name": 1}.get(key, 3 if key.startswith("_") else 2)
    return rank, key


def canonical_attrs(attrs: Mapping[str, str] | tuple[tuple[str, str], ...]) -> tuple[tuple[str, str], ...]:
    items = attrs.items() if isinstance(attrs, Mapping) else attrs
    pairs = [(str(k), str(v)) for k, v in items]
    return tuple(pairs) if len(pairs) < 2 else tuple(sorted(pairs, key=lambda kv: attribute_order(kv[0])))


@dataclass(frozen=True)
class Node:
    tag: str
    attrs: tuple[tuple[str, str], ...] = ()
    children: tuple[Node, ...] = ()
    pos: Position = field(default=NOWHERE, compare=False, repr=False)
    # the attribute names in the order the file wrote them (BT.CPP lists a node's ports in an order that
    # depends on it: see abte_dsl.bt.unordered); empty for a node built in code, whose order is canonical
    order: tuple[str, ...] = field(default=(), compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.attrs or not isinstance(self.attrs, tuple):  # an empty dict must equal ()
            object.__setattr__(self, "attrs", canonical_attrs(self.attrs))
        if not isinstance(self.children, tuple):
            object.__setattr__(self, "children", tuple(self.children))

    def get(self, key: str, default: str | None = None) -> str | None:
        for k, v in self.attrs:
            if k == key:
                return v
        return default

    @property
    def ports(self) -> dict[str, str]:
        """Attributes BT.CPP reads as ports: everything but ``ID``, ``name`` and ``_`` metadata."""
        return {k: v for k, v in self.attrs if k not in ("ID", "name") and not k.startswith("_")}

    def walk(self) -> Iterator[Node]:
        """Every node, depth-first, parents before children."""
        for _, node in self.walk_paths():
            yield node

    def walk_paths(self, path: Path = ()) -> Iterator[tuple[Path, Node]]:
        stack = [(path, self)]
        while stack:
            where, node = stack.pop()
            yield where, node
            stack.extend((where + (i,), c) for i, c in reversed(list(enumerate(node.children))))

    def find(self, match: Match) -> Node | None:
        """The first node (depth-first) whose tag is ``match`` or for which ``match(node)`` holds."""
        return next(iter(self.find_all(match)), None)

    def find_all(self, match: Match) -> list[Node]:
        return [node for _, node in self.find_paths(match)]

    def find_paths(self, match: Match) -> list[tuple[Path, Node]]:
        test = (lambda n: n.tag == match) if isinstance(match, str) else match
        return [(p, n) for p, n in self.walk_paths() if test(n)]

    def at(self, path: Path) -> Node:
        node = self
        for i in path:
            node = node.children[i]
        return node

    def replace(self, path: Path, new: Node) -> Node:
        """A copy of this tree with the node at ``path`` replaced by ``new``."""
        if not path:
            return new
        head, rest = path[0], path[1:]
        kids = list(self.children)
        kids[head] = kids[head].replace(rest, new)
        return _replace(self, children=tuple(kids))

    def depth(self) -> int:
        """Levels in the tree; a single leaf has depth 1."""
        return 1 + max((c.depth() for c in self.children), default=0)

    def width(self) -> int:
        """The most nodes on any one level."""
        best, level = 1, list(self.children)
        while level:
            best = max(best, len(level))
            level = [g for c in level for g in c.children]
        return best

    def size(self) -> int:
        """Number of nodes."""
        return 1 + sum(c.size() for c in self.children)

    def to_graph(self) -> nx.DiGraph:
        """A ``networkx`` view: node ids are dotted paths (``"0"`` the root, ``"0.2.1"``), edges parent→child."""
        import networkx as nx  # only here: it takes longer to import than the rest of a run's start

        graph = nx.DiGraph()
        for path, node in self.walk_paths():
            key = path_id(path)
            graph.add_node(key, tag=node.tag, attrs=dict(node.attrs), order=path[-1] if path else 0)
            if path:
                graph.add_edge(path_id(path[:-1]), key)
        return graph


def path_id(path: Path) -> str:
    return ".".join(["0", *map(str, path)])
