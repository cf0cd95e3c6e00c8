"""The compiled tree: :class:`Tree` ticks, halts and resets the nodes :mod:`.compiler` built, as BT.CPP's
``Tree`` does (``tickOnce``, ``tickExactlyOnce``, ``haltTree``), with the wake-up signal and the waiting
nodes' deadlines.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from ..bt.nodes import Palette
from ..bt.tree import Node
from .blackboard import Blackboard
from .controls import _Fallback, _Sequence
from .leaves import _Constant, _SyncLeaf
from .status import _STATUS, FAILURE, IDLE, RUNNING, SUCCESS, Status, TickError, _Node, _Wake

# How many wake-up re-ticks one tick_once may take. BT.CPP has no limit and hangs on trees such as
# <Repeat num_cycles="-1"> over a leaf that always succeeds; we stop with an error instead.
MAX_SETTLE = 100_000


_MEMORYLESS = frozenset({_Sequence, _Fallback, _Constant, _SyncLeaf})


@dataclass(frozen=True)
class Layout:
    """What a compiled tree was compiled from, for those who describe it as BT.CPP does (:mod:`.observe`):
    the tree, the trees its SubTrees named, the palette, and each SubTree's board in the order built."""

    root: Node
    trees: Mapping[str, Node]
    palette: Palette
    boards: tuple[Blackboard, ...]


class Tree:
    """A compiled tree: tick it, halt it, reset it for a new run. ``blackboard`` is its root board;
    ``nodes`` are its compiled nodes in BT.CPP's order (a node, then its children; a SubTree, then its
    tree), as compiled from ``layout``."""

    __slots__ = ("root", "blackboard", "_nodes", "_wake", "_halts", "_idles", "_restarts", "_memoryless", "layout")

    def __init__(self, root, blackboard: Blackboard, nodes: list, wake: _Wake, layout: Layout | None = None):
        self.root, self.blackboard, self._nodes, self._wake = root, blackboard, tuple(nodes), wake
        self._halts = self._idles = self._restarts = None  # bound on the first halt: most trees never halt
        self._memoryless: bool | None = None
        self.layout = layout

    @property
    def nodes(self) -> tuple:
        return self._nodes

    @property
    def memoryless(self) -> bool:
        """Only Sequences, Fallbacks, constants and plain leaves: such a tree behaves as loaded after every
        tick that completes. A completing control resets its children, halting the RUNNING ones, and a
        halt or a completion rewinds a Sequence or Fallback; what is left (the count of SKIPPED children)
        is cleared when the node is next ticked from IDLE. With leaves that return only SUCCESS or
        FAILURE every tick completes, so each tick depends on nothing but what the leaves read. (A control
        with post-conditions folded in, ``after``, writes the board: not memoryless.)"""
        if self._memoryless is None:
            self._memoryless = all(type(n) in _MEMORYLESS and getattr(n, "after", None) is None
                                   for n in self._nodes)
        return self._memoryless

    def tick_once(self) -> Status:
        """``Tree::tickOnce``: tick the root, again at once while RUNNING with the wake-up signal raised
        (by a yielding node, or a waiting node's deadline that has come), and reset the root to IDLE when
        it completes."""
        root, wake = self.root, self._wake
        s = root.tick()
        if s == RUNNING and (wake.pending or wake.timers):
            s = self._settle(s)
        if s == SUCCESS or s == FAILURE:
            root.status = IDLE
        return _STATUS[s]

    def _settle(self, s: int) -> int:
        wake = self._wake
        for _ in range(MAX_SETTLE):
            if not wake.pending and not self._ring():
                return s
            wake.pending = False
            s = self.root.tick()
            if s != RUNNING:
                return s
        raise TickError("the tree kept waking itself up without settling", self.root.node.pos,
                        "a Repeat or RetryUntilSuccessful loops forever within one tick; BT.CPP would hang")

    def tick_exactly_once(self) -> Status:
        """``Tree::tickExactlyOnce``: one tick of the root, however the wake-up signal stands."""
        s = self.root.tick()
        if s == SUCCESS or s == FAILURE:
            self.root.status = IDLE
        return _STATUS[s]

    def next_deadline(self) -> float | None:
        """The earliest armed deadline of a waiting node (on the tree's clock), or None."""
        return min((t.deadline for t in self._wake.timers if t.deadline is not None), default=None)

    def _ring(self) -> bool:
        """Whether an armed deadline has passed and wakes the tree; each rings once, as a timer fires once."""
        rang = False
        for timer in tuple(self._wake.timers):
            if not timer.rang and timer.expired() and timer.rings():
                timer.rang = rang = True
        return rang

    def tick_while_running(self, max_ticks: int = 1_000_000) -> Status:
        """``tick_once`` until the root is no longer RUNNING or ``max_ticks`` ticks were taken."""
        s = Status.RUNNING
        for _ in range(max_ticks):
            s = self.tick_once()
            if s != RUNNING:
                break
        return s

    def halt(self) -> None:
        """``Tree::haltTree``: halt the root (RUNNING leaves get ``on_halted``), then every node, then reset
        the root's status. Like BT.CPP, SequenceWithMemory and RunOnce keep their memory."""
        if self._halts is None:
            self._bind()
        self.root.halt()
        for halt in self._halts:
            halt()
        for node in self._idles:
            node.status = IDLE
        self.root.status = IDLE

    def reset(self) -> None:
        """Halt, then put every node back as freshly loaded, for a new run of the same compiled tree.
        The blackboard is left as it is. A memoryless tree whose root is IDLE is already as loaded (its
        last tick completed, or it never ran), so there is nothing to do."""
        if self.root.status == IDLE and self.memoryless:
            return
        self.halt()
        for restart in self._restarts:
            restart()
        self._wake.pending = False

    def _bind(self) -> None:
        """The calls ``halt`` and ``reset`` make, found once. A node whose halt only sets its status
        (a plain leaf, a constant) has no effect on any other, so its status is set after the rest,
        without a call. After a halt every node is IDLE with what its halt clears cleared, and halting it
        again changes nothing: only a restart that is neither the node's halt nor a status reset is left."""
        plain = _Node.halt
        self._halts = tuple(n.halt for n in self._nodes if type(n).halt is not plain)
        self._idles = tuple(n for n in self._nodes if type(n).halt is plain)
        self._restarts = tuple(n.restart for n in self._nodes
                               if type(n).restart not in (type(n).halt, plain, _Node.restart))

    def __repr__(self) -> str:
        return f"Tree(<{self.root.node.tag}>, {len(self._nodes)} nodes)"
