"""Decorator nodes, each mirroring the BT.CPP class it names: Inverter, ForceSuccess / ForceFailure,
KeepRunningUntilFailure, Repeat, RetryUntilSuccessful, RunOnce, and SubTree.
"""

from __future__ import annotations

from ..bt.tree import Node
from .blackboard import _Port
from .status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, TickError, _halt_child, _Node, _Wake


class _Decorator(_Node):
    """``DecoratorNode``. Its ``executeTick`` also resets a completed child; every decorator below
    resets its child itself whenever the child completes, so that step is already done."""

    __slots__ = ("child",)

    def __init__(self, node: Node, child):
        super().__init__(node)
        self.child = child

    def halt(self) -> None:
        _halt_child(self.child)
        self.status = IDLE


class _Inverter(_Decorator):
    __slots__ = ()

    def tick(self) -> int:
        self.status = RUNNING
        s = self.child.tick()
        if s == SUCCESS or s == FAILURE:
            _halt_child(self.child)
            s = SUCCESS + FAILURE - s
            self.status = s
        return s


class _Force(_Decorator):
    """ForceSuccess / ForceFailure: a completed child becomes ``value``; RUNNING and SKIPPED pass."""

    __slots__ = ("value",)

    def __init__(self, node: Node, child, value: int):
        super().__init__(node, child)
        self.value = value

    def tick(self) -> int:
        self.status = RUNNING
        s = self.child.tick()
        if s == SUCCESS or s == FAILURE:
            _halt_child(self.child)
            self.status = s = self.value
        return s


class _KeepRunningUntilFailure(_Decorator):
    __slots__ = ()

    def tick(self) -> int:
        self.status = RUNNING
        s = self.child.tick()
        if s == FAILURE:
            _halt_child(self.child)
            self.status = FAILURE
            return FAILURE
        if s == SUCCESS:
            _halt_child(self.child)
        return RUNNING  # a skipped child leaves it RUNNING too (its `default:` branch)


class _Repeat(_Decorator):
    """``RepeatNode``: up to ``num_cycles`` successes (-1: forever) within one tick, yielding with the
    wake-up signal after each success that started from IDLE."""

    __slots__ = ("cycles", "count", "wake")

    def __init__(self, node: Node, child, cycles: _Port, wake: _Wake):
        super().__init__(node, child)
        self.cycles, self.wake, self.count = cycles, wake, 0

    def tick(self) -> int:
        limit = self.cycles.read()
        loop = self.count < limit or limit == -1
        self.status = RUNNING
        child = self.child
        while loop:
            prev = child.status
            s = child.tick()
            if s == SUCCESS:
                self.count += 1
                loop = self.count < limit or limit == -1
                _halt_child(child)
                if prev == IDLE and loop:
                    self.wake.pending = True
                    return RUNNING
            elif s == FAILURE:
                self.count = 0
                _halt_child(child)
                self.status = FAILURE
                return FAILURE
            elif s == RUNNING:
                return RUNNING
            else:
                _halt_child(child)  # skipped: skip too, keep the count
                return SKIPPED
        self.count = 0
        self.status = SUCCESS
        return SUCCESS

    def halt(self) -> None:
        self.count = 0
        _Decorator.halt(self)

    restart = halt


class _Retry(_Repeat):
    """``RetryNode`` (RetryUntilSuccessful): the mirror image of Repeat over failures."""

    __slots__ = ()

    def tick(self) -> int:
        limit = self.cycles.read()
        loop = self.count < limit or limit == -1
        self.status = RUNNING
        child = self.child
        while loop:
            prev = child.status
            s = child.tick()
            if s == SUCCESS:
                self.count = 0
                _halt_child(child)
                self.status = SUCCESS
                return SUCCESS
            if s == FAILURE:
                self.count += 1
                limit = self.cycles.read()
                loop = self.count < limit or limit == -1
                _halt_child(child)
                if prev == IDLE and loop:
                    self.wake.pending = True
                    return RUNNING
            elif s == RUNNING:
                return RUNNING
            else:
                _halt_child(child)
                return SKIPPED
        self.count = 0
        self.status = FAILURE
        return FAILURE


class _RunOnce(_Decorator):
    """``RunOnceNode``: after the child first completes, SKIPPED (``then_skip``) or that status forever.
    A halt does not forget it; only ``Tree.reset`` does (a new BT.CPP tree)."""

    __slots__ = ("then_skip", "skips", "ran", "result")

    def __init__(self, node: Node, child, then_skip: _Port):
        super().__init__(node, child)
        self.then_skip, self.ran, self.result = then_skip, False, IDLE
        self.skips = then_skip.value if then_skip.key is None else None  # a literal, read once

    def tick(self) -> int:
        if self.ran:
            skips = self.skips
            if skips is None:
                skips = self.then_skip.read()
            if skips:
                return SKIPPED
            self.status = self.result
            return self.result
        self.status = RUNNING
        s = self.child.tick()
        if s == SUCCESS or s == FAILURE:
            self.ran, self.result = True, s
            _halt_child(self.child)
        if s != SKIPPED:
            self.status = s
        return s

    def restart(self) -> None:
        self.ran, self.result, self.status = False, IDLE, IDLE


class _SubTree(_Decorator):
    """``SubTreeNode``: passes its tree's status through; the tree's nodes use their own blackboard."""

    __slots__ = ()

    def tick(self) -> int:
        if self.status == IDLE:
            self.status = RUNNING
        s = self.child.tick()
        if s == SUCCESS or s == FAILURE:
            _halt_child(self.child)
        if s != SKIPPED:
            self.status = s
        return s


class _Precondition(_Decorator):
    """``PreconditionNode``: ticks the child while its ``if`` script holds, else returns ``else``. Once the
    child has started it is ticked without asking again until it completes; like BT.CPP 4.8, a halt does
    not forget that it had started."""

    __slots__ = ("code", "otherwise", "started")

    def __init__(self, node: Node, child, code, otherwise: _Port):
        super().__init__(node, child)
        self.code, self.otherwise, self.started = code, otherwise, False

    def tick(self) -> int:
        try:
            otherwise = _STATUSES[self.otherwise.read()]
        except (KeyError, TickError):
            raise TickError("Missing parameter [else] in Precondition", self.node.pos,
                            "else is one of IDLE, RUNNING, SUCCESS, FAILURE, SKIPPED") from None
        if not self.started:
            self.started = self.code.truth()
            if not self.started:
                if otherwise == IDLE:
                    raise TickError("<Precondition> returned IDLE (its else)", self.node.pos,
                                    "BT.CPP throws: a node may not return IDLE")
                if otherwise != SKIPPED:
                    self.status = otherwise
                return otherwise
        self.status = RUNNING
        s = self.child.tick()
        if s == SUCCESS or s == FAILURE:
            _halt_child(self.child)
            self.started = False
        if s != SKIPPED:
            self.status = s
        return s

    def restart(self) -> None:
        self.started, self.status = False, IDLE


_STATUSES = {"IDLE": IDLE, "RUNNING": RUNNING, "SUCCESS": SUCCESS, "FAILURE": FAILURE, "SKIPPED": SKIPPED}
