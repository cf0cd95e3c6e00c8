"""``behaviortreepy``'s Python API over abte_dsl's own runtime: code written for the real BehaviorTree.CPP
bindings runs here by changing one import.

    from abte_dsl import behaviortree as bt      # instead of: import behaviortreepy as bt

The names and signatures are ``behaviortreepy`` 0.1.4's: :class:`BehaviorTreeFactory` registers Python
callbacks (each receives its :class:`TreeNode`; a decorator's also its child's status) and trees, and
creates :class:`Tree`\\ s to tick; :class:`Blackboard` has the typed getters and setters, with BT.CPP's
conversions; :class:`NodeStatus` has its values. Files are read by :mod:`abte_dsl.bt.xml`, so a file
BT.CPP refuses is refused here too; every error is a ``RuntimeError`` (with ``path:line:col`` where the
file is at fault), as the bindings raise.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from . import runtime
from .bt.nodes import BUILTINS, NodeModel
from .bt.tree import Node
from .bt.xml import Document, parse_tree, read_tree
from .errors import AbteError
from .runtime import PerNode, SimpleDecorator, StatefulLeaf, Status
from .runtime import Blackboard as _Board
from .runtime.blackboard import EMPTY
from .runtime.script import ScriptFailure, from_python, to_bool, to_double, to_int, to_text

NodeStatus = Status


class BehaviorTreeError(RuntimeError):
    """What ``behaviortreepy`` raises as ``RuntimeError``."""


def _runtime_error(err: AbteError) -> BehaviorTreeError:
    return BehaviorTreeError(str(err))


# ------------------------------------------------------------------------------------------ blackboard

class Blackboard:
    """A tree's blackboard, read and written with BT.CPP's typed conversions."""

    def __init__(self, board: _Board | None = None):
        self._board = board if board is not None else _Board()

    @staticmethod
    def create(parent: Blackboard | None = None) -> Blackboard:
        return Blackboard(_Board(parent._board if parent is not None else None))

    def _value(self, key: str):
        if key not in self._board:
            raise BehaviorTreeError(f"Blackboard::get() error. Missing key [{key}]")
        value = self._board[key]
        if value is EMPTY:
            raise BehaviorTreeError(f"Blackboard::get() error. Entry [{key}] hasn't been initialized, yet")
        return value

    def _cast(self, key: str, cast):
        try:
            return cast(self._value(key))
        except ScriptFailure as exc:
            raise BehaviorTreeError(str(exc)) from None

    def get_string(self, key: str) -> str:
        return self._cast(key, to_text)

    def get_int(self, key: str) -> int:
        return self._cast(key, to_int)

    def get_double(self, key: str) -> float:
        return self._cast(key, to_double)

    def get_bool(self, key: str) -> bool:
        return self._cast(key, to_bool)

    def set_string(self, key: str, value: str) -> None:
        self._board[key] = str(value)

    def set_int(self, key: str, value: int) -> None:
        self._board[key] = int(value)

    def set_double(self, key: str, value: float) -> None:
        self._board[key] = float(value)

    def set_bool(self, key: str, value: bool) -> None:
        self._board[key] = from_python(bool(value))

    def get_keys(self) -> list[str]:
        return self._board.keys()

    def unset(self, key: str) -> None:
        self._board.unset(key)


# ------------------------------------------------------------------------------------------ nodes, trees

class TreeNode:
    """What a callback receives: the node it runs for, by name (``behaviortreepy``'s status, uid, type and
    port accessors are not offered: simple nodes have no ports there either)."""

    def __init__(self, node: Node):
        self._node = node

    def name(self) -> str:
        return self._node.get("name") or self._node.tag

    def full_path(self) -> str:
        return self.name()


class Tree:
    """A created tree: tick it, halt it, read its root blackboard."""

    def __init__(self, tree: runtime.Tree, blackboard: Blackboard):
        self._tree, self._blackboard = tree, blackboard

    def _call(self, tick):
        try:
            return tick()
        except AbteError as err:
            raise _runtime_error(err) from None

    def tick_once(self) -> Status:
        return self._call(self._tree.tick_once)

    def tick_exactly_once(self) -> Status:
        return self._call(self._tree.tick_exactly_once)

    def tick_while_running(self, sleep_ms: int = 10) -> Status:
        """Tick until the root completes, sleeping up to ``sleep_ms`` between ticks (less when a waiting
        node's deadline comes first, as BT.CPP's sleep ends on the wake-up signal)."""
        status = self.tick_once()
        while status == Status.RUNNING:
            self.sleep(sleep_ms)
            status = self.tick_once()
        return status

    def sleep(self, milliseconds: int) -> bool:
        """Sleep up to ``milliseconds``; True when a waiting node's deadline ended it early."""
        deadline = self._tree.next_deadline()
        wait = milliseconds / 1000.0
        if deadline is not None:
            until = max(deadline - time.monotonic(), 0.0)
            if until < wait:
                time.sleep(until)
                return True
        time.sleep(wait)
        return False

    def halt_tree(self) -> None:
        self._call(self._tree.halt)

    def root_blackboard(self) -> Blackboard:
        return self._blackboard


# ------------------------------------------------------------------------------------------ the factory

class BehaviorTreeFactory:
    """Registers callbacks and trees; creates trees from them."""

    def __init__(self):
        self._models: dict[str, NodeModel] = {}
        self._bindings: dict[str, object] = {}
        self._trees: dict[str, Node] = {}

    def _register(self, name: str, kind: str, binding) -> None:
        self._models[name] = NodeModel(name, kind)
        self._bindings[name] = binding

    def register_simple_action(self, name: str, tick_function: Callable) -> None:
        self._register(name, "Action", _leaf(tick_function))

    def register_simple_condition(self, name: str, tick_function: Callable) -> None:
        self._register(name, "Condition", _leaf(tick_function))

    def register_simple_decorator(self, name: str, tick_function: Callable) -> None:
        def bind(node: Node):
            proxy = TreeNode(node)
            return SimpleDecorator(lambda child_status: tick_function(child_status, proxy))
        self._register(name, "Decorator", PerNode(bind))

    def register_simple_stateful_action(self, name: str, on_start: Callable, on_running: Callable,
                                        on_halted: Callable | None = None) -> None:
        def bind(node: Node):
            proxy = TreeNode(node)
            halted = None if on_halted is None else (lambda: on_halted(proxy))
            return StatefulLeaf(lambda: on_start(proxy), lambda: on_running(proxy), halted)
        self._register(name, "Action", PerNode(bind))

    @property
    def _palette(self):
        return BUILTINS | self._models.values()

    def _read(self, read: Callable[[], Document]) -> Document:
        try:
            doc = read()
        except AbteError as err:
            raise _runtime_error(err) from None
        self._trees.update(doc.all_trees())
        return doc

    def register_behavior_tree_from_text(self, xml_text: str) -> None:
        self._read(lambda: parse_tree(xml_text, palette=self._palette))

    def register_behavior_tree_from_file(self, filename: str | Path) -> None:
        self._read(lambda: read_tree(filename, self._palette))

    def registered_behavior_trees(self) -> list[str]:
        return list(self._trees)

    def create_tree(self, tree_name: str, blackboard: Blackboard | None = None) -> Tree:
        if tree_name not in self._trees:
            raise BehaviorTreeError(f"Can't find a tree with name: {tree_name}")
        return self._create(self._trees[tree_name], blackboard)

    def create_tree_from_text(self, text: str, blackboard: Blackboard | None = None) -> Tree:
        doc = self._read(lambda: parse_tree(text, palette=self._palette))
        return self._create(self._main(doc), blackboard)

    def create_tree_from_file(self, file_path: str | Path, blackboard: Blackboard | None = None) -> Tree:
        doc = self._read(lambda: read_tree(file_path, self._palette))
        return self._create(self._main(doc), blackboard)

    def _main(self, doc: Document) -> Node:
        if not doc.main:
            raise BehaviorTreeError("[main_tree_to_execute] was not specified correctly")
        return doc.tree()

    def _create(self, root: Node, blackboard: Blackboard | None) -> Tree:
        board = blackboard if blackboard is not None else Blackboard()
        try:
            tree = runtime.load(_document(root, self._trees), self._bindings, self._palette,
                                blackboard=board._board)
        except AbteError as err:
            raise _runtime_error(err) from None
        return Tree(tree, board)


def _leaf(tick_function: Callable) -> PerNode:
    """A callback of one argument (its TreeNode), bound per node."""
    def bind(node: Node):
        proxy = TreeNode(node)
        return lambda: tick_function(proxy)
    return PerNode(bind)


def _document(root: Node, trees: dict[str, Node]) -> Document:
    """A document whose main tree is ``root``, with every registered tree beside it for its SubTrees."""
    named = [Node("BehaviorTree", {"ID": tree_id}, (node,)) for tree_id, node in trees.items() if node is not root]
    return Document((Node("BehaviorTree", {"ID": "__main__"}, (root,)), *named), "__main__")
