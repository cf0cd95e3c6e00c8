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
:func:`test` return None for them, and the general evaluation runs alone.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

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


def test(node: tuple, enums: Mapping[str, int], board, slow: Callable[[], bool]) -> Callable[[], bool] | None:
    """``holds()``, the bool of the condition ``node`` (a comparison, ``!`` or ``&&``/``||``, whose value is a
    double that casts to bool as it is non-zero); None for any other statement or one without a fast path."""
    if not _is_test(node):
        return None
    try:
        writer = _Writer(enums)
        body = f"return {writer.test(node)}"
    except _Unsupported:
        return None
    return writer.function(body, board, slow)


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
        numbers = " and ".join(f"(type({v}) is int or type({v}) is float)" for v in self.reads.values()) or "True"
        body = "".join(f"                {line}\n" for line in body.splitlines())
        source = (f"def bind(data, types, writes, slow):\n"
                  f"    def run():\n"
                  f"        try:\n{reads}"
                  f"            if {numbers}:\n{body}"
                  f"        except (KeyError, ScriptFailure):\n"
                  f"            pass\n"
                  f"        return slow()\n"
                  f"    return run\n")
        scope = {"ScriptFailure": ScriptFailure, "_divide": _divide, "to_bool": to_bool, "to_int": to_int}
        exec(compile(source, "<script>", "exec"), scope)  # noqa: S102 - source written above from a parsed script
        return scope["bind"](board._data, board.types, board._writes, slow)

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
        """The node cast to bool (an int must be 0 or 1, or the statement takes the slow path)."""
        if _is_test(node):
            return self.test(node)
        source, kind = self.value(node)
        return f"({source} != 0.0)" if kind == "f" else f"to_bool({source})"

    # ------------------------------------------------------------------ conditions: a Python bool

    def test(self, node: tuple) -> str:
        if node[0] == "not":
            return f"({self.real(node[1])} == 0.0)"
        if node[0] == "bin":  # && and ||: both operands are cast, whatever the first gives
            return f"({self.truth(node[2])} {'&' if node[1] == '&&' else '|'} {self.truth(node[3])})"
        ops, operands = node[1], node[2]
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
        return f"({' and '.join(tests)})"

    # ------------------------------------------------------------------ assignment

    def assignment(self, node: tuple) -> str:
        """The body of ``key OP value`` for an entry of this board holding a number without a port's type
        (``ExprAssignment::evaluate`` then ``Any::copyInto``); anything else takes the slow path."""
        op, target, value = node[1], node[2], node[3]
        if target[0] != "name":
            raise _Unsupported
        key = target[1]
        new = self.value(value)[0] if op in (":=", "=") else self.arithmetic(op[0], ("source", "dst", "n"), value)
        return (f"dst = data[{key!r}]\n"
                f"if (type(dst) is int or type(dst) is float) and {key!r} not in types:\n"
                f"    v = {new}\n"
                f"    if type(v) is not type(dst):\n"
                f"        if type(dst) is float:\n"
                f"            v = float(v)\n"
                f"        elif v.is_integer():\n"
                f"            v = int(v)\n"
                f"        else:\n"
                f"            return slow()\n"
                f"    data[{key!r}] = v\n"
                f"    writes[{key!r}] = writes.get({key!r}, 0) + 1\n"
                f"    return v")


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
