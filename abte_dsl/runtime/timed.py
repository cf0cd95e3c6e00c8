"""The nodes that wait: Sleep, Timeout and Delay, on the clock the tree is given (wall time for a live
run, the simulation's time in the world).

BT.CPP arms a timer thread that, when it fires, changes the node's state and raises the tree's wake-up
signal, so ``tickOnce`` ticks the root again at once. Here a node arms a deadline on the tree's
:class:`~.status._Wake`; the tree asks its clock at the end of a RUNNING tick, and a deadline that has
passed rings once, like the timer, and ticks the root again. The node acts on its own deadline when it is
next ticked; nothing else can run in between, so the statuses and calls are BT.CPP's.
"""

from __future__ import annotations

from collections.abc import Callable

from ..bt.tree import Node
from .blackboard import _Port
from .decorators import _Decorator
from .status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, _halt_child, _Node, _Wake


Clock = Callable[[], float]  # seconds


class _Timer:
    """A deadline on the tree's wake-up signal; ``rings()`` says whether BT.CPP's timer would wake it."""

    __slots__ = ()

    def arm(self, seconds: float) -> None:
        self.deadline, self.rang = self.clock() + seconds, False
        self.wake.timers.add(self)

    def disarm(self) -> None:
        self.deadline = None
        self.wake.timers.discard(self)

    def expired(self) -> bool:
        return self.deadline is not None and self.clock() >= self.deadline

    def rings(self) -> bool:
        return True


class _Sleep(_Timer, _Node):
    """``SleepNode`` (a StatefulActionNode): SUCCESS at once for 0 ms, else RUNNING until ``msec`` passed."""

    __slots__ = ("msec", "clock", "wake", "deadline", "rang")

    def __init__(self, node: Node, msec: _Port, clock: Clock, wake: _Wake):
        super().__init__(node)
        self.msec, self.clock, self.wake, self.deadline, self.rang = msec, clock, wake, None, False

    def tick(self) -> int:
        if self.status == IDLE:
            msec = self.msec.read()
            if msec <= 0:
                self.status = SUCCESS
                return SUCCESS
            self.arm(msec / 1000.0)
            self.status = RUNNING
            return RUNNING
        if self.status != RUNNING:
            return self.status
        if self.expired():
            self.disarm()
            self.status = SUCCESS
            return SUCCESS
        return RUNNING

    def halt(self) -> None:
        self.disarm()
        self.status = IDLE

    restart = halt


class _Waiting(_Timer, _Decorator):
    """A decorator on a deadline of ``msec`` (a port) milliseconds."""

    __slots__ = ("msec", "clock", "wake", "deadline", "rang", "started")

    def __init__(self, node: Node, child, msec: _Port, clock: Clock, wake: _Wake):
        super().__init__(node, child)
        self.msec, self.clock, self.wake, self.deadline, self.rang, self.started = msec, clock, wake, None, False, False

    def halt(self) -> None:
        self.started = False
        self.disarm()
        _Decorator.halt(self)

    restart = halt


class _Timeout(_Waiting):
    """``TimeoutNode``: the child runs until ``msec`` pass (0: no limit); then a RUNNING child is halted
    and the Timeout fails."""

    __slots__ = ()

    def rings(self) -> bool:
        return self.child.status == RUNNING

    def tick(self) -> int:
        msec = self.msec.read()
        if not self.started:
            self.started = True
            self.status = RUNNING
            if msec > 0:
                self.arm(msec / 1000.0)
        if self.expired() and self.child.status == RUNNING:
            self.disarm()
            _halt_child(self.child)
            self.started = False
            self.status = FAILURE
            return FAILURE
        s = self.child.tick()
        if s == SUCCESS or s == FAILURE:
            self.started = False
            self.disarm()
            _halt_child(self.child)
        if s != SKIPPED:
            self.status = s
        return s


class _Delay(_Waiting):
    """``DelayNode``: RUNNING for ``delay_msec``, then ticks the child until it completes."""

    __slots__ = ()

    def tick(self) -> int:
        msec = self.msec.read()
        if not self.started:  # BT.CPP's timer cannot have fired yet, even after 0 ms
            self.started = True
            self.status = RUNNING
            self.arm(msec / 1000.0)
            return RUNNING
        if self.deadline is not None:
            if not self.expired():
                return RUNNING
            self.disarm()
        s = self.child.tick()
        if s == SUCCESS or s == FAILURE:
            self.started = False
            _halt_child(self.child)
        if s != SKIPPED:
            self.status = s
        return s
