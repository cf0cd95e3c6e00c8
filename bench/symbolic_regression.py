"""Symbolic regression's fitness as PonyGE2 computes it: the RMSE of a phenotype over a dataset.

A phenotype is an expression in PonyGE2's dialect, e.g. ``pdiv(x[:, 0],np.sin(x[:, 0]))*x[:, 0]``. PonyGE2
runs it with ``eval``; here it is parsed with :mod:`ast` and built, node by node, from what the regression
grammars write (numbers, ``+ - *``, unary minus, a column ``x[:, k]``, the functions of ``FUNCTIONS``);
any other node is refused, so no text is ever executed. The numbers are PonyGE2's: the same numpy calls in
the same order, its protected operators copied from its ``utilities/fitness/math_functions.py``, and its
floating-point rule (``np.seterr(all="raise")``): a phenotype whose arithmetic overflows, underflows or is
invalid scores inf here, NaN (its worst) in PonyGE2.
"""

from __future__ import annotations

import ast
import math
import operator
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np


def pdiv(x, y):
    """Koza's protected division, x / y but 1 where y is 0 (PonyGE2's ``pdiv``)."""
    try:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(y == 0, np.ones_like(x), x / y)
    except ZeroDivisionError:
        return 1.0


def rlog(x):
    """Koza's protected log, log |x| but 1 where x is 0 (PonyGE2's ``rlog``)."""
    with np.errstate(divide="ignore"):
        return np.where(x == 0, np.ones_like(x), np.log(np.abs(x)))


def plog(x):
    """log(1 + |x|) (PonyGE2's ``plog``)."""
    return np.log(1.0 + np.abs(x))


def psqrt(x):
    """sqrt |x| (PonyGE2's ``psqrt``)."""
    return np.sqrt(np.abs(x))


FUNCTIONS = {"pdiv": pdiv, "rlog": rlog, "plog": plog, "psqrt": psqrt,
             "np.sin": np.sin, "np.cos": np.cos, "np.tanh": np.tanh, "np.exp": np.exp}
OPERATORS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul}
ERRORS = (FloatingPointError, ZeroDivisionError, OverflowError)  # PonyGE2's runtime errors: the worst score

Expression = Callable[[np.ndarray], "np.ndarray | float"]


class NotAnExpression(ValueError):
    """A phenotype with something the regression grammars do not write."""


def expression(phenotype: str) -> Expression:
    """The phenotype as a function of the inputs ``x`` (rows of samples, a column per variable)."""
    try:
        tree = ast.parse(phenotype, mode="eval")
    except SyntaxError as error:
        raise NotAnExpression(f"{phenotype!r}: {error.msg}") from None
    return _built(tree.body)


def _built(node: ast.expr) -> Expression:
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return lambda x, value=node.value: value
    if isinstance(node, ast.BinOp) and type(node.op) in OPERATORS:
        op, left, right = OPERATORS[type(node.op)], _built(node.left), _built(node.right)
        return lambda x: op(left(x), right(x))
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        operand = _built(node.operand)
        return lambda x: -operand(x)
    if isinstance(node, ast.Call) and not node.keywords and ast.unparse(node.func) in FUNCTIONS:
        function, arguments = FUNCTIONS[ast.unparse(node.func)], [_built(a) for a in node.args]
        return lambda x: function(*[a(x) for a in arguments])
    if (column := _column(node)) is not None:
        return lambda x: x[:, column]
    raise NotAnExpression(f"not an expression of the regression grammars: {ast.unparse(node)}")


def _column(node: ast.expr) -> int | None:
    """k of ``x[:, k]``, else None."""
    match node:
        case ast.Subscript(value=ast.Name(id="x"), slice=ast.Tuple(elts=[
                ast.Slice(lower=None, upper=None, step=None), ast.Constant(value=int(k))])):
            return k
    return None


@dataclass(frozen=True, eq=False)
class Regression:
    """The fitness (minimised): RMSE of the phenotype's outputs against ``y`` on the inputs ``x``."""

    x: np.ndarray
    y: np.ndarray

    def __call__(self, phenotype: str) -> float:
        try:
            with np.errstate(all="raise"):
                error = self.y - expression(phenotype)(self.x)
                return float(np.sqrt(np.mean(np.square(error))))
        except ERRORS:
            return math.inf


def read_dataset(path: str | Path) -> Regression:
    """A dataset as PonyGE2 reads one: a header line, then tab-separated rows, the response last."""
    rows = np.genfromtxt(path, skip_header=1, delimiter="\t")
    return Regression(rows[:, :-1], rows[:, -1])


def quartic(points: int = 20) -> str:
    """Koza's quartic x^4 + x^3 + x^2 + x on ``points`` evenly spaced points of [-1, 1], as a dataset file."""
    x = np.linspace(-1.0, 1.0, points)
    y = x ** 4 + x ** 3 + x ** 2 + x
    return "x0\tresponse\n" + "".join(f"{a!r}\t{b!r}\n" for a, b in zip(x.tolist(), y.tolist()))
