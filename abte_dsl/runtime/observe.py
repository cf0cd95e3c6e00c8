"""A compiled tree as BT.CPP sees it: each node's uid, name, full path and kind (:func:`describe`), and
each change of its status as it happens (:class:`Watch`), which BT.CPP's loggers record
(``StatusChangeLogger``: the FileLogger2's ``.btlog``, the console logger, the Groot2 publisher).

BT.CPP numbers a tree's nodes from 1 in the order it builds them: a node, then its children; a SubTree,
then the tree it runs. A node's ``full_path()`` is its name below its SubTrees' names (``sub/inner``),
with ``::uid`` added where the name is the node's ID (``Script::15``, ``Main::4``). Our compiler builds
in the same order (``Tree.nodes``), so describing is walking the tree read and the compiled nodes together.

Our node classes set their statuses where BT.CPP's do (``setStatus``, ``resetStatus``), so BT.CPP's
transitions are the changes of those statuses. :class:`Watch` sees them by giving each compiled node a
class of its own, derived from the node's, whose ``status`` is a property over the same slot that reports
every change (made once per node class and watch, as ``__class__`` may be swapped between classes of
one layout; the node classes themselves are not touched, so unwatched trees pay nothing). Where our node
does not set a status BT.CPP sets, the derived class does: an action bound to a plain callable (BT.CPP's
``SimpleActionNode``) is RUNNING while it is called. A node with condition scripts is two objects here,
the node and its wrapper; both report into the one status BT.CPP has.
"""

from __future__ import annotations

import time
import types
from collections.abc import Callable
from dataclasses import dataclass

from ..bt.tree import Node
from .conditions import _Conditioned
from .leaves import _SyncLeaf
from .status import _STATUS, FAILURE, IDLE, RUNNING, SUCCESS, Status
from .tree import Tree


@dataclass(frozen=True)
class NodeInfo:
    """One node as BT.CPP knows it; ``compiled`` is what its parent ticks, ``body`` the node itself (they
    differ when condition scripts wrap it)."""

    uid: int
    node: Node
    kind: str  # Action, Condition, Control, Decorator or SubTree
    name: str
    path: str
    subtree: int  # the index of the tree instance it belongs to (:class:`TreeInstance`)
    compiled: object
    body: object
    children: tuple[int, ...]  # uids; a SubTree's one child is its tree's root

    @property
    def registration(self) -> str:
        """The ID it was registered under (``SubTree`` for every SubTree)."""
        return "SubTree" if self.kind == "SubTree" else self.node.tag


@dataclass(frozen=True)
class TreeInstance:
    """A tree as one SubTree (or the main tree) runs it: BT.CPP's ``Tree::Subtree``."""

    tree_id: str
    instance: str  # the SubTree's path ("" for the main tree)
    root: int  # its root's uid
    board: object


def describe(tree: Tree) -> tuple[list[NodeInfo], list[TreeInstance]]:
    """Every node of ``tree`` in uid order (``infos[uid - 1]``), and every tree instance in BT.CPP's
    order (the main tree first, then each SubTree's as met)."""
    layout = tree.layout
    compiled, boards = iter(tree.nodes), iter(layout.boards)
    infos: list[NodeInfo] = []
    instances: list[TreeInstance] = []

    def walk(node: Node, prefix: str, instance: int) -> int:
        uid, obj = len(infos) + 1, next(compiled)
        kind = "SubTree" if node.tag == "SubTree" else _kind(layout.palette, node.tag)
        type_id = node.get("ID") if kind == "SubTree" else node.tag
        name = node.get("name") or type_id
        path = prefix + name + (f"::{uid}" if name == type_id else "")
        infos.append(None)
        if kind == "SubTree":
            instances.append(TreeInstance(type_id, path, uid + 1, next(boards)))
            children = (walk(layout.trees[type_id], path + "/", len(instances) - 1),)
        else:
            children = tuple(walk(child, prefix, instance) for child in node.children)
        infos[uid - 1] = NodeInfo(uid, node, kind, name, path, instance, obj, _body(obj), children)
        return uid

    instances.append(TreeInstance(_main_id(layout), "", 1, next(boards)))
    walk(layout.root, "", 0)
    return infos, instances


def _kind(palette, tag: str) -> str:
    model = palette.get(tag)
    return model.kind if model is not None else "Action"  # a leaf bound without a model


def _main_id(layout) -> str:
    """The main tree's ID; a tree loaded alone is ``MainTree``, as ``document()`` and ``btcpp.load`` name it."""
    return next((tree_id for tree_id, root in layout.trees.items() if root is layout.root), "MainTree")


def _body(obj):
    while isinstance(obj, _Conditioned):
        obj = obj.inner
    return obj


Subscriber = Callable[[float, NodeInfo, Status, Status], None]  # (seconds since the epoch, node, prev, status)


class Watch:
    """``tree``'s nodes (:func:`describe`) and BT.CPP's status of each, kept as its nodes change them;
    each change is passed to every subscriber with the time from ``clock`` (seconds). ``tree`` must be
    compiled ``watched`` (:func:`~abte_dsl.runtime.load`). With ``hooks``, a node's tick first asks
    :attr:`pre_tick` (when set) for a status that replaces it, as BT.CPP's ``setPreTickFunction``
    (after the node's preconditions, for a node that has not completed)."""

    def __init__(self, tree: Tree, clock: Callable[[], float] = time.time, hooks: bool = True):
        self.tree, self.clock = tree, clock
        self.nodes, self.instances = describe(tree)
        self.statuses = [IDLE] * (len(self.nodes) + 1)  # by uid
        self.subscribers: list[Subscriber] = []
        self.pre_tick: Callable[[int], int | None] | None = None
        uids: dict[int, int] = {}
        classes: dict[tuple, type] = {}
        for info in self.nodes:
            for obj in {id(info.compiled): info.compiled, id(info.body): info.body}.values():
                uids[id(obj)] = info.uid
                body = obj is info.body
                key = type(obj), body and info.kind == "Action" and type(obj) is _SyncLeaf, body and hooks
                if key not in classes:
                    classes[key] = self._watched(*key, uids)
                obj.__class__ = classes[key]

    def status(self, uid: int) -> Status:
        return _STATUS[self.statuses[uid]]

    def changed(self, uid: int, status: int) -> None:
        prev = self.statuses[uid]
        if prev != status:
            self.statuses[uid] = status
            if self.subscribers:
                now, info = self.clock(), self.nodes[uid - 1]
                for subscriber in tuple(self.subscribers):
                    subscriber(now, info, _STATUS[prev], _STATUS[status])

    def _watched(self, cls: type, simple_action: bool, hooked: bool, uids: dict[int, int]) -> type:
        """``cls`` with its status reported to this watch; ``simple_action``: RUNNING while it is called;
        ``hooked``: its tick may be replaced (:attr:`pre_tick`)."""
        slot = next(k.__dict__["status"] for k in cls.__mro__
                    if isinstance(k.__dict__.get("status"), types.MemberDescriptorType))
        read, write, changed, watch = slot.__get__, slot.__set__, self.changed, self

        def set_status(node, value: int) -> None:
            write(node, value)
            changed(uids[id(node)], value)

        def tick(node) -> int:
            hook = watch.pre_tick
            if hook is not None and read(node, cls) not in (SUCCESS, FAILURE):
                replaced = hook(uids[id(node)])
                if replaced is not None:
                    set_status(node, replaced)
                    return replaced
            if simple_action and read(node, cls) == IDLE:
                set_status(node, RUNNING)  # SimpleActionNode::tick, before it calls the function
            return cls.tick(node)

        members = {"__slots__": (), "status": property(lambda node: read(node, cls), set_status)}
        if simple_action or hooked:
            members["tick"] = tick
        return type(cls.__name__, (cls,), members)
