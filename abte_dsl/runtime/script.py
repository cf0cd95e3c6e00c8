"""BT.CPP 4's scripting language, run: :func:`compile_script` turns the statements
:func:`abte_dsl.bt.script.parse` reads into one Python function of the blackboard.

Values are BT.CPP's ``Any`` as Python holds them: ``int`` (int64), ``float`` (double), ``str``, and
:data:`~.blackboard.EMPTY` for an entry that exists without a value. The rules are
``scripting/operators.hpp``'s, with their surprises kept: arithmetic and comparisons give doubles
(``1 + 2`` is 3.0, ``1 < 2`` is 1.0) while a literal stays an int; both operands are evaluated before
``&&`` or ``||`` looks at them; an int is a bool only if it is 0 or 1; ``==`` between doubles allows a
float epsilon; a string meets a number through its leading digits (or ``true``/``false``, or an enum
name); ``a .. b`` of two numbers is empty; an entry keeps its first type, so ``a := 1; a := 2.5`` fails
and ``a := 1; a := '7'`` stores 7.0; a double becomes text with six decimals (``std::to_string``).

Statements on numbers also have a fast path, :mod:`.numeric`, which hands everything else to these.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping

from ..bt.convert import converter
from .blackboard import EMPTY


class ScriptFailure(Exception):
    """A script failed while running, where BT.CPP throws; the node turns it into a TickError."""


EPSILON = 1.1920928955078125e-07  # std::numeric_limits<float>::epsilon()
_LEADING_DOUBLE = re.compile(r"-?(?:inf(?:inity)?|nan|(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)", re.I)
_LEADING_INT = re.compile(r"-?[0-9]+")

Script = Callable[[object], object]


# ------------------------------------------------------------------------------------------ values

def is_number(v) -> bool:
    return type(v) is int or type(v) is float


def to_double(v) -> float:
    if type(v) is float:
        return v
    if type(v) is int:
        return float(v)
    if type(v) is str:
        match = _LEADING_DOUBLE.match(v)  # std::from_chars: no blank, no '+', trailing text ignored
        if match is None:
            raise ScriptFailure("Any failed string to number conversion")
        return float(match.group())
    raise ScriptFailure("Any::cast failed because it is empty")


def to_int(v) -> int:
    if type(v) is int:
        return v
    if type(v) is float:
        if not math.isfinite(v) or v != int(v):
            raise ScriptFailure("Invalid floating point to integer conversion")
        return int(v)
    if type(v) is str:
        match = _LEADING_INT.match(v)
        if match is None:
            raise ScriptFailure("Any failed string to number conversion")
        return int(match.group())
    raise ScriptFailure("Any::cast failed because it is empty")


def to_bool(v) -> bool:
    """``Any::cast<bool>`` (``convertNumber``): a negative number never casts, an int must then be 0 or 1, a
    double is true when non-zero, a string never casts."""
    if type(v) is int or type(v) is float:
        if v < 0:
            raise ScriptFailure("Value is negative and can't be converted to unsigned")
        if type(v) is int and v > 1:
            raise ScriptFailure("Implicit casting to bool is not allowed")
        return v != 0
    if type(v) is str:
        raise ScriptFailure("[Any::convert]: no known safe conversion between [std::string] and [bool]")
    raise ScriptFailure("Any::cast failed because it is empty")


def to_text(v) -> str:
    """``Any::cast<std::string>``: a double as ``std::to_string`` writes it."""
    if type(v) is str:
        return v
    if type(v) is int:
        return str(v)
    if type(v) is float:
        if math.isnan(v):
            return "-nan" if math.copysign(1.0, v) < 0 else "nan"
        return "%f" % v
    raise ScriptFailure("Any::cast failed because it is empty")


def from_python(value):
    """A value a Python leaf stored: a bool is an int, as in BT.CPP's Any."""
    return int(value) if type(value) is bool else value


# ------------------------------------------------------------------------------------------ compiling

def compile_script(statements: tuple, enums: Mapping[str, int] | None = None) -> Script:
    """The parsed ``statements`` as ``run(board) -> value``, the value of the last one."""
    enums = enums or {}
    steps = [_compile(s, enums) for s in statements]
    if len(steps) == 1:
        return steps[0]
    *first, last = steps

    def run(board):
        for step in first:
            step(board)
        return last(board)

    return run


def _compile(node: tuple, enums: Mapping[str, int]) -> Script:
    return _COMPILERS[node[0]](node, enums)


def _literal(node, enums):
    value = node[1]
    return lambda board: value


def _name(node, enums):
    key = node[1]
    if key in enums:
        value = float(enums[key])
        return lambda board: value

    def read(board):
        try:
            return board[key]
        except KeyError:
            raise ScriptFailure(f"Variable not found: {key}") from None

    return read


def _unary(node, enums):
    operand, op = _compile(node[1], enums), node[0]

    def run(board):
        v = operand(board)
        if type(v) is str:
            raise ScriptFailure("Invalid operator for std::string")
        if not is_number(v):
            raise ScriptFailure("ExprUnaryArithmetic: undefined")
        d = float(v)
        if op == "neg":
            return -d
        if op == "not":
            return float(d == 0.0)
        if not -2.0**63 <= d <= 2.0**63:
            raise ScriptFailure("Number out of range for bitwise operation")
        return float(~int(d))

    return run


def _divide(a: float, b: float) -> float:
    if b != 0.0:
        return a / b
    if math.isnan(a):
        return a
    if a == 0.0:
        return -math.nan  # x86's default NaN, which C++ prints as -nan
    return math.copysign(math.inf, a) * math.copysign(1.0, b)


_ARITHMETIC = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b, "/": _divide}
_BITWISE = {"&": lambda a, b: a & b, "|": lambda a, b: a | b, "^": lambda a, b: a ^ b}
_LOGIC = {"&&": lambda a, b: a and b, "||": lambda a, b: a or b}


def _numbers(op: str, a, b):
    """Both operands numbers: BT.CPP's first branch of ``ExprBinaryArithmetic::evaluate``."""
    if op in _ARITHMETIC:
        return _ARITHMETIC[op](float(a), float(b))
    if op in _BITWISE:
        try:
            return float(_BITWISE[op](to_int(a), to_int(b)))
        except ScriptFailure:
            raise ScriptFailure("Binary operators are not allowed if one of the operands is not an integer") from None
    if op in _LOGIC:
        try:
            return float(_LOGIC[op](to_bool(a), to_bool(b)))
        except ScriptFailure:
            raise ScriptFailure("Logic operators are not allowed if one of the operands is not castable to bool") \
                from None
    return EMPTY  # ".." of two numbers


def _binary(node, enums):
    op, left, right = node[1], _compile(node[2], enums), _compile(node[3], enums)

    def run(board):
        a, b = left(board), right(board)
        if a is EMPTY or b is EMPTY:
            side = "left" if a is EMPTY else "right"
            raise ScriptFailure(f"The {side} operand of the operator [{op}] is not initialized")
        if is_number(a) and is_number(b):
            return _numbers(op, a, b)
        if type(a) is str and type(b) is str and op in ("+", ".."):
            return a + b
        if op == "..":
            return to_text(a) + to_text(b)
        raise ScriptFailure("Operation not permitted")

    return run


def _string_number(text: str, enums: Mapping[str, int]) -> float:
    """``StringToDouble``: ``true``, ``false``, an enum's name, or the text's leading number."""
    if text in ("true", "false"):
        return float(text == "true")
    if text in enums:
        return float(enums[text])
    return to_double(text)


_ORDER = {"<": lambda a, b: a < b, ">": lambda a, b: a > b, "<=": lambda a, b: a <= b,
          ">=": lambda a, b: a >= b, "==": lambda a, b: a == b, "!=": lambda a, b: a != b}
# Between numbers (as doubles), == and != allow a float epsilon (BT.CPP's IsSame).
_NUMERIC = {**_ORDER, "==": lambda a, b: abs(a - b) <= EPSILON, "!=": lambda a, b: abs(a - b) > EPSILON}


def _compare(node, enums):
    ops, operands = node[1], [_compile(x, enums) for x in node[2]]
    steps = [(op, _NUMERIC[op], _ORDER[op], operand) for op, operand in zip(ops, operands[1:])]
    first = operands[0]

    def run(board):
        a = first(board)
        for op, numeric, order, operand in steps:
            b = operand(board)
            if (type(a) is int or type(a) is float) and (type(b) is int or type(b) is float):
                holds = numeric(float(a), float(b))
            elif type(a) is str and type(b) is str:
                holds = order(a, b)
            else:
                holds = _mixed(op, numeric, a, b, enums)
            if not holds:
                return 0.0
            a = b
        return 1.0

    return run


def _mixed(op: str, numeric, a, b, enums) -> bool:
    """A comparison of a string with a number (the string read as one), or with an empty entry."""
    if a is EMPTY or b is EMPTY:
        side = "left" if a is EMPTY else "right"
        raise ScriptFailure(f"The {side} operand of the operator [{op}] is not initialized")
    x = _string_number(a, enums) if type(a) is str else float(a)
    y = _string_number(b, enums) if type(b) is str else float(b)
    return numeric(x, y)


def _if(node, enums):
    cond, then, other = (_compile(x, enums) for x in node[1:])

    def run(board):
        v = cond(board)
        chosen = (type(v) is str and len(v) > 0) or to_double(v) != 0.0
        return then(board) if chosen else other(board)

    return run


def _assign(node, enums):
    op, target, value = node[1], node[2], _compile(node[3], enums)
    if target[0] != "name":
        def refuse(board):
            raise ScriptFailure("Assignment left operand not a blackboard entry")
        return refuse
    key = target[1]

    def run(board):
        data = board._data
        if key in data and key not in board.types:  # an entry of this board that a script made
            dst = data[key]
            if dst is not EMPTY:
                v = value(board)
                if type(v) is not type(dst) or op not in (":=", "="):
                    v = _assigned(op, dst, v, key, enums, None) if v is not EMPTY else _unset(op)
                board[key] = v
                return v
        if key not in board:
            if op != ":=":
                raise ScriptFailure(f"The blackboard entry [{key}] doesn't exist, yet. If you want to create a "
                                    "new one, use the operator [:=] instead of [=]")
            board.declare(key, None)
        v = value(board)
        if v is EMPTY:
            raise ScriptFailure(f"The right operand of the operator [{op}] is not initialized")
        board[key] = new = _assigned(op, board[key], v, key, enums, board.type_of(key))
        return new

    return run


def _unset(op: str):
    raise ScriptFailure(f"The right operand of the operator [{op}] is not initialized")


def _assigned(op: str, dst, v, key: str, enums, declared: str | None):
    """The entry's new value (``ExprAssignment::evaluate``); ``declared`` is a port's type for the entry."""
    if op in (":=", "="):
        if dst is EMPTY and declared is None:
            return v
        if type(v) is str and type(dst) is not str:
            if declared is not None:
                return _convert_text(v, declared, key)
            if not is_number(dst):
                raise ScriptFailure(f"Error assigning a value to entry [{key}]: the right operand is a string")
            return _string_number(v, enums)
        return _copy_into(v, dst, key)
    if dst is EMPTY:
        raise ScriptFailure(f"The left operand of the operator [{op}] is not initialized")
    if is_number(v):
        if not is_number(dst):
            raise ScriptFailure("This Assignment operator can't be used with a non-numeric type")
        return _copy_into(_ARITHMETIC[op[0]](float(dst), float(v)), dst, key)
    if op != "+=":
        raise ScriptFailure("Operator not supported for strings")
    return _copy_into(to_text(dst) + v, dst, key)


def _convert_text(text: str, declared: str, key: str):
    """A string into an entry a port typed: the port type's ``convertFromString``."""
    convert = converter(declared)
    if convert is None:
        return text
    try:
        return from_python(convert(text))
    except ValueError as exc:
        raise ScriptFailure(f"Error assigning a value to entry [{key}]: {exc}") from None


def _copy_into(v, dst, key: str):
    """``Any::copyInto``: an entry keeps its type; numbers convert to it, anything else must match."""
    if type(v) is type(dst) or dst is EMPTY:
        return v
    if is_number(v) and is_number(dst):
        return to_int(v) if type(dst) is int else float(v)
    raise ScriptFailure(f"Error assigning a value to entry [{key}]: a {type(v).__name__} cannot be converted "
                        f"to the entry's {type(dst).__name__}")


_COMPILERS = {"lit": _literal, "name": _name, "neg": _unary, "not": _unary, "compl": _unary, "bin": _binary,
              "cmp": _compare, "if": _if, "assign": _assign}
