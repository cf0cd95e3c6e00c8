"""BT.CPP 4's scripting language, read: :func:`parse` turns a script (a ``Script`` node's ``code``, a
``_skipIf``, ...) into a small tree of tuples, or raises :class:`ScriptError` with the column in the script.

The grammar is ``script.lark`` beside this module. What Lark's LALR parser cannot say is checked here, as
BT.CPP's lexy grammar has it: a comparison's operand is arithmetic, bitwise or a ``..`` concatenation,
never two of them unparenthesised; a number may not run into a letter, ``_`` or ``.`` (``3abc``, ``1..2``); a name may
not start with ``true``/``false``; an integer literal fits 64 bits and a real is finite. A newline is a blank
anywhere (BT.CPP's ``stmt`` skips it as whitespace), so statements on several lines still need their ``;``.
The tuples (``script.py`` in the runtime evaluates them):

``("lit", value)`` (int, float or str), ``("name", key)``, ``("neg", e)``, ``("not", e)``, ``("compl", e)``,
``("bin", op, a, b)``, ``("cmp", ops, operands)``, ``("if", cond, then, else)``, ``("assign", op, target, e)``,
and a script is a tuple of statements.
"""

from __future__ import annotations

import math
from functools import cache, lru_cache
from pathlib import Path

from lark import Lark, Token, Transformer, UnexpectedInput, v_args
from lark.exceptions import VisitError

from ..errors import Position, ScriptError

GRAMMAR = Path(__file__).with_name("script.lark")
# The operator families a comparison operand may not mix: "n" is the prefix minus, "." is "..".
FAMILIES = (frozenset("+-*/n"), frozenset("&|^~!"), frozenset("."))


def _at(col: int, line: int = 1) -> Position:
    """Line ``line``, column ``col`` (both 1-based) of a script read alone."""
    return Position("<script>", line, col)


def _offset(text: str, offset: int) -> Position:
    """Where the character at ``offset`` (0-based) of ``text`` is."""
    line = text.count("\n", 0, offset) + 1
    return _at(offset - (text.rfind("\n", 0, offset) + 1) + 1, line)


@cache
def _parser() -> Lark:
    return Lark(GRAMMAR.read_text(encoding="utf-8"), parser="lalr", maybe_placeholders=False)


@lru_cache(maxsize=4096)
def parse(text: str) -> tuple:
    """The statements of ``text``; :class:`ScriptError` when BT.CPP's parser would refuse it. The result is
    made of tuples, so the last few thousand scripts read are kept: a large tree repeats its scripts, and
    reading one costs a Lark parse (checking a 7.7 MB tree took seconds per thousand repeated scripts)."""
    if not text.strip():
        raise ScriptError("empty script", _at(1))
    try:
        tree = _parser().parse(text)
    except UnexpectedInput as exc:
        token = getattr(exc, "token", None)
        at_end = token is not None and token.type == "$END"
        where = _offset(text, len(text)) if at_end or exc.column < 1 else _at(exc.column, exc.line)
        raise ScriptError(_unexpected(exc, text), where) from None
    try:
        return _Build(text).transform(tree)[0]
    except VisitError as exc:
        raise exc.orig_exc from None


def check(text: str, what: str, pos: Position) -> tuple:
    """:func:`parse`, with a refusal as a :class:`ScriptError` at ``pos`` (the attribute's place in its
    tree) naming the column in the script."""
    try:
        return parse(text)
    except ScriptError as exc:
        where = f"column {exc.col}" if exc.line == 1 else f"line {exc.line}, column {exc.col}"
        raise ScriptError(f"{what}: script error at {where}: {exc.message}", pos,
                          "BT.CPP refuses the tree at load; see docs/interop.md for the scripting language") from None


def _unexpected(exc: UnexpectedInput, text: str) -> str:
    token = getattr(exc, "token", None)
    if token is not None and token.type == "$END":
        return "unexpected end of script"
    if token is not None:
        return f"unexpected '{token}'"
    return f"unexpected '{text[exc.pos_in_stream]}'" if exc.pos_in_stream < len(text) else "unexpected end"


def _group(node) -> frozenset:
    """The operators outside parentheses in an operand: a comparison operand may not mix the families."""
    return node[-1] if isinstance(node, list) else frozenset()


def _strip(node):
    return node[0] if isinstance(node, list) else node


@v_args(inline=True)
class _Build(Transformer):
    """Lark's tree to the tuples; nodes still inside a comparison operand travel as ``[node, group]``."""

    def __init__(self, text: str):
        super().__init__()
        self.text = text

    def start(self, *statements):
        return (tuple(self._close(s) for s in statements),)

    def _close(self, node):
        group = _group(node)
        if sum(1 for family in FAMILIES if group & family) > 1:
            raise ScriptError("arithmetic, bitwise and '..' operators mixed without parentheses", _at(1))
        return _strip(node)

    def number(self, token: Token):
        end = token.end_pos
        if end < len(self.text) and (self.text[end].isalpha() or self.text[end] in "_."):
            raise ScriptError(f"invalid suffix on number literal '{token}'", _offset(self.text, end))
        raw = str(token)
        if raw.lower().startswith("0x"):
            return ("lit", int(raw, 16))
        if any(c in raw for c in ".eE"):
            value = float(raw)
            if math.isinf(value):
                raise ScriptError(f"number literal '{raw}' is out of range", _at(token.column, token.line))
            return ("lit", value)
        value = int(raw)
        if not -2**63 <= value < 2**63:
            raise ScriptError(f"integer literal '{raw}' does not fit 64 bits", _at(token.column, token.line))
        return ("lit", value)

    def string(self, token: Token):
        return ("lit", str(token)[1:-1])

    def true(self):
        return ("lit", 1)

    def false(self):
        return ("lit", 0)

    def name(self, token: Token):
        for word in ("true", "false"):
            if token.startswith(word) and len(token) > len(word):
                raise ScriptError(f"unexpected '{token[len(word):]}' after {word}", _at(token.column + len(word), token.line))
        return ("name", str(token))

    def paren(self, inner):
        return self._close(inner)

    def negate(self, operand):
        return [("neg", _strip(operand)), _group(operand) | {"n"}]

    def unary(self, op: Token, operand):
        return [("not" if op == "!" else "compl", _strip(operand)), _group(operand) | {str(op)}]

    def binary(self, left, op: Token, right):
        if op in ("&&", "||"):
            return ("bin", str(op), self._close(left), self._close(right))
        group = _group(left) | _group(right) | {"." if op == ".." else str(op)}
        return [("bin", str(op), _strip(left), _strip(right)), group]

    def compare(self, *items):
        operands = tuple(self._close(x) for x in items[::2])
        return ("cmp", tuple(str(op) for op in items[1::2]), operands)

    def ifelse(self, cond, then, other):
        return ("if", self._close(cond), self._close(then), self._close(other))

    def assign(self, target, op: Token, value):
        return ("assign", str(op), self._close(target), self._close(value))
