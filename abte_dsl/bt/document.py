"""A BT.CPP file as data: :class:`Document`, its trees, main tree, models, includes and ``<root>``
attributes, as :mod:`.xml` reads and writes it."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from ..errors import TreeError, did_you_mean
from .comments import Comments
from .nodes import BUILTINS, KINDS, NodeModel, Palette
from .tree import Node


@dataclass(frozen=True)
class Document:
    """A BT.CPP file: its trees (``<BehaviorTree>`` nodes, each with one child), the main tree's ID, the
    node models it declares, the documents it includes, and the other attributes of its ``<root>`` (a
    Groot2 project's ``project_name``), which BT.CPP ignores and we keep."""

    trees: tuple[Node, ...]
    main: str
    models: tuple[NodeModel, ...] = ()
    includes: tuple[tuple[str, Document], ...] = ()
    attributes: tuple[tuple[str, str], ...] = ()
    path: str = field(default="<string>", compare=False)
    warnings: tuple[str, ...] = field(default=(), compare=False)
    comments: Comments = field(default=(), compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "models", tuple(sorted(self.models, key=lambda m: (KINDS.index(m.kind), m.id))))

    def all_trees(self) -> dict[str, Node]:
        """Every tree ID to its root node, included files' trees first (as BT.CPP registers them)."""
        found: dict[str, Node] = {}
        for _, doc in self.includes:
            found.update(doc.all_trees())
        found.update((t.get("ID"), t.children[0]) for t in self.trees)
        return found

    def tree(self, tree_id: str | None = None) -> Node:
        trees = self.all_trees()
        chosen = tree_id or self.main
        if chosen not in trees:
            hint = "trees here: " + ", ".join(trees)
            if not chosen:
                raise TreeError(f"{self.path} is a library of trees with no main_tree_to_execute", hint=hint,
                                btcpp="[main_tree_to_execute] was not specified correctly")
            raise TreeError(f"no tree '{chosen}' in {self.path}", hint=did_you_mean(chosen, trees) or hint,
                            btcpp=f"Can't find a tree with name: {chosen}")
        return trees[chosen]

    @property
    def main_tree(self) -> Node:
        return self.tree(self.main)

    def palette(self, base: Palette = BUILTINS) -> Palette:
        """``base`` plus every model this document and its includes declare."""
        result = base
        for _, doc in self.includes:
            result = doc.palette(result)
        return result | (m for m in self.models if m.kind != "SubTree")  # a SubTree model types a tree's ports

    def subtree_models(self) -> dict[str, NodeModel]:
        """The SubTree models of this document and its includes, by tree ID: the ports a tree's callers
        must remap, and the defaults of the others (BT.CPP reads only these of a ``<TreeNodesModel>``)."""
        found: dict[str, NodeModel] = {}
        for _, doc in self.includes:
            found.update(doc.subtree_models())
        found.update((m.id, m) for m in self.models if m.kind == "SubTree")
        return found

    def with_tree(self, tree_id: str, root: Node) -> Document:
        trees = tuple(t if t.get("ID") != tree_id else replace(t, children=(root,)) for t in self.trees)
        if all(t.get("ID") != tree_id for t in self.trees):
            trees += (Node("BehaviorTree", {"ID": tree_id}, (root,)),)
        kept = tuple(c for c in self.comments if c[0][0] not in ("node", "end") or c[0][1] != tree_id)
        return replace(self, trees=trees, comments=kept)


def document(root: Node, tree_id: str = "MainTree", models=()) -> Document:
    """A one-tree document around ``root``."""
    return Document((Node("BehaviorTree", {"ID": tree_id}, (root,)),), tree_id, tuple(models))
