"""Statuses, the tick error, and what every compiled node shares: a status, ``halt`` and ``restart``,
and the tree's wake-up signal.
"""

from __future__ import annotations

import enum

from ..bt.tree import Node
from ..errors import AbteError


class Status(enum.IntEnum):
    """BT.CPP's ``NodeStatus``, same values."""

    IDLE = 0
    RUNNING = 1
    SUCCESS = 2
    FAILURE = 3
    SKIPPED = 4


# Internally statuses are plain ints: comparisons between exact ints are the interpreter's fast path.
IDLE, RUNNING, SUCCESS, FAILURE, SKIPPED = 0, 1, 2, 3, 4
_STATUS = tuple(Status)
_LEAF_RESULT = {s: int(s) for s in Status if s is not Status.IDLE}


class TickError(AbteError):
    """A tree failed while ticking, where BT.CPP throws: a leaf returned IDLE or a non-status, an
    IfThenElse/WhileDoElse condition was skipped, a port read from the blackboard is missing or bad."""


# ------------------------------------------------------------------------------------------ node classes

class _Wake:
    """The tree's wake-up signal (``WakeUpSignal``): raised by yielding nodes, consumed by ``tick_once``;
    ``timers`` are the armed deadlines of waiting nodes, which raise it when their time comes."""

    __slots__ = ("pending", "timers")

    def __init__(self) -> None:
        self.pending = False
        self.timers: set = set()


class _Node:
    __slots__ = ("status", "node")

    def __init__(self, node: Node):
        self.node = node
        self.status = IDLE

    def halt(self) -> None:
        self.status = IDLE

    def restart(self) -> None:
        """Back to the state of a freshly built node (``Tree.reset``); only called after a halt."""
        self.status = IDLE


def _halt_child(child) -> None:
    """``ControlNode::haltChild``: halt it if RUNNING, then reset its status either way."""
    if child.status == RUNNING:
        child.halt()
    child.status = IDLE


class _Wrapper:
    """A compiled node standing in for another (``inner``), whose status is the inner node's."""

    __slots__ = ("inner",)

    @property
    def status(self) -> int:
        return self.inner.status

    @status.setter
    def status(self, value: int) -> None:
        self.inner.status = value

    def halt(self) -> None:
        self.inner.halt()


class _Throwing(_Node):
    """A node BT.CPP builds and that throws when ticked (an IfThenElse with one child): ``error``."""

    __slots__ = ("children", "error")

    def __init__(self, node: Node, children: list, error: TickError):
        super().__init__(node)
        self.children, self.error = children, error

    def tick(self) -> int:
        raise self.error

    def halt(self) -> None:
        for child in self.children:
            _halt_child(child)
        self.status = IDLE
