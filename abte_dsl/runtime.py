"""Tick a behavior tree in pure Python with BehaviorTree.CPP 4.8's semantics, node for node.

The GE fitness loop ticks small trees hundreds of thousands of times, so :func:`load` compiles a
:class:`~abte_dsl.tree.Node` tree once into plain slotted objects, one per node, whose ``tick`` is BT.CPP's
``executeTick``: no per-tick allocation, no lookup by name, statuses as small ints. Each class mirrors the
C++ source it names, including the parts that are easy to get wrong:

* a node's status is set from what its ``tick`` returns, except SKIPPED, which leaves it as it was
  (``TreeNode::executeTick``); a Sequence returning SKIPPED is therefore left RUNNING, as in BT.CPP;
* a parent halts only RUNNING children and resets every child it touches to IDLE (``haltChild``);
* a stateful leaf ticked while SUCCESS or FAILURE returns that status without calling anything
  (``StatefulActionNode::tick``), which is what a WhileDoElse's condition sees on its second tick;
* every BT.CPP tree carries a wake-up signal: SequenceWithMemory, Repeat and RetryUntilSuccessful return
  RUNNING after each child that completed from IDLE and raise it, and ``tickOnce`` then ticks the root
  again at once. Reactive parents see those RUNNINGs and halt their other children, so this is
  observable and is reproduced, stale signals included;
* the root is reset to IDLE (status only) when it completes (``Tree::tickRoot``).

Nodes that need scripting, clocks or typed queues are refused at load, never run as a silent success.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from .btxml import Document, check_children
from .errors import AbteError, did_you_mean
from .nodes import BUILTINS, NodeModel, Palette
from .tree import Node, Path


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

# How many wake-up re-ticks one tick_once may take. BT.CPP has no limit and hangs on trees such as
# <Repeat num_cycles="-1"> over a leaf that always succeeds; we stop with an error instead.
MAX_SETTLE = 100_000


@dataclass(frozen=True)
class StatefulLeaf:
    """An asynchronous leaf, like BT.CPP's ``StatefulActionNode``: ``on_start`` when ticked from IDLE,
    ``on_running`` while RUNNING, ``on_halted`` when a parent halts it while RUNNING."""

    on_start: Callable[[], Status]
    on_running: Callable[[], Status]
    on_halted: Callable[[], None] | None = None


Leaf = Callable[[], Status] | StatefulLeaf
OnTick = Callable[[Path, Node, Status], None]


class TickError(AbteError):
    """A tree failed while ticking, where BT.CPP throws: a leaf returned IDLE or a non-status, an
    IfThenElse/WhileDoElse condition was skipped, a port read from the blackboard is missing or bad."""


# ------------------------------------------------------------------------------------------ blackboard

class Blackboard:
    """A tree's key-value store. A SubTree's board is its own; it sees a parent's key through a port
    remapping (``key="{parent_key}"``) or, with ``_autoremap``, every non-private key (BT.CPP 4.8's
    ``Blackboard::getEntry``/``set``); ``@key`` always names the root board's key."""

    __slots__ = ("_data", "_parent", "_remap", "_auto")

    def __init__(self, parent: Blackboard | None = None, remap: Mapping[str, str] | None = None,
                 auto: bool = False, data: Mapping[str, object] | None = None):
        self._data = dict(data or {})
        self._parent = parent
        self._remap = dict(remap or {})
        self._auto = auto

    def _route(self, key: str) -> tuple[Blackboard, str] | None:
        """The board and key that ``key`` stands for, when it is not stored here."""
        if self._parent is None:
            return None
        if key in self._remap:
            return self._parent, self._remap[key]
        if self._auto and not key.startswith("_"):
            return self._parent, key
        return None

    def __getitem__(self, key: str):
        if key.startswith("@"):
            return self.root()[key[1:]]
        if key in self._data:
            return self._data[key]
        route = self._route(key)
        if route is None:
            raise KeyError(key)
        return route[0][route[1]]

    def __setitem__(self, key: str, value) -> None:
        if key.startswith("@"):
            self.root()[key[1:]] = value
            return
        route = None if key in self._data else self._route(key)
        if route is None:
            self._data[key] = value
        else:
            route[0][route[1]] = value

    def __contains__(self, key: str) -> bool:
        try:
            self[key]
        except KeyError:
            return False
        return True

    def get(self, key: str, default=None):
        try:
            return self[key]
        except KeyError:
            return default

    def root(self) -> Blackboard:
        return self if self._parent is None else self._parent.root()

    def __repr__(self) -> str:
        return f"Blackboard({self._data!r})"


# ------------------------------------------------------------------------------------------ node classes

class _Wake:
    """The tree's wake-up signal (``WakeUpSignal``): raised by yielding nodes, consumed by ``tick_once``."""

    __slots__ = ("pending",)

    def __init__(self) -> None:
        self.pending = False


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


class _SyncLeaf(_Node):
    """A plain callable (``SimpleActionNode``/``SimpleConditionNode``): called on every tick."""

    __slots__ = ("fn",)

    def __init__(self, node: Node, fn: Callable[[], Status]):
        super().__init__(node)
        self.fn = fn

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


class _Constant(_Node):
    """AlwaysSuccess / AlwaysFailure."""

    __slots__ = ("value",)

    def __init__(self, node: Node, value: int):
        super().__init__(node)
        self.value = value

    def tick(self) -> int:
        self.status = self.value
        return self.value


class _Control(_Node):
    __slots__ = ("children", "n")

    def __init__(self, node: Node, children: list):
        super().__init__(node)
        self.children = tuple(children)
        self.n = len(children)

    def reset_children(self) -> None:
        """``ControlNode::resetChildren`` (also ``haltChildren(0)``)."""
        for c in self.children:
            if c.status == RUNNING:
                c.halt()
            c.status = IDLE

    def halt(self) -> None:
        self.reset_children()
        self.status = IDLE


class _Sequence(_Control):
    """``SequenceNode`` (not async): resumes at the running child; a failure resets every child."""

    __slots__ = ("idx", "skipped")

    def __init__(self, node: Node, children: list):
        super().__init__(node, children)
        self.idx = self.skipped = 0

    def tick(self) -> int:
        if self.status == IDLE or self.status == SKIPPED:
            self.skipped = 0
        self.status = RUNNING
        children, n = self.children, self.n
        while self.idx < n:
            s = children[self.idx].tick()
            if s == RUNNING:
                return RUNNING
            if s == FAILURE:
                self.reset_children()
                self.idx = 0
                self.status = FAILURE
                return FAILURE
            if s == SKIPPED:
                self.skipped += 1
            self.idx += 1
        return self._done(SUCCESS)

    def _done(self, result: int) -> int:
        all_skipped = self.skipped == self.n
        self.reset_children()
        self.idx = self.skipped = 0
        if all_skipped:
            return SKIPPED
        self.status = result
        return result

    def halt(self) -> None:
        self.idx = self.skipped = 0
        _Control.halt(self)

    restart = halt


class _Fallback(_Sequence):
    """``FallbackNode``: the mirror image of Sequence."""

    __slots__ = ()

    def tick(self) -> int:
        if self.status == IDLE or self.status == SKIPPED:
            self.skipped = 0
        self.status = RUNNING
        children, n = self.children, self.n
        while self.idx < n:
            s = children[self.idx].tick()
            if s == RUNNING:
                return RUNNING
            if s == SUCCESS:
                self.reset_children()
                self.idx = 0
                self.status = SUCCESS
                return SUCCESS
            if s == SKIPPED:
                self.skipped += 1
            self.idx += 1
        return self._done(FAILURE)


class _SequenceWithMemory(_Sequence):
    """``SequenceWithMemory``: a failure does not rewind, a halt does not rewind either (BT.CPP 4.8), and
    a child that succeeds from IDLE yields with the wake-up signal."""

    __slots__ = ("wake",)

    def __init__(self, node: Node, children: list, wake: _Wake):
        super().__init__(node, children)
        self.wake = wake

    def tick(self) -> int:
        if self.status == IDLE or self.status == SKIPPED:
            self.skipped = 0
        self.status = RUNNING
        children, n = self.children, self.n
        while self.idx < n:
            child = children[self.idx]
            prev = child.status
            s = child.tick()
            if s == RUNNING:
                return RUNNING
            if s == FAILURE:
                for c in children[self.idx:]:
                    _halt_child(c)
                self.status = FAILURE
                return FAILURE
            self.idx += 1
            if s == SKIPPED:
                self.skipped += 1
            elif prev == IDLE and self.idx < n:
                self.wake.pending = True
                return RUNNING
        return self._done(SUCCESS)

    def halt(self) -> None:
        _Control.halt(self)

    def restart(self) -> None:
        _Sequence.halt(self)


class _ReactiveSequence(_Control):
    """``ReactiveSequence``: ticks every child from the first on each tick; a RUNNING child halts all the
    others. Several children may take turns RUNNING (BT.CPP 4.8 throws only if told to)."""

    __slots__ = ()

    def tick(self) -> int:
        self.status = RUNNING
        all_skipped = True
        for c in self.children:
            s = c.tick()
            if s != SKIPPED:
                all_skipped = False
            if s == RUNNING:
                for other in self.children:  # haltChild, inlined: this is the hot path
                    if other is not c:
                        if other.status == RUNNING:
                            other.halt()
                        other.status = IDLE
                return RUNNING
            if s == FAILURE:
                self.reset_children()
                self.status = FAILURE
                return FAILURE
            if s == SKIPPED:
                _halt_child(c)
        return self._end(all_skipped, SUCCESS)

    def _end(self, all_skipped: bool, result: int) -> int:
        self.reset_children()
        if all_skipped:
            return SKIPPED
        self.status = result
        return result


class _ReactiveFallback(_ReactiveSequence):
    __slots__ = ()

    def tick(self) -> int:
        self.status = RUNNING
        all_skipped = True
        for c in self.children:
            s = c.tick()
            if s != SKIPPED:
                all_skipped = False
            if s == RUNNING:
                for other in self.children:  # haltChild, inlined: this is the hot path
                    if other is not c:
                        if other.status == RUNNING:
                            other.halt()
                        other.status = IDLE
                return RUNNING
            if s == SUCCESS:
                self.reset_children()
                self.status = SUCCESS
                return SUCCESS
            if s == SKIPPED:
                _halt_child(c)
        return self._end(all_skipped, FAILURE)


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

    __slots__ = ("then_skip", "ran", "result")

    def __init__(self, node: Node, child, then_skip: _Port):
        super().__init__(node, child)
        self.then_skip, self.ran, self.result = then_skip, False, IDLE

    def tick(self) -> int:
        if self.ran:
            if self.then_skip.read():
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


class _Traced:
    """Wraps a compiled node to report each tick; only built when ``on_tick`` is given, so an untraced
    tree pays nothing for the feature."""

    __slots__ = ("inner", "path", "node", "hook")

    def __init__(self, inner, path: Path, node: Node, hook: OnTick):
        self.inner, self.path, self.node, self.hook = inner, path, node, hook

    @property
    def status(self) -> int:
        return self.inner.status

    @status.setter
    def status(self, value: int) -> None:
        self.inner.status = value

    def tick(self) -> int:
        s = self.inner.tick()
        self.hook(self.path, self.node, _STATUS[s])
        return s

    def halt(self) -> None:
        self.inner.halt()


# ------------------------------------------------------------------------------------------ ports

@dataclass(frozen=True)
class _Port:
    """A built-in node's input: a literal converted at load, or a ``{key}`` read from a board per tick."""

    value: object = None
    key: str | None = None
    board: Blackboard | None = None
    convert: Callable[[object], object] = int
    where: Node | None = None

    def read(self):
        if self.key is None:
            return self.value
        try:
            return self.convert(self.board[self.key])
        except KeyError:
            raise TickError(f"blackboard key '{self.key}' is not set", self.where.pos) from None
        except ValueError as exc:
            raise TickError(f"blackboard key '{self.key}': {exc}", self.where.pos) from None


def _to_bool(value) -> bool:
    if isinstance(value, bool):
        return value
    text = str(value).strip().lower()
    if text in ("true", "1"):
        return True
    if text in ("false", "0"):
        return False
    raise ValueError(f"'{value}' is not a bool")


def _blackboard_key(text: str) -> str | None:
    """``{key}`` (spaces allowed around it, as BT.CPP strips them) gives ``key``; anything else None."""
    text = text.strip(" ")
    return text[1:-1] if len(text) >= 3 and text[0] == "{" and text[-1] == "}" else None


def _port(node: Node, model: NodeModel, name: str, board: Blackboard, convert=int, kind: str = "int") -> _Port:
    raw = node.get(name)
    if raw is None:
        declared = model.port(name)
        raw = declared.default if declared is not None else None
    if raw is None:
        raise AbteError(f"<{node.tag}> needs the port '{name}'", node.pos, f'add {name}="..."')
    key = _blackboard_key(raw)
    if key is not None:
        return _Port(key=key, board=board, convert=convert, where=node)
    try:
        return _Port(value=convert(raw), where=node)
    except ValueError:
        raise AbteError(f"<{node.tag}> {name}=\"{raw}\" is not a valid {kind}",
                        node.pos) from None


# ------------------------------------------------------------------------------------------ compiling

@dataclass(frozen=True)
class _Build:
    """What compiling one tree needs; ``nodes`` collects every compiled node, parents first."""

    leaves: Mapping[str, Leaf]
    palette: Palette
    trees: Mapping[str, Node]
    on_tick: OnTick | None
    wake: _Wake = field(default_factory=_Wake)
    nodes: list = field(default_factory=list)


def _controls(node: Node, kids: list, board: Blackboard, b: _Build):
    model = b.palette[node.tag]
    tag = node.tag
    if tag == "Parallel":
        return _Parallel(node, kids, _port(node, model, "success_count", board),
                         _port(node, model, "failure_count", board))
    if tag == "ParallelAll":
        return _ParallelAll(node, kids, _port(node, model, "max_failures", board))
    if tag == "SequenceWithMemory":
        return _SequenceWithMemory(node, kids, b.wake)
    return _SIMPLE_CONTROLS[tag](node, kids)


def _decorators(node: Node, child, board: Blackboard, b: _Build):
    model = b.palette[node.tag]
    tag = node.tag
    if tag == "Repeat":
        return _Repeat(node, child, _port(node, model, "num_cycles", board), b.wake)
    if tag == "RetryUntilSuccessful":
        return _Retry(node, child, _port(node, model, "num_attempts", board), b.wake)
    if tag == "RunOnce":
        return _RunOnce(node, child, _port(node, model, "then_skip", board, _to_bool, "bool"))
    if tag in ("ForceSuccess", "ForceFailure"):
        return _Force(node, child, SUCCESS if tag == "ForceSuccess" else FAILURE)
    return _SIMPLE_DECORATORS[tag](node, child)


_SIMPLE_CONTROLS = {"Sequence": _Sequence, "Fallback": _Fallback, "ReactiveSequence": _ReactiveSequence,
                    "ReactiveFallback": _ReactiveFallback, "IfThenElse": _IfThenElse,
                    "WhileDoElse": _WhileDoElse}
_SIMPLE_DECORATORS = {"Inverter": _Inverter, "KeepRunningUntilFailure": _KeepRunningUntilFailure}
CONTROLS = frozenset({*_SIMPLE_CONTROLS, "Parallel", "ParallelAll", "SequenceWithMemory"})
DECORATORS = frozenset({*_SIMPLE_DECORATORS, "Repeat", "RetryUntilSuccessful", "RunOnce", "ForceSuccess",
                        "ForceFailure"})
CONSTANTS = {"AlwaysSuccess": SUCCESS, "AlwaysFailure": FAILURE}
SUPPORTED = frozenset({*CONTROLS, *DECORATORS, *CONSTANTS, "SubTree"})
# BT.CPP's pre- and post-condition attributes: scripts, which this runtime does not run.
SCRIPT_ATTRIBUTES = ("_skipIf", "_successIf", "_failureIf", "_while", "_onSuccess", "_onFailure", "_post",
                     "_onHalted")


def _compile(node: Node, path: Path, board: Blackboard, b: _Build):
    model = _model(node, b)
    slot = len(b.nodes)
    b.nodes.append(None)
    if model.kind == "SubTree":
        built = _SubTree(node, _subtree(node, path, board, b))
    elif node.tag in CONSTANTS:
        built = _Constant(node, CONSTANTS[node.tag])
    elif model.is_leaf:
        impl = b.leaves[node.tag]
        built = _StatefulLeaf(node, impl) if isinstance(impl, StatefulLeaf) else _SyncLeaf(node, impl)
    else:
        kids = [_compile(c, path + (i,), board, b) for i, c in enumerate(node.children)]
        built = _controls(node, kids, board, b) if model.kind == "Control" else _decorators(node, kids[0], board, b)
    b.nodes[slot] = built
    return built if b.on_tick is None else _Traced(built, path, node, b.on_tick)


def _model(node: Node, b: _Build) -> NodeModel:
    """The node's model, after refusing what this runtime cannot run."""
    if node.tag in b.leaves and node.tag not in BUILTINS:
        model = b.palette.get(node.tag) or NodeModel(node.tag, "Action")
    else:
        model = b.palette.require(node.tag, node.pos)
    check_children(node, model)
    scripts = [k for k, _ in node.attrs if k in SCRIPT_ATTRIBUTES]
    if scripts:
        raise AbteError(f"<{node.tag}> has the script attribute {scripts[0]}, which this runtime cannot run",
                        node.pos, "use --runtime btcpp to run it with BehaviorTree.CPP")
    if model.builtin and node.tag not in SUPPORTED:
        raise AbteError(f"<{node.tag}> cannot run in the Python runtime", node.pos,
                        "use --runtime btcpp to run it with BehaviorTree.CPP")
    if not model.builtin and not model.is_leaf:
        raise AbteError(f"custom {model.kind.lower()} <{node.tag}> cannot run in the Python runtime", node.pos,
                        "only leaves (actions and conditions) can be bound to Python")
    if not model.builtin and node.tag not in b.leaves:
        raise AbteError(f"leaf <{node.tag}> has no implementation", node.pos,
                        did_you_mean(node.tag, b.leaves, lambda s: f"<{s}>")
                        or f"bind '{node.tag}' in the leaves mapping")
    return model


def _subtree(node: Node, path: Path, parent: Blackboard, b: _Build):
    """The SubTree's tree compiled against a new board: ``{key}`` attributes remap to the parent's
    keys, other attributes are set as literal strings, ``_autoremap`` shares every public key."""
    tree_id = node.get("ID")
    if tree_id not in b.trees:
        raise AbteError(f"<SubTree ID=\"{tree_id}\"> names no tree", node.pos,
                        did_you_mean(tree_id, b.trees) or "load a Document that defines it")
    remap, literals = {}, {}
    for key, value in node.ports.items():
        target = _blackboard_key(value)
        if target is None:
            literals[key] = value
        else:
            remap[key] = key if target == "=" else target
    auto = _to_bool(node.get("_autoremap", "false"))
    board = Blackboard(parent, remap, auto, literals)
    return _compile(b.trees[tree_id], path + (0,), board, b)


def check_leaves(leaves: Mapping[str, Leaf]) -> None:
    """Every binding is a callable or a StatefulLeaf, and none rebinds a built-in."""
    for name, impl in leaves.items():
        if name in BUILTINS:
            raise AbteError(f"<{name}> is a built-in node and cannot be bound to Python")
        if not (isinstance(impl, StatefulLeaf) or callable(impl)):
            raise AbteError(f"leaf '{name}' is bound to {impl!r}", hint="bind a callable or a StatefulLeaf")


# ------------------------------------------------------------------------------------------ the tree

class Tree:
    """A compiled tree: tick it, halt it, reset it for a new run. ``blackboard`` is its root board."""

    __slots__ = ("root", "blackboard", "_nodes", "_wake")

    def __init__(self, root, blackboard: Blackboard, nodes: list, wake: _Wake):
        self.root, self.blackboard, self._nodes, self._wake = root, blackboard, tuple(nodes), wake

    def tick_once(self) -> Status:
        """``Tree::tickOnce``: tick the root, again at once while RUNNING with the wake-up signal raised,
        and reset the root to IDLE when it completes."""
        root, wake = self.root, self._wake
        s = root.tick()
        if s == RUNNING and wake.pending:
            s = self._settle()
        if s == SUCCESS or s == FAILURE:
            root.status = IDLE
        return _STATUS[s]

    def _settle(self) -> int:
        wake = self._wake
        for _ in range(MAX_SETTLE):
            wake.pending = False
            s = self.root.tick()
            if s != RUNNING or not wake.pending:
                return s
        raise TickError("the tree kept waking itself up without settling", self.root.node.pos,
                        "a Repeat or RetryUntilSuccessful loops forever within one tick; BT.CPP would hang")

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
        self.root.halt()
        for node in self._nodes:
            node.halt()
        self.root.status = IDLE

    def reset(self) -> None:
        """Halt, then put every node back as freshly loaded, for a new run of the same compiled tree.
        The blackboard is left as it is."""
        self.halt()
        for node in self._nodes:
            node.restart()
        self._wake.pending = False

    def __repr__(self) -> str:
        return f"Tree(<{self.root.node.tag}>, {len(self._nodes)} nodes)"


def load(tree: Document | Node, leaves: Mapping[str, Leaf], palette: Palette = BUILTINS,
         tree_id: str | None = None, on_tick: OnTick | None = None) -> Tree:
    """Compile ``tree`` (a document's main tree, or ``tree_id``) with ``leaves`` bound by name.

    Every custom leaf must be bound; a node this runtime cannot run is an :class:`AbteError` here, with
    its position. ``on_tick(path, node, status)`` is called after every node's tick; paths are child
    indices from the tree's root, and a SubTree's tree hangs below its ``<SubTree>`` as child 0."""
    check_leaves(leaves)
    if isinstance(tree, Document):
        trees = tree.all_trees()
        chosen = tree_id or tree.main
        if chosen not in trees:
            raise AbteError(f"no tree '{chosen}' in {tree.path}", hint=did_you_mean(chosen, trees)
                            or "trees here: " + ", ".join(trees))
        root, palette = trees[chosen], tree.palette(palette)
    else:
        trees, root = {}, tree
    b = _Build(leaves, palette, trees, on_tick)
    board = Blackboard()
    compiled = _compile(root, (), board, b)
    return Tree(compiled, board, b.nodes, b.wake)
