"""The built-in actions and conditions that read or write the blackboard: Script, ScriptCondition,
SetBlackboard and UnsetBlackboard, each mirroring the BT.CPP class it names; and the scripts they and the
pre/post-condition attributes run, with BT.CPP's errors raised as :class:`TickError` at the node.
"""

from __future__ import annotations

from collections.abc import Mapping

from ..bt import script
from ..bt.convert import converter
from ..errors import AbteError
from ..bt.tree import Node
from .blackboard import EMPTY, Blackboard, _blackboard_key
from . import numeric
from .script import ScriptFailure, compile_script, to_bool
from .status import FAILURE, SUCCESS, TickError, _Node


class Code:
    """A script (``code``, ``if``, ``_skipIf``, ...), compiled at load. A ``{key}`` script port is refused:
    BT.CPP reads the script when it builds the node, when no entry can hold a value yet.

    ``run()`` gives the script's value and ``truth()`` that value cast to bool (``.cast<bool>()``), both
    with BT.CPP's errors as a TickError at the node; a statement on numbers runs on :mod:`.numeric`'s
    fast path, which hands anything else to the general evaluation (``fn``, None for an empty script).
    ``fast`` is the condition's fast path as source (:class:`~.numeric.Condition`), when it has one."""

    __slots__ = ("node", "what", "board", "text", "fn", "run", "fast", "truth")

    def __init__(self, node: Node, what: str, text: str, board: Blackboard, enums: Mapping[str, int]):
        if not what.startswith("_") and _blackboard_key(text) is not None:
            raise AbteError(f"<{node.tag}> {what}=\"{text}\" is read from the blackboard before it can be set",
                            node.pos, f"BT.CPP refuses it at load (missing port [{what}]); write the script itself")
        self.node, self.what, self.board = node, what, board
        condition = what.startswith("_")  # BT.CPP parses a condition even when empty, and refuses that
        self.text = text
        statements = script.check(text, what, node.pos) if text or condition else None
        self.fn = compile_script(statements, enums) if statements else None
        self.run = self._runner(statements or (), enums)
        self.truth = self._truth(statements or (), enums)

    def __call__(self):
        return self.run()

    def _runner(self, statements: tuple, enums: Mapping[str, int]):
        if not statements:
            def nothing():
                raise TickError(f"<{self.node.tag}> {self.what}: there is no script to run", self.node.pos,
                                "BT.CPP throws bad_function_call for an empty script")
            return nothing
        steps = [self._statement(s, enums) for s in statements]
        if len(steps) == 1:
            return steps[0]
        *first, last = steps

        def run():
            for step in first:
                step()
            return last()

        return run

    def _statement(self, statement: tuple, enums: Mapping[str, int]):
        general, board = compile_script((statement,), enums), self.board

        def slow():
            try:
                return general(board)
            except ScriptFailure as exc:
                raise self._failed("error in script", exc) from None

        return numeric.statement(statement, enums, board, slow) or slow

    def _truth(self, statements: tuple, enums: Mapping[str, int]):
        run = self.run

        def truth() -> bool:
            v = run()
            if type(v) is float and v >= 0.0:  # a comparison's value: the common case
                return v != 0.0
            try:
                return to_bool(v)
            except ScriptFailure as exc:
                raise self._failed("its value is not a bool", exc) from None

        self.fast = numeric.condition(statements[0], enums) if len(statements) == 1 else None
        return truth if self.fast is None else numeric.test(self.fast, self.board, truth)

    def _failed(self, what: str, exc: Exception) -> TickError:
        btcpp = f"Error in script [{self.text}]\n{exc}" if what == "error in script" else str(exc)
        return TickError(f"<{self.node.tag}> {self.what}: {what} [{self.text}]: {exc}", self.node.pos, btcpp=btcpp)


class _Script(_Node):
    """``ScriptNode``: runs its code, SUCCESS (an empty ``code`` runs nothing)."""

    __slots__ = ("code",)

    def __init__(self, node: Node, code: Code):
        super().__init__(node)
        self.code = code

    def tick(self) -> int:
        if self.code.fn is not None:
            self.code()
        self.status = SUCCESS
        return SUCCESS


class _ScriptCondition(_Script):
    """``ScriptCondition``: SUCCESS when its code's value casts to true, FAILURE otherwise."""

    __slots__ = ()

    def tick(self) -> int:
        self.status = s = SUCCESS if self.code.truth() else FAILURE
        return s


class _SetBlackboard(_Node):
    """``SetBlackboardNode``: ``value`` (text, or a ``{key}``'s value with its type) into ``output_key``."""

    __slots__ = ("board", "value", "output")

    def __init__(self, node: Node, board: Blackboard):
        super().__init__(node)
        self.board, self.value, self.output = board, node.get("value", ""), node.get("output_key")

    def tick(self) -> int:
        board, target = self.board, self._target()
        source = _blackboard_key(self.value)
        exists = target in board
        if source is not None:
            if source not in board:
                raise TickError("<SetBlackboard> cannot find the entry its value names", self.node.pos,
                                f"'{source}' is not on the blackboard")
            if not exists:
                board.declare(target, board.type_of(source))
            value = board[source]
        else:
            value = self._parsed(target) if exists else self.value
            if not exists:
                board.declare(target, "std::string")
        if value is EMPTY and source is not None:
            self.status = FAILURE
            return FAILURE
        board[target] = value
        self.status = SUCCESS
        return SUCCESS

    def _parsed(self, target: str):
        """The text as the existing entry's type (``PortInfo::parseString``). An entry a script made has no
        type: BT.CPP finds no conversion, stores nothing, and types the entry ``BT::Any``, which no text
        converts to the next time."""
        declared = self.board.type_of(target)
        if declared is None:
            self.board.retype(target, "BT::Any")
            return EMPTY
        if declared == "BT::Any":
            raise TickError(f"<SetBlackboard> can't convert string [{self.value}] to type [BT::Any]", self.node.pos)
        convert = converter(declared)
        try:
            return self.value if convert is None else convert(self.value)
        except ValueError as exc:
            raise TickError(f"<SetBlackboard> can't convert string [{self.value}]: {exc}", self.node.pos) from None

    def _target(self) -> str:
        key = _blackboard_key(self.output) if self.output else None
        if key is None:
            return self.output
        target = self.board.get(key)
        if target is None:
            raise TickError("<SetBlackboard> missing port [output_key]", self.node.pos)
        return str(target)


class _UnsetBlackboard(_Node):
    """``UnsetBlackboardNode``: removes ``key``; SUCCESS whether it was there or not."""

    __slots__ = ("board", "key")

    def __init__(self, node: Node, board: Blackboard):
        super().__init__(node)
        self.board, self.key = board, node.get("key")

    def tick(self) -> int:
        self.board.unset(self.key)
        self.status = SUCCESS
        return SUCCESS

