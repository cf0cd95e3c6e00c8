"""Leaves bound to Python: plain callables (``SimpleActionNode``), :class:`StatefulLeaf` bindings
(``StatefulActionNode``), and the constants AlwaysSuccess / AlwaysFailure.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import partial

from ..bt.nodes import BUILTINS
from ..bt.tree import Node
from ..errors import AbteError
from .status import _LEAF_RESULT, _STATUS, FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, Status, TickError, _halt_child, _Node


@dataclass(frozen=True)
class StatefulLeaf:
    """An asynchronous leaf, like BT.CPP's ``StatefulActionNode``: ``on_start`` when ticked from IDLE,
    ``on_running`` while RUNNING, ``on_halted`` when a parent halts it while RUNNING."""

    on_start: Callable[[], Status]
    on_running: Callable[[], Status]
    on_halted: Callable[[], None] | None = None


@dataclass(frozen=True)
class SimpleDecorator:
    """A decorator bound to Python, like BT.CPP's ``SimpleDecoratorNode``: the child is ticked, then
    ``tick(child_status)`` gives the decorator's status."""

    tick: Callable[[Status], Status]


@dataclass(frozen=True)
class PerNode:
    """A binding made for each node of the tag: ``bind(node)`` gives that node's callable, StatefulLeaf
    or SimpleDecorator (for callbacks that want to know their node, as BT.CPP's receive it)."""

    bind: Callable[[Node], object]


Leaf = Callable[[], Status] | StatefulLeaf | SimpleDecorator | PerNode


def leaf_maker(impl: Leaf) -> Callable[[Node], _Node]:
    """``make(node)``: the compiled leaf of a binding."""
    if isinstance(impl, PerNode):
        return lambda node: leaf_maker(impl.bind(node))(node)
    return partial(_StatefulLeaf, leaf=impl) if isinstance(impl, StatefulLeaf) else partial(_SyncLeaf, fn=impl)


class _SyncLeaf(_Node):
    """A plain callable (``SimpleActionNode``/``SimpleConditionNode``): called on every tick."""

    __slots__ = ("fn",)

    def __init__(self, node: Node, fn: Callable[[], Status]):
        self.node, self.status, self.fn = node, IDLE, fn  # _Node's, inlined: one is built per leaf per tree

    def tick(self) -> int:
        r = self.fn()
        try:
            s = _LEAF_RESULT[r]
        except (KeyError, TypeError):
            raise _bad_result(self.node, "returned", r) from None
        if s != SKIPPED:
            self.status = s
        return s


class _StatefulLeaf(_Node):
    """``StatefulActionNode::tick`` and ``halt``."""

    __slots__ = ("on_start", "on_running", "on_halted")

    def __init__(self, node: Node, leaf: StatefulLeaf):
        super().__init__(node)
        self.on_start, self.on_running, self.on_halted = leaf.on_start, leaf.on_running, leaf.on_halted

    def tick(self) -> int:
        prev = self.status
        if prev == IDLE:
            fn = self.on_start
        elif prev == RUNNING:
            fn = self.on_running
        else:
            return prev
        r = fn()
        try:
            s = _LEAF_RESULT[r]
        except (KeyError, TypeError):
            raise _bad_result(self.node, "on_start" if prev == IDLE else "on_running", r) from None
        if s != SKIPPED:
            self.status = s
        return s

    def halt(self) -> None:
        if self.status == RUNNING and self.on_halted is not None:
            self.on_halted()
        self.status = IDLE


def _bad_result(node: Node, what: str, result) -> TickError:
    return TickError(f"leaf <{node.tag}> {what} returned {result!r}", node.pos,
                     "a leaf returns Status.RUNNING, SUCCESS, FAILURE or SKIPPED, never IDLE")


class _SimpleDecorator(_Node):
    """``SimpleDecoratorNode``: ticks the child, passes its status to ``fn``; a completed child is reset
    (``DecoratorNode::executeTick``)."""

    __slots__ = ("child", "fn")

    def __init__(self, node: Node, child, fn: Callable[[Status], Status]):
        super().__init__(node)
        self.child, self.fn = child, fn

    def tick(self) -> int:
        child = self.child.tick()
        r = self.fn(_STATUS[child])
        try:
            s = _LEAF_RESULT[r]
        except (KeyError, TypeError):
            raise _bad_result(self.node, "returned", r) from None
        if self.child.status == SUCCESS or self.child.status == FAILURE:
            self.child.status = IDLE
        if s != SKIPPED:
            self.status = s
        return s

    def halt(self) -> None:
        _halt_child(self.child)
        self.status = IDLE


def decorator_maker(impl) -> Callable:
    """``make(node, kids)`` of a custom decorator's binding."""
    if isinstance(impl, PerNode):
        return lambda node, kids: decorator_maker(impl.bind(node))(node, kids)
    return lambda node, kids: _SimpleDecorator(node, kids[0], impl.tick)


class _Constant(_Node):
    """AlwaysSuccess / AlwaysFailure."""

    __slots__ = ("value",)

    def __init__(self, node: Node, value: int):
        super().__init__(node)
        self.value = value

    def tick(self) -> int:
        self.status = self.value
        return self.value


def check_leaves(leaves: Mapping[str, Leaf]) -> None:
    """Every binding is a callable or a StatefulLeaf, and none rebinds a built-in."""
    for name, impl in leaves.items():
        if name in BUILTINS:
            raise AbteError(f"<{name}> is a built-in node and cannot be bound to Python")
        if not (isinstance(impl, (StatefulLeaf, SimpleDecorator, PerNode)) or callable(impl)):
            raise AbteError(f"leaf '{name}' is bound to {impl!r}", hint="bind a callable or a StatefulLeaf")
