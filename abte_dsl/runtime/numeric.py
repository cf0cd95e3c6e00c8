"""Scripts on numbers, written once as Python: the fast path of :mod:`.script`.

Most scripts in trees are arithmetic and comparisons on numeric entries (``k == 3``, ``n += 1``,
``k = k == 4 ? 0 : k + 1``), run on every tick. Such a statement is written at load as the source of one
Python function bound to its board, which reads its entries straight from the board's dict, checks that
each is an int or a double, and computes by BT.CPP's rules for numbers exactly as :mod:`.script` states
them: arithmetic and comparisons in doubles, ``==`` within a float epsilon, both operands of ``&&`` and
``||`` cast to bool, an entry keeping its type when assigned. Whatever leaves those rules (an entry that is
missing, not a number, stored on another board or typed by a port; an int that is not 0 or 1 cast to bool,
a double that is not whole cast to an int) hands the statement to ``slow``, its general evaluation, which
computes the same value or raises BT.CPP's error. A fast statement changes nothing before its last step,
the write, so handing over at any point is exact.

Strings, ``..``, ``~`` and assignments inside an expression have no fast path: :func:`statement` and
:func:`condition` return None for them, and the general evaluation runs alone.
"""

from __future__ import annotations

import builtins
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import lru_cache

from .script import EPSILON, ScriptFailure, _divide, to_bool, to_int


class _Unsupported(Exception):
    """A script outside the fast path's subset."""


# Statements whose value is always 1.0 or 0.0 (or an error): as a condition, the bool itself.
_TESTS = ("cmp", "not")
_LOGIC = ("&&", "||")


def statement(node: tuple, enums: Mapping[str, int], board, slow: Callable[[], object]) -> Callable[[], object] | None:
    """``run()``, the value of the statement ``node`` on ``board``; None when it has no fast path."""
    try:
        writer = _Writer(enums)
        body = writer.assignment(node) if node[0] == "assign" else f"return {writer.value(node)[0]}"
    except _Unsupported:
        return None
    return writer.function(body, board, slow)


def test(fast: Condition, board, slow: Callable[[], bool]) -> Callable[[], bool]:
    """``holds()``, the bool of the condition on ``board``, by ``slow`` where it leaves the fast path."""
    source = (f"def bind(data, slow):\n"
              f"    def holds():\n{fast.held('        ')}"
              f"        return slow() if held is None else held\n"
              f"    return holds\n")
    return define(source)(board._data, slow)


@dataclass(frozen=True)
class Condition:
    """The fast path of a condition (a comparison, ``!`` or ``&&``/``||``: a double that casts to bool as it
    is non-zero) as source: ``test`` is its bool once each local of ``reads`` holds its entry's number."""

    reads: tuple[tuple[str, str], ...]  # (entry, local)
    test: str
    exact: str | None = None  # an entry against an int literal: the test when the entry is an int

    def held(self, indent: str) -> str:
        """Statements setting ``held`` to the condition's bool, or to None when it leaves the fast path;
        they read the board's dict as ``data``."""
        if self.exact is None:
            tests = [f"    if {_numbers(v for _, v in self.reads)}:", f"        held = {self.test}"]
        else:
            (_, v), = self.reads
            tests = [f"    if type({v}) is int:", f"        held = {self.exact}",
                     f"    elif type({v}) is float:", f"        held = {self.test}"]
        lines = ["held = None", "try:", *(f"    {v} = data[{k!r}]" for k, v in self.reads), *tests,
                 "except (KeyError, ScriptFailure):", "    pass"]
        return "".join(f"{indent}{line}\n" for line in lines)


def condition(node: tuple, enums: Mapping[str, int]) -> Condition | None:
    """The fast path of the statement ``node`` as a condition; None for another statement or one outside
    the fast path's subset."""
    if not _is_test(node):
        return None
    try:
        writer = _Writer(enums)
        test = writer.test(node)
    except _Unsupported:
        return None
    exact = writer.exact_comparison(node[1], node[2]) if node[0] == "cmp" else None
    return Condition(tuple(writer.reads.items()), test, exact and exact[0])


def define(source: str) -> Callable:
    """The function ``bind`` that ``source`` (written here or by a caller from a :class:`Condition`) defines.

    Every function written here has the same globals, :data:`_NAMES`, which are never changed: the same
    source gives the same code object (:func:`_compiled`), and the interpreter's caches of a code object's
    global and builtin names stay valid only while it always meets the same globals."""
    scope: dict = {}
    exec(_compiled(source), _NAMES, scope)  # noqa: S102 - source written from a parsed script, never from input text
    return scope["bind"]


_NAMES = {"ScriptFailure": ScriptFailure, "_divide": _divide, "to_bool": to_bool, "to_int": to_int,
          "__builtins__": builtins}


@lru_cache(maxsize=4096)
def _compiled(source: str):
    return compile(source, "<script>", "exec")


def _numbers(names) -> str:
    """The guard of the fast path: every local read holds an int or a double (not a bool, not EMPTY)."""
    return " and ".join(f"(type({v}) is int or type({v}) is float)" for v in names) or "True"


def _is_test(node: tuple) -> bool:
    return node[0] in _TESTS or (node[0] == "bin" and node[1] in _LOGIC)


class _Writer:
    """The Python source of one statement: ``reads`` are the entries it reads, each into a local."""

    def __init__(self, enums: Mapping[str, int]):
        self.enums = enums
        self.reads: dict[str, str] = {}
        self.temps = 0

    def function(self, body: str, board, slow):
        """The statement's function: the entries read and checked to be numbers, then ``body``."""
        reads = "".join(f"            {var} = data[{key!r}]\n" for key, var in self.reads.items())
        body = "".join(f"                {line}\n" for line in body.splitlines())
        source = (f"def bind(data, types, writes, slow):\n"
                  f"    def run():\n"
                  f"        try:\n{reads}"
                  f"            if {_numbers(self.reads.values())}:\n{body}"
                  f"        except (KeyError, ScriptFailure):\n"
                  f"            pass\n"
                  f"        return slow()\n"
                  f"    return run\n")
        return define(source)(board._data, board.types, board._writes, slow)

    # ------------------------------------------------------------------ expressions: (source, type)
    # The type is "i" (int), "f" (double) or "n" (either: an entry's value).

    def value(self, node: tuple) -> tuple[str, str]:
        kind = node[0]
        if kind == "lit":
            if type(node[1]) not in (int, float):
                raise _Unsupported
            return repr(node[1]), "i" if type(node[1]) is int else "f"
        if kind == "name":
            return self.name(node[1])
        if kind == "source":  # a local of the function itself
            return node[1], node[2]
        if kind == "neg":
            return f"(-{self.real(node[1])})", "f"
        if _is_test(node):
            return f"(1.0 if {self.test(node)} else 0.0)", "f"
        if kind == "bin":
            return self.arithmetic(node[1], node[2], node[3]), "f"
        if kind == "if":
            (then, t1), (other, t2) = self.value(node[2]), self.value(node[3])
            cond = self.test(node[1]) if _is_test(node[1]) else f"{self.real(node[1])} != 0.0"
            return f"({then} if {cond} else {other})", t1 if t1 == t2 else "n"
        raise _Unsupported  # "compl", or an assignment inside an expression

    def name(self, key: str) -> tuple[str, str]:
        if key in self.enums:
            return repr(float(self.enums[key])), "f"
        if key not in self.reads:
            self.reads[key] = f"v{len(self.reads)}"
        return self.reads[key], "n"

    def arithmetic(self, op: str, a: tuple, b: tuple) -> str:
        if op in ("+", "-", "*"):
            return f"({self.mixed(a, b, op)})"
        if op == "/":
            return f"_divide({self.real(a)}, {self.real(b)})"
        if op in ("&", "|", "^"):
            return f"float({self.integer(a)} {op} {self.integer(b)})"
        raise _Unsupported  # ".." of two numbers is empty, and nothing on numbers uses it

    def real(self, node: tuple) -> str:
        """The node as a double."""
        if node[0] == "lit" and type(node[1]) is int:
            return repr(float(node[1]))
        return _double(*self.value(node))

    def mixed(self, a: tuple, b: tuple, op: str) -> str:
        """``a op b`` in doubles for ``+ - *``: Python converts an int meeting a double as ``float()``
        does, so only when neither side is a double must one be converted."""
        (x, tx), (y, ty) = self.real_or_int(a), self.real_or_int(b)
        if tx != "f" and ty != "f":
            x = f"float({x})"
        return f"{x} {op} {y}"

    def real_or_int(self, node: tuple) -> tuple[str, str]:
        if node[0] == "lit" and type(node[1]) is int:
            return repr(float(node[1])), "f"
        return self.value(node)

    def integer(self, node: tuple) -> str:
        """The node as an int (``to_int``: a double must be whole, or the statement takes the slow path)."""
        source, kind = self.value(node)
        return source if kind == "i" else f"to_int({source})"

    def truth(self, node: tuple) -> str:
        """The node cast to bool (a number must not be negative, an int must be 0 or 1, or the statement takes
        the slow path)."""
        if _is_test(node):
            return self.test(node)
        return f"to_bool({self.value(node)[0]})"

    # ------------------------------------------------------------------ conditions: a Python bool

    def test(self, node: tuple) -> str:
        if node[0] == "not":
            return f"({self.real(node[1])} == 0.0)"
        if node[0] == "bin":  # && and ||: both operands are cast, whatever the first gives
            return f"({self.truth(node[2])} {'&' if node[1] == '&&' else '|'} {self.truth(node[3])})"
        ops, operands = node[1], node[2]
        exact = self.exact_comparison(ops, operands)
        left, tests = self.real_or_int(operands[0]), []
        for i, (op, operand) in enumerate(zip(ops, operands[1:])):
            right = self.real_or_int(operand)
            if i < len(ops) - 1:  # a chain: the middle operand is computed once
                self.temps += 1
                tests.append(_compare(op, left, (f"(t{self.temps} := {_double(*right)})", "f")))
                right = (f"t{self.temps}", "f")
            else:
                tests.append(_compare(op, left, right))
            left = right
        doubles = f"({' and '.join(tests)})"
        return doubles if exact is None else f"({exact[0]} if {exact[1]} else {doubles})"

    def exact_comparison(self, ops: tuple, operands: tuple) -> tuple[str, str] | None:
        """An entry compared with one int literal of at most SMALL: on an int entry Python's comparison
        gives the doubles' (both exact, or too far apart for the epsilon to matter), without converting.
        The comparison and its guard, or None."""
        kinds = [x[0] for x in operands]
        if len(ops) != 1 or sorted(kinds) != ["lit", "name"]:
            return None
        (_, key), (_, number) = sorted(operands, key=lambda x: x[0] != "name")
        if type(number) is not int or abs(number) > SMALL or key in self.enums:
            return None
        v = self.name(key)[0]
        a, b = (v, repr(number)) if kinds[0] == "name" else (repr(number), v)
        return f"{a} {ops[0]} {b}", f"type({v}) is int"

    # ------------------------------------------------------------------ assignment

    def assignment(self, node: tuple) -> str:
        """The body of ``key OP value`` for an entry of this board holding a number without a port's type
        (``ExprAssignment::evaluate`` then ``Any::copyInto``); anything else takes the slow path."""
        op, target, value = node[1], node[2], node[3]
        if target[0] != "name":
            raise _Unsupported
        key = target[1]
        dst = ("source", "dst", "n")
        new = self.value(value)[0] if op in (":=", "=") else self.arithmetic(op[0], dst, value)
        doubles = [f"v = {new}",
                   "if type(v) is not type(dst):",
                   "    if type(dst) is float:",
                   "        v = float(v)",
                   "    elif v.is_integer():",
                   "        v = int(v)",
                   "    else:",
                   "        return slow()"]
        exact = self.exact_assignment(op, dst, value)
        if exact is not None:
            doubles = [exact, "else:", *(f"    {line}" for line in doubles)]
        return "\n".join([f"dst = data[{key!r}]",
                          f"if (type(dst) is int or type(dst) is float) and {key!r} not in types:",
                          *(f"    {line}" for line in "\n".join(doubles).splitlines()),
                          f"    writes[{key!r}] += 1  # first: an entry never written yet takes the slow path",
                          f"    data[{key!r}] = v",
                          "    return v"])

    # ------------------------------------------------------------------ exact ints
    # Into an int entry, a value of + and - over ints is the int the doubles would round to, and Python's
    # ints give it without a double: while every int is at most SMALL and there are at most TERMS of them,
    # every double on the way is exact. The guard checks the ints; otherwise the doubles' path runs.

    def exact_assignment(self, op: str, dst: tuple, value: tuple) -> str | None:
        """``if <an int entry, small ints>: v = <the exact int>``; None when the value is not + and - of ints."""
        try:
            if _terms(value) + 1 > TERMS:
                raise _Unsupported
            new = self.exact(value) if op in (":=", "=") else self.exact(("bin", op[0], dst, value))
        except _Unsupported:
            return None
        small = " and ".join(f"type({v}) is int and {-SMALL} <= {v} <= {SMALL}" for v in ("dst", *self.reads.values()))
        return f"if {small}:\n    v = {new}"

    def exact(self, node: tuple) -> str:
        kind = node[0]
        if kind == "lit" or (kind == "name" and node[1] in self.enums):
            number = node[1] if kind == "lit" else self.enums[node[1]]
            if type(number) is not int or abs(number) > SMALL:
                raise _Unsupported
            return repr(number)
        if kind in ("name", "source"):
            return self.value(node)[0]
        if kind == "neg":
            return f"(-{self.exact(node[1])})"
        if kind == "bin" and node[1] in ("+", "-"):
            return f"({self.exact(node[2])} {node[1]} {self.exact(node[3])})"
        if kind == "if":
            cond = self.exact_test(node[1]) if _is_test(node[1]) else f"{self.exact(node[1])} != 0"
            return f"({self.exact(node[2])} if {cond} else {self.exact(node[3])})"
        raise _Unsupported

    def exact_test(self, node: tuple) -> str:
        """A comparison of exact ints: as the doubles compare (within epsilon, for ints, is equal)."""
        if node[0] == "not":
            return f"({self.exact(node[1])} == 0)"
        if node[0] != "cmp":
            raise _Unsupported  # && and ||: an int casts to bool only as 0 or 1
        operands = [self.exact(x) for x in node[2]]
        return "(" + " ".join(f"{a} {op}" for a, op in zip(operands, node[1])) + f" {operands[-1]})"


SMALL = 2**48
TERMS = 16  # TERMS * SMALL < 2**53


def _terms(node: tuple) -> int:
    """How many numbers an expression combines, at most (its literals and entries)."""
    kind = node[0]
    if kind in ("lit", "name", "source"):
        return 1
    if kind == "cmp":
        return sum(_terms(x) for x in node[2])
    return sum(_terms(x) for x in node[1:] if type(x) is tuple)


def _compare(op: str, a: tuple[str, str], b: tuple[str, str]) -> str:
    """Two numbers compared as BT.CPP's doubles are: ``==`` and ``!=`` within a float epsilon (a difference,
    so one double side converts the other), the order of the two as doubles (Python would compare an int
    and a double exactly)."""
    (x, tx), (y, ty) = a, b
    if op in ("==", "!="):
        if tx != "f" and ty != "f":
            x = f"float({x})"
        return f"abs({x} - {y}) {'<=' if op == '==' else '>'} {EPSILON!r}"
    return f"{_double(x, tx)} {op} {_double(y, ty)}"


def _double(source: str, kind: str) -> str:
    return source if kind == "f" else f"float({source})"
