"""``behaviortreepy``'s Python API over abte_dsl's own runtime: code written for the real BehaviorTree.CPP
bindings runs here by changing one import.

    from abte_dsl import behaviortree as bt      # instead of: import behaviortreepy as bt

The names and signatures are ``behaviortreepy`` 0.1.4's: :class:`BehaviorTreeFactory` registers Python
callbacks (each receives its :class:`TreeNode`; a decorator's also its child's status) and trees, and
creates :class:`Tree`\\ s to tick; :class:`Blackboard` has the typed getters and setters, with BT.CPP's
conversions; :class:`NodeStatus` and :class:`NodeType` have its values; :class:`StdCoutLogger`,
:class:`FileLogger` (BT.CPP's FileLogger2: a ``.btlog`` Groot2 replays) and :class:`Groot2Publisher`
watch a tree as BT.CPP's do.

Files are read as BT.CPP reads them (:func:`abte_dsl.bt.xml.parse_tree` with ``like_btcpp``): what BT.CPP
refuses at load is refused here, what it refuses at the first tick fails at the first tick, and a file's
``<TreeNodesModel>`` only declares SubTrees (nodes are the registered ones). Every error is a
``RuntimeError``, as the bindings raise; its message begins with BT.CPP's own text for it ("Error at line
3: -> Node not recognized: MoveTo") and goes on with where the file is at fault and a hint.
"""


from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from .. import runtime
from ..bt.nodes import BUILTINS, NodeModel
from ..bt.tree import Node
from ..bt.xml import Document, parse_tree, read_tree
from ..errors import AbteError
from ..runtime import PerNode, SimpleDecorator, StatefulLeaf
from ..runtime.btlog import manifest_elements
from .loggers import FileLogger, Groot2Publisher, StdCoutLogger
from .tree import (
    BehaviorTreeError,
    Blackboard,
    NodeConfig,
    NodeStatus,
    NodeType,
    PortDirection,
    Tree,
    TreeNode,
    _Call,
    _runtime_error,
    to_string,
)

__all__ = ["BehaviorTreeError", "BehaviorTreeFactory", "Blackboard", "FileLogger", "Groot2Publisher", "NodeConfig",
           "NodeStatus", "NodeType", "PortDirection", "StdCoutLogger", "Tree", "TreeNode", "to_string"]


# ------------------------------------------------------------------------------------------ the factory

_REGISTERED_TOO = ("WARNING: You executed BehaviorTreeFactory::createTreeFrom{} after registerBehaviorTreeFrom"
                   "[File/Text].\nThis is NOT, probably, what you want to do.\nYou should probably use "
                   "BehaviorTreeFactory::createTree, instead")


class BehaviorTreeFactory:
    """Registers callbacks and trees; creates trees from them. As in BT.CPP, a tree created from text or
    a file is read on its own (it sees neither the registered trees nor their SubTree models)."""

    def __init__(self):
        self._models: dict[str, NodeModel] = {}
        self._bindings: dict[str, object] = {}
        self._trees: dict[str, Node] = {}
        self._subtree_models: dict[str, NodeModel] = {}

    def _register(self, name: str, kind: str, binding) -> None:
        self._models[name] = NodeModel(name, kind)
        self._bindings[name] = binding

    def register_simple_action(self, name: str, tick_function: Callable) -> None:
        self._register(name, "Action", _leaf(tick_function))

    def register_simple_condition(self, name: str, tick_function: Callable) -> None:
        self._register(name, "Condition", _leaf(tick_function))

    def register_simple_decorator(self, name: str, tick_function: Callable) -> None:
        def child_done(status, node):
            return tick_function(NodeStatus(status), node)
        self._register(name, "Decorator", PerNode(lambda node: SimpleDecorator(_Call(child_done, TreeNode(node)))))

    def register_simple_stateful_action(self, name: str, on_start: Callable, on_running: Callable,
                                        on_halted: Callable | None = None) -> None:
        def bind(node: Node):
            proxy = TreeNode(node)
            halted = None if on_halted is None else _Call(on_halted, proxy)
            return StatefulLeaf(_Call(on_start, proxy), _Call(on_running, proxy), halted)
        self._register(name, "Action", PerNode(bind))

    @property
    def _palette(self):
        return BUILTINS | self._models.values()

    def _manifests(self):
        return manifest_elements(self._models.values())

    def _read(self, read: Callable[[], Document]) -> Document:
        try:
            return read()
        except AbteError as err:
            raise _runtime_error(err) from None

    def _register_trees(self, doc: Document) -> None:
        self._trees.update(doc.all_trees())
        self._subtree_models.update(doc.subtree_models())

    def register_behavior_tree_from_text(self, xml_text: str) -> None:
        self._register_trees(self._read(lambda: parse_tree(xml_text, palette=self._palette, like_btcpp=True)))

    def register_behavior_tree_from_file(self, filename: str | Path) -> None:
        self._register_trees(self._read(lambda: read_tree(filename, self._palette, like_btcpp=True)))

    def registered_behavior_trees(self) -> list[str]:
        return sorted(self._trees)

    def create_tree(self, tree_name: str, blackboard: Blackboard | None = None) -> Tree:
        if tree_name not in self._trees:
            raise BehaviorTreeError(f"Can't find a tree with name: {tree_name}")
        return self._create(tree_name, self._trees, self._subtree_models, blackboard)

    def create_tree_from_text(self, text: str, blackboard: Blackboard | None = None) -> Tree:
        self._warn_registered("Text")
        doc = self._read(lambda: parse_tree(text, palette=self._palette, like_btcpp=True))
        return self._create_main(doc, blackboard)

    def create_tree_from_file(self, file_path: str | Path, blackboard: Blackboard | None = None) -> Tree:
        self._warn_registered("File")
        doc = self._read(lambda: read_tree(file_path, self._palette, like_btcpp=True))
        return self._create_main(doc, blackboard)

    def _warn_registered(self, source: str) -> None:
        if self._trees:
            print(_REGISTERED_TOO.format(source))

    def _create_main(self, doc: Document, blackboard: Blackboard | None) -> Tree:
        trees = doc.all_trees()
        main = doc.main or (next(iter(trees)) if len(trees) == 1 else "")
        if not main:
            raise BehaviorTreeError("[main_tree_to_execute] was not specified correctly")
        if main not in trees:
            raise BehaviorTreeError(f"Can't find a tree with name: {main}")
        return self._create(main, trees, doc.subtree_models(), blackboard)

    def _create(self, main: str, trees: dict[str, Node], models: dict[str, NodeModel],
                blackboard: Blackboard | None) -> Tree:
        board = blackboard if blackboard is not None else Blackboard()
        doc = Document(tuple(Node("BehaviorTree", {"ID": tree_id}, (root,)) for tree_id, root in trees.items()),
                       main, tuple(models.values()))
        try:
            tree = runtime.load(doc, self._bindings, self._palette, blackboard=board._board, like_btcpp=True,
                                watched=True)
        except AbteError as err:
            raise _runtime_error(err) from None
        return Tree(tree, board, self)


def _leaf(tick_function: Callable) -> PerNode:
    """A callback of one argument (its TreeNode), bound per node."""
    return PerNode(lambda node: _Call(tick_function, TreeNode(node)))
