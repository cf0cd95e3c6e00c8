"""The trees a :class:`~abte_dsl.behaviortree.BehaviorTreeFactory` creates, their nodes and blackboards, and
the enums and errors of ``behaviortreepy``'s API."""

from __future__ import annotations

import enum
import time
from collections.abc import Callable

from .. import runtime
from ..bt.tree import Node
from ..errors import AbteError, AbteErrors
from ..runtime import Blackboard as _Board
from ..runtime.blackboard import EMPTY
from ..runtime.observe import Watch
from ..runtime.script import ScriptFailure, from_python, to_bool, to_double, to_int, to_text


class _Enum(enum.IntEnum):
    """Printed as the bindings print theirs (``NodeStatus.SUCCESS``)."""

    __str__ = enum.Enum.__str__


class NodeStatus(_Enum):
    """BT.CPP's ``NodeStatus``, same values (the runtime's :class:`~abte_dsl.runtime.Status` compares equal)."""

    IDLE = 0
    RUNNING = 1
    SUCCESS = 2
    FAILURE = 3
    SKIPPED = 4


class NodeType(_Enum):
    """BT.CPP's ``NodeType``, same values."""

    UNDEFINED = 0
    ACTION = 1
    CONDITION = 2
    CONTROL = 3
    DECORATOR = 4
    SUBTREE = 5


class PortDirection(_Enum):
    """BT.CPP's ``PortDirection``, same values."""

    INPUT = 0
    OUTPUT = 1
    INOUT = 2


class BehaviorTreeError(RuntimeError):
    """What ``behaviortreepy`` raises as ``RuntimeError``."""


def _runtime_error(err: AbteError) -> BehaviorTreeError:
    """BT.CPP's text of the error BT.CPP meets first (what ``VerifyXML`` finds before what building the tree
    finds), then ours: every error, with its position and hint."""
    errors = err.errors if isinstance(err, AbteErrors) else (err,)
    first = (next((e for e in errors if (e.btcpp or "").startswith("Error at line")), None)
             or next((e for e in errors if e.btcpp), None))
    return BehaviorTreeError(f"{first.btcpp}\n{err}" if first is not None else str(err))


def to_string(status: NodeStatus) -> str:
    return NodeStatus(status).name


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


class NodeConfig:
    """What BT.CPP configures a node with; here its ``blackboard`` (its tree instance's)."""

    def __init__(self, blackboard: Blackboard):
        self.blackboard = blackboard


# ------------------------------------------------------------------------------------------ nodes, trees

_TYPES = {"Action": NodeType.ACTION, "Condition": NodeType.CONDITION, "Control": NodeType.CONTROL,
          "Decorator": NodeType.DECORATOR, "SubTree": NodeType.SUBTREE}


class TreeNode:
    """A node of a created tree, as callbacks receive it and ``Tree.root_node()`` gives it: its name,
    uid, BT.CPP's full path, status and type, and its configuration (its blackboard). A node registered
    from Python has no ports: ``get_input_*`` gives None, as in ``behaviortreepy``."""

    def __init__(self, node: Node, watch: Watch | None = None, uid: int = 0):
        self._node, self._watch, self._uid = node, watch, uid

    def _bind(self, watch: Watch, uid: int) -> None:
        self._watch, self._uid = watch, uid

    @property
    def _info(self):
        return self._watch.nodes[self._uid - 1]

    def name(self) -> str:
        return self._info.name if self._watch else self._node.get("name") or self._node.tag

    def full_path(self) -> str:
        return self._info.path

    def uid(self) -> int:
        return self._uid

    def status(self) -> NodeStatus:
        return NodeStatus(self._watch.status(self._uid))

    def type(self) -> NodeType:
        return _TYPES[self._info.kind]

    def is_halted(self) -> bool:
        return self.status() == NodeStatus.IDLE

    def config(self) -> NodeConfig:
        return NodeConfig(Blackboard(self._watch.instances[self._info.subtree].board))

    def halt_node(self) -> None:
        self._info.compiled.halt()

    def execute_tick(self) -> NodeStatus:
        return NodeStatus(self._info.compiled.tick())

    def get_input_string(self, key: str) -> None:
        return None

    get_input_int = get_input_double = get_input_bool = get_input_string

    def set_output_string(self, key: str, value) -> None:
        raise TypeError(f"<{self._node.tag}> has no port [{key}]: a node registered from Python has no ports")

    set_output_int = set_output_double = set_output_bool = set_output_string

    def __repr__(self) -> str:
        return f"<TreeNode {self._node.tag} uid={self._uid}>"


class _Call:
    """A registered callback bound to its node: called with the runtime's arguments and then the node."""

    __slots__ = ("fn", "node")

    def __init__(self, fn: Callable, node: TreeNode):
        self.fn, self.node = fn, node

    def __call__(self, *args):
        return self.fn(*args, self.node)


class Tree:
    """A created tree: tick it, halt it, read its root blackboard and its nodes. Like BT.CPP's, it halts
    itself when it goes (a RUNNING action gets its ``on_halted``)."""

    def __init__(self, tree: runtime.Tree, blackboard: Blackboard, factory: object):
        self._tree, self._blackboard, self._factory = tree, blackboard, factory
        self._watch = Watch(tree)
        for info in self._watch.nodes:
            for attr in ("fn", "on_start", "on_running", "on_halted"):
                call = getattr(info.body, attr, None)
                if isinstance(call, _Call):
                    call.node._bind(self._watch, info.uid)

    def _call(self, tick):
        try:
            result = tick()
        except AbteError as err:
            raise _runtime_error(err) from None
        return None if result is None else NodeStatus(result)

    def tick_once(self) -> NodeStatus:
        return self._call(self._tree.tick_once)

    def tick_exactly_once(self) -> NodeStatus:
        return self._call(self._tree.tick_exactly_once)

    def tick_while_running(self, sleep_ms: int = 10) -> NodeStatus:
        """Tick until the root completes, sleeping up to ``sleep_ms`` between ticks (less when a waiting
        node's deadline comes first, as BT.CPP's sleep ends on the wake-up signal)."""
        status = self.tick_once()
        while status == NodeStatus.RUNNING:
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

    def root_node(self) -> TreeNode:
        return TreeNode(self._watch.nodes[0].node, self._watch, 1)

    def __del__(self) -> None:
        try:
            self._tree.halt()
        except Exception:  # noqa: BLE001 - a halt callback that fails while the tree goes has no one to tell
            pass
