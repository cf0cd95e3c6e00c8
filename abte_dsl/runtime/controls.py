"""Control nodes, each mirroring the BT.CPP class it names: Sequence, Fallback, their memory and reactive
variants, Parallel, ParallelAll, IfThenElse and WhileDoElse.
"""

from __future__ import annotations

from ..bt.tree import Node
from .blackboard import _Port
from .status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, TickError, _halt_child, _Node, _Wake


class _Control(_Node):
    """``after``, when not None, is the control's post-conditions folded in (:mod:`.conditions`): when
    the control completes with ``status``, ``after[status]`` (if not None) runs them after its tick's
    work and before it sets ``status``, as ``executeTick`` does. Only the Sequences and Fallbacks
    (:data:`FOLDED`) call it; the other controls' post-conditions wrap them."""

    __slots__ = ("children", "n", "after")

    def __init__(self, node: Node, children: list):
        self.node, self.status = node, IDLE  # _Node's, inlined
        self.children = tuple(children)
        self.n = len(children)
        self.after = None

    def reset_children(self) -> None:
        """``ControlNode::resetChildren`` (also ``haltChildren(0)``)."""
        for c in self.children:
            if c.status == RUNNING:
                c.halt()
            c.status = IDLE

    def halt(self) -> None:
        for c in self.children:  # reset_children, inlined: halts reach down a whole branch
            if c.status == RUNNING:
                c.halt()
            c.status = IDLE
        self.status = IDLE


class _Sequence(_Control):
    """``SequenceNode`` (not async): resumes at the running child; a failure resets every child.

    Between two resets the children are ticked in turn, so those after ``idx`` are IDLE and, when none was
    skipped, those before it completed: none is RUNNING, and a completing Sequence resets them by setting
    their statuses alone. A skipped child may be RUNNING (a control keeps the RUNNING it set when all its
    children skip, as BT.CPP's do), so after a skip the full reset runs. (``skipped`` counts the skips
    since the Sequence last started from IDLE, which its children always are then.)"""

    __slots__ = ("idx", "skipped")

    def __init__(self, node: Node, children: list):
        _Control.__init__(self, node, children)
        self.idx = self.skipped = 0

    def tick(self) -> int:
        """The common case first; the place is kept in a local and stored where the tick ends, or where a
        child raises (as BT.CPP's stays)."""
        if self.status == IDLE or self.status == SKIPPED:
            self.skipped = 0
        self.status = RUNNING
        children, n, i = self.children, self.n, self.idx
        try:
            while i < n:
                s = children[i].tick()
                if s == SUCCESS:
                    i += 1
                elif s == RUNNING:
                    self.idx = i
                    return RUNNING
                elif s == FAILURE:
                    if self.skipped:
                        self.reset_children()
                    else:  # none of them can be RUNNING: resetChildren, inlined
                        for c in children:
                            c.status = IDLE
                    self.idx = i = 0  # also if a post-condition raises
                    after = self.after
                    if after is not None and after[FAILURE] is not None:
                        after[FAILURE]()
                    self.status = FAILURE
                    return FAILURE
                else:
                    if s == SKIPPED:
                        self.skipped += 1
                    i += 1
        except BaseException:
            self.idx = i
            raise
        skipped = self.skipped  # _done, inlined
        if skipped:
            self.reset_children()
        else:
            for c in children:
                c.status = IDLE
        self.idx = self.skipped = 0
        if skipped == n:
            return SKIPPED
        after = self.after
        if after is not None and after[SUCCESS] is not None:
            after[SUCCESS]()
        self.status = SUCCESS
        return SUCCESS

    def _done(self, result: int) -> int:
        all_skipped = self.skipped == self.n
        for c in self.children:  # reset_children, inlined
            if c.status == RUNNING:
                c.halt()
            c.status = IDLE
        self.idx = self.skipped = 0
        if all_skipped:
            return SKIPPED
        after = self.after
        if after is not None and after[result] is not None:
            after[result]()
        self.status = result
        return result

    def halt(self) -> None:
        self.idx = self.skipped = 0
        for c in self.children:  # _Control.halt, inlined
            if c.status == RUNNING:
                c.halt()
            c.status = IDLE
        self.status = IDLE

    restart = halt


class _Fallback(_Sequence):
    """``FallbackNode``: the mirror image of Sequence. Its tick is Sequence's with SUCCESS and FAILURE
    swapped, written out: one tick shared through class attributes for the two statuses measured 15-20 %
    slower on ``bench/tick.py``."""

    __slots__ = ()

    def tick(self) -> int:
        if self.status == IDLE or self.status == SKIPPED:
            self.skipped = 0
        self.status = RUNNING
        children, n, i = self.children, self.n, self.idx
        try:
            while i < n:
                s = children[i].tick()
                if s == FAILURE:
                    i += 1
                elif s == RUNNING:
                    self.idx = i
                    return RUNNING
                elif s == SUCCESS:
                    if self.skipped:
                        self.reset_children()
                    else:  # none of them can be RUNNING: resetChildren, inlined
                        for c in children:
                            c.status = IDLE
                    self.idx = i = 0  # also if a post-condition raises
                    after = self.after
                    if after is not None and after[SUCCESS] is not None:
                        after[SUCCESS]()
                    self.status = SUCCESS
                    return SUCCESS
                else:
                    if s == SKIPPED:
                        self.skipped += 1
                    i += 1
        except BaseException:
            self.idx = i
            raise
        skipped = self.skipped  # _done, inlined
        if skipped:
            self.reset_children()
        else:
            for c in children:
                c.status = IDLE
        self.idx = self.skipped = 0
        if skipped == n:
            return SKIPPED
        after = self.after
        if after is not None and after[FAILURE] is not None:
            after[FAILURE]()
        self.status = FAILURE
        return FAILURE


class _SequenceWithMemory(_Sequence):
    """``SequenceWithMemory``: a failure does not rewind, a halt does not rewind either (BT.CPP 4.8), and
    a child that succeeds from IDLE yields with the wake-up signal."""

    __slots__ = ("wake",)

    def __init__(self, node: Node, children: list, wake: _Wake):
        super().__init__(node, children)
        self.wake = wake

    _stop = FAILURE

    def tick(self) -> int:
        if self.status == IDLE or self.status == SKIPPED:
            self.skipped = 0
        self.status = RUNNING
        children, n, stop = self.children, self.n, self._stop
        while self.idx < n:
            child = children[self.idx]
            prev = child.status
            s = child.tick()
            if s == RUNNING:
                return RUNNING
            if s == stop:
                return self._stopped(stop)
            self.idx += 1
            if s == SKIPPED:
                self.skipped += 1
            elif prev == IDLE and self.idx < n:
                self.wake.pending = True
                return RUNNING
        return self._done(SUCCESS + FAILURE - stop)

    def _stopped(self, stop: int) -> int:
        """A failure keeps the place: only the failed child and those after it are reset."""
        for c in self.children[self.idx:]:
            _halt_child(c)
        after = self.after
        if after is not None and after[stop] is not None:
            after[stop]()
        self.status = stop
        return stop

    def halt(self) -> None:
        _Control.halt(self)

    def restart(self) -> None:
        _Sequence.halt(self)


class _ReactiveSequence(_Control):
    """``ReactiveSequence``: ticks every child from the first on each tick; a RUNNING child halts all the
    others. Several children may take turns RUNNING (BT.CPP 4.8 throws only if told to). A child that
    returns ``_stop`` ends the tick with it; when every child returned the other, that is the result."""

    __slots__ = ()
    _stop, _through = FAILURE, SUCCESS

    def tick(self) -> int:
        self.status = RUNNING
        all_skipped = True
        stop, through, children = self._stop, self._through, self.children
        for c in children:
            s = c.tick()
            if s == through:
                all_skipped = False
            elif s == RUNNING:
                for other in children:  # haltChild, inlined: this is the hot path
                    if other is not c:
                        if other.status == RUNNING:
                            other.halt()
                        other.status = IDLE
                return RUNNING
            elif s == stop:
                for other in children:  # reset_children, inlined
                    if other.status == RUNNING:
                        other.halt()
                    other.status = IDLE
                after = self.after
                if after is not None and after[stop] is not None:
                    after[stop]()
                self.status = stop
                return stop
            elif s == SKIPPED:
                if c.status == RUNNING:  # _halt_child, inlined
                    c.halt()
                c.status = IDLE
            else:
                all_skipped = False
        for c in children:  # each completed, or was skipped and reset: resetChildren, inlined
            c.status = IDLE
        if all_skipped:
            return SKIPPED
        after = self.after
        if after is not None and after[through] is not None:
            after[through]()
        self.status = through
        return through


class _ReactiveFallback(_ReactiveSequence):
    """``ReactiveFallback``: the same loop, ended by the first SUCCESS."""

    __slots__ = ()
    _stop, _through = SUCCESS, FAILURE


def _threshold(raw: int, n: int) -> int:
    """Negative counts are taken from the child total: -1 is all of them."""
    return max(n + raw + 1, 0) if raw < 0 else raw


class _Parallel(_Control):
    """``ParallelNode``: ticks every unfinished child; the success and failure checks run after each child
    inside the loop, so later children may not be ticked at all."""

    __slots__ = ("success", "failure", "done", "successes", "failures")

    def __init__(self, node: Node, children: list, success: _Port, failure: _Port):
        super().__init__(node, children)
        self.success, self.failure = success, failure
        self.done = [False] * self.n
        self.successes = self.failures = 0

    def tick(self) -> int:
        n = self.n
        raw_success, raw_failure = self.success.read(), self.failure.read()
        need, fail_at = _threshold(raw_success, n), _threshold(raw_failure, n)
        if n < need or n < fail_at:
            raise TickError(f"<Parallel> has {n} children, fewer than its thresholds", self.node.pos)
        self.status = RUNNING
        done, children, skipped = self.done, self.children, 0
        for i in range(n):
            if not done[i]:
                s = children[i].tick()
                if s == SKIPPED:
                    skipped += 1
                elif s == SUCCESS:
                    done[i] = True
                    self.successes += 1
                elif s == FAILURE:
                    done[i] = True
                    self.failures += 1
            if self.successes >= need or (raw_success < 0 and self.successes + skipped >= need):
                return self._finish(SUCCESS)
            if n - self.failures < need or self.failures == fail_at:
                return self._finish(FAILURE)
        return SKIPPED if skipped == n else RUNNING

    def _finish(self, result: int) -> int:
        self.clear()
        self.reset_children()
        self.status = result
        return result

    def clear(self) -> None:
        self.done[:] = [False] * self.n
        self.successes = self.failures = 0

    def halt(self) -> None:
        self.clear()
        _Control.halt(self)

    restart = halt


class _ParallelAll(_Control):
    """``ParallelAllNode``: waits for every child, fails if at least ``max_failures`` failed."""

    __slots__ = ("max_failures", "done", "completed", "failures")

    def __init__(self, node: Node, children: list, max_failures: _Port):
        super().__init__(node, children)
        self.max_failures = max_failures
        self.done = [False] * self.n
        self.completed = self.failures = 0

    def tick(self) -> int:
        n = self.n
        fail_at = _threshold(self.max_failures.read(), n)
        if n < fail_at:
            raise TickError(f"<ParallelAll> has {n} children, fewer than max_failures", self.node.pos)
        self.status = RUNNING
        done, children, skipped = self.done, self.children, 0
        for i in range(n):
            if done[i]:
                continue
            s = children[i].tick()
            if s == SUCCESS or s == FAILURE:
                done[i] = True
                self.completed += 1
                self.failures += s == FAILURE
            elif s == SKIPPED:
                skipped += 1
        if skipped == n:
            return SKIPPED
        if skipped + self.completed < n:
            return RUNNING
        result = FAILURE if self.failures >= fail_at else SUCCESS
        self.reset_children()
        self.clear()
        self.status = result
        return result

    def clear(self) -> None:
        self.done[:] = [False] * self.n
        self.completed = self.failures = 0

    def halt(self) -> None:
        self.clear()
        _Control.halt(self)

    restart = halt


class _IfThenElse(_Control):
    """``IfThenElseNode``: the condition is ticked until it completes, then only the chosen branch."""

    __slots__ = ("branch",)

    def __init__(self, node: Node, children: list):
        super().__init__(node, children)
        self.branch = 0

    def tick(self) -> int:
        self.status = RUNNING
        if self.branch == 0:
            c = self.children[0].tick()
            if c == RUNNING:
                return RUNNING
            if c == SUCCESS:
                self.branch = 1
            elif c == FAILURE:
                if self.n == 2:  # BT.CPP leaves the condition FAILURE here, without a reset
                    self.status = FAILURE
                    return FAILURE
                self.branch = 2
            else:
                raise TickError("the condition of <IfThenElse> was skipped", self.node.pos,
                                "BT.CPP throws 'Something unexpected happened in IfThenElseNode'")
        s = self.children[self.branch].tick()
        if s == RUNNING:
            return RUNNING
        self.reset_children()
        self.branch = 0
        if s != SKIPPED:
            self.status = s
        return s

    def halt(self) -> None:
        self.branch = 0
        _Control.halt(self)

    restart = halt


class _WhileDoElse(_Control):
    """``WhileDoElseNode``: the condition is ticked on every tick; switching branch halts the other."""

    __slots__ = ()

    def tick(self) -> int:
        self.status = RUNNING
        children = self.children
        c = children[0].tick()
        if c == RUNNING:
            return RUNNING
        if c == SUCCESS:
            if self.n == 3:
                _halt_child(children[2])
            s = children[1].tick()
        elif c == FAILURE:
            if self.n == 3:
                _halt_child(children[1])
                s = children[2].tick()
            else:
                s = FAILURE
        else:  # BT.CPP resets the children, returns IDLE and then throws for it
            self.reset_children()
            raise TickError("the condition of <WhileDoElse> was skipped", self.node.pos,
                            "BT.CPP throws: a node may not set its status to IDLE")
        if s == RUNNING:
            return RUNNING
        self.reset_children()
        if s != SKIPPED:
            self.status = s
        return s


class _AsyncSequence(_SequenceWithMemory):
    """``SequenceNode`` with ``asynch``: a Sequence (a failure rewinds) that yields with the wake-up signal
    after each child that succeeded from IDLE, as SequenceWithMemory does."""

    __slots__ = ()

    def _stopped(self, stop: int) -> int:
        self.reset_children()
        self.idx = 0
        after = self.after
        if after is not None and after[stop] is not None:
            after[stop]()
        self.status = stop
        return stop

    halt = restart = _Sequence.halt


class _AsyncFallback(_AsyncSequence):
    """``FallbackNode`` with ``asynch``: the mirror image."""

    __slots__ = ()
    _stop = SUCCESS


# The controls that run their post-conditions themselves (``_Control.after``).
FOLDED = frozenset({_Sequence, _Fallback, _SequenceWithMemory, _AsyncSequence, _AsyncFallback,
                    _ReactiveSequence, _ReactiveFallback})
