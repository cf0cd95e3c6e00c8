"""The built-ins that follow blackboard entries: Switch2 to Switch6 (a child per matching case), the
loops LoopInt, LoopDouble, LoopString and LoopBool (one queue item per tick), and WasEntryUpdated,
SkipUnlessUpdated and WaitValueUpdate (an entry written since they last looked). Each mirrors the BT.CPP
class it names.
"""

from __future__ import annotations

import re
from collections import deque

from ..bt.convert import STATUSES, converter
from ..bt.tree import Node
from ..errors import AbteError
from .blackboard import EMPTY, Blackboard, _blackboard_key
from .controls import _Control
from .decorators import _Decorator
from .script import from_python, to_text
from .status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, TickError, _halt_child, _Node

_INT = re.compile(r"-?[0-9]+")
_REAL = re.compile(r"-?(?:inf(?:inity)?|nan|(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)", re.I)


def _text_port(node: Node, name: str, board: Blackboard):
    """``getInput<std::string>``: a reader of the port's text, ``None`` where BT.CPP's read fails."""
    raw = node.get(name)
    key = _blackboard_key(raw) if raw is not None else None
    if key is None:
        return lambda: raw

    def read():
        value = board.get(key)
        return None if value is None else to_text(value)

    return read


def _as_int(text: str, enums) -> int | None:
    if text in enums:
        return enums[text]
    match = _INT.match(text)
    value = int(match.group()) if match else None
    return value if value is not None and -2**31 <= value < 2**31 else None


def same_text(a: str, b: str, enums) -> bool:
    """``CheckStringEquality``: as text, then as leading integers (or enums), then as doubles within a
    float epsilon."""
    if a == b:
        return True
    x, y = _as_int(a, enums), _as_int(b, enums)
    if x is not None and y is not None and x == y:
        return True
    u, v = _REAL.match(a), _REAL.match(b)
    return bool(u and v and abs(float(u.group()) - float(v.group())) <= 1.1920928955078125e-07)


class _Switch(_Control):
    """``SwitchNode<N>``: ticks the child of the first case equal to ``variable``, else the last child;
    a change of case halts the child that was running."""

    __slots__ = ("variable", "cases", "enums", "running")

    def __init__(self, node: Node, children: list, board: Blackboard, enums):
        super().__init__(node, children)
        self.variable = _text_port(node, "variable", board)
        self.cases = [_text_port(node, f"case_{i}", board) for i in range(1, self.n)]
        self.enums, self.running = enums, -1

    def tick(self) -> int:
        match = self.n - 1
        variable = self.variable()
        if variable is not None:
            for i, case in enumerate(self.cases):
                value = case()
                if value is not None and same_text(variable, value, self.enums):
                    match = i
                    break
        if self.running != -1 and self.running != match:
            _halt_child(self.children[self.running])
        s = self.children[match].tick()
        if s == SKIPPED:
            self.running = -1
            return SKIPPED
        if s == RUNNING:
            self.running = match
        else:
            self.reset_children()
            self.running = -1
        self.status = s
        return s

    def halt(self) -> None:
        self.running = -1
        _Control.halt(self)

    restart = halt


# ------------------------------------------------------------------------------------------ loops

LOOP_ITEMS = {"LoopInt": "int", "LoopDouble": "double", "LoopBool": "bool", "LoopString": "std::string"}


def static_queue(node: Node, text: str) -> list:
    """A loop's literal queue, converted item by item (``convertFromString<SharedQueue<T>>``)."""
    try:
        return [from_python(v) for v in converter(f"SharedQueue<{LOOP_ITEMS[node.tag]}>")(text)]
    except ValueError as exc:
        raise AbteError(f'<{node.tag}> queue="{text}" is not a valid queue', node.pos,
                        f"BT.CPP refuses it at load: {exc}") from None


class _Loop(_Decorator):
    """``LoopNode<T>``: each tick pops one item into ``value`` and ticks the child with it; when the queue
    is empty, ``if_empty``. A literal queue starts again from full each time the loop starts from IDLE;
    a ``{key}`` queue is the entry's own list (a Python list or deque), consumed as it is popped."""

    __slots__ = ("board", "static", "key", "value", "if_empty", "current", "child_running")

    def __init__(self, node: Node, child, board: Blackboard):
        super().__init__(node, child)
        raw = node.get("queue", "")
        self.board, self.key = board, _blackboard_key(raw)
        self.static = None if self.key is not None else static_queue(node, raw)
        self.value = _blackboard_key(node.get("value", ""))
        self.if_empty = node.get("if_empty", "SUCCESS")
        self.current, self.child_running = None, False

    def tick(self) -> int:
        popped = False
        if self.status == IDLE:
            self.child_running = False
            if self.static is not None:
                self.current = deque(self.static)
        if not self.child_running:
            if self.static is None:
                self.current = self._shared()
            if self.current:
                item = self.current.popleft()
                popped = True
                if self.value is not None:
                    self.board[self.value] = item
        if not popped and not self.child_running:
            return self._empty()
        self.status = RUNNING
        s = self.child.tick()
        self.child_running = s == RUNNING
        if s == SUCCESS or s == FAILURE:
            _halt_child(self.child)
        if s == FAILURE:
            self.status = FAILURE
            return FAILURE
        return RUNNING

    def _shared(self):
        queue = self.board[self.key] if self.key in self.board else None
        if queue is None:
            return None
        if queue is EMPTY or not isinstance(queue, (list, deque)):
            raise TickError(f"<{self.node.tag}> queue '{self.key}' holds no queue", self.node.pos,
                            "BT.CPP casts the entry to a SharedQueue and throws")
        if isinstance(queue, list):
            queue = deque(queue)
            self.board[self.key] = queue
        return queue

    def _empty(self) -> int:
        if self.if_empty not in STATUSES:
            raise TickError(f"<{self.node.tag}> if_empty=\"{self.if_empty}\" is not a status", self.node.pos)
        s = STATUSES.index(self.if_empty)
        if s != SKIPPED:
            self.status = s
        return s


# ------------------------------------------------------------------------------------------ updates

def _entry_key(node: Node) -> str:
    raw = node.get("entry", "")
    return _blackboard_key(raw) or raw


class _WasEntryUpdated(_Node):
    """``EntryUpdatedAction``: SUCCESS when ``entry`` was written since this node last looked."""

    __slots__ = ("board", "key", "seen")

    def __init__(self, node: Node, board: Blackboard):
        super().__init__(node)
        self.board, self.key, self.seen = board, _entry_key(node), 0

    def updated(self) -> bool:
        if self.key not in self.board:
            return False
        current, previous = self.board.sequence(self.key), self.seen
        self.seen = current
        return current != previous

    def tick(self) -> int:
        self.status = s = SUCCESS if self.updated() else FAILURE
        return s

    def restart(self) -> None:
        self.seen, self.status = 0, IDLE


class _EntryUpdated(_Decorator):
    """``EntryUpdatedDecorator`` (SkipUnlessUpdated: SKIPPED, WaitValueUpdate: RUNNING when not updated):
    ticks the child when ``entry`` was written since it last looked, and while the child runs. Like
    BT.CPP 4.8, its halt forgets only that the child was running."""

    __slots__ = ("probe", "otherwise", "running")

    def __init__(self, node: Node, child, board: Blackboard, otherwise: int):
        super().__init__(node, child)
        self.probe, self.otherwise, self.running = _WasEntryUpdated(node, board), otherwise, False

    def tick(self) -> int:
        if not self.running and not self.probe.updated():
            if self.otherwise != SKIPPED:
                self.status = self.otherwise
            return self.otherwise
        s = self.child.tick()
        self.running = s == RUNNING
        if s == SUCCESS or s == FAILURE:
            _halt_child(self.child)
        if s != SKIPPED:
            self.status = s
        return s

    def halt(self) -> None:
        self.running = False
        self.status = IDLE

    def restart(self) -> None:
        self.running, self.status = False, IDLE
        self.probe.restart()

