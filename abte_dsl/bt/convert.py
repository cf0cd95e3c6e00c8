"""BT.CPP's ``convertFromString``: how a port's text becomes the value of its declared type.

BT.CPP converts every literal port of a typed built-in when it creates the tree, and refuses the tree when
one does not convert; the reader does the same, and the runtime converts with these functions too. The
rules are the C++ library's, not Python's: integers are read by ``std::from_chars`` (an optional ``-``, then
digits; no blank, no ``+``, and whatever follows the digits is ignored, so ``"1.5"`` is 1), doubles by
``std::stod`` (leading blanks, a sign, ``inf`` and ``nan`` allowed, trailing text ignored), booleans only as
``0 1 true false``, each word in lower, upper or title case.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable

_INTEGER = re.compile(r"-?[0-9]+")
_DOUBLE = re.compile(r"[ \t\n\v\f\r]*([+-]?(?:inf(?:inity)?|nan(?:\([0-9a-z_]*\))?|0x(?:[0-9a-f]+\.?[0-9a-f]*|\.[0-9a-f]+)"
                     r"(?:p[+-]?[0-9]+)?|(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:e[+-]?[0-9]+)?))", re.IGNORECASE)
_BOOLS = {"0": False, "1": True, **{w: True for w in ("true", "TRUE", "True")},
          **{w: False for w in ("false", "FALSE", "False")}}
STATUSES = ("IDLE", "RUNNING", "SUCCESS", "FAILURE", "SKIPPED")
_BOUNDS = {"int": (-2**31, 2**31 - 1), "unsigned int": (0, 2**32 - 1), "int64_t": (-2**63, 2**63 - 1),
           "long": (-2**63, 2**63 - 1), "unsigned": (0, 2**32 - 1), "uint64_t": (0, 2**64 - 1),
           "int32_t": (-2**31, 2**31 - 1), "uint32_t": (0, 2**32 - 1), "size_t": (0, 2**64 - 1)}


def to_integer(text: str, low: int = -2**63, high: int = 2**63 - 1) -> int:
    match = _INTEGER.match(text)
    if match is None:
        raise ValueError(f"can't convert string [{text}] to integer")
    value = int(match.group())
    if not low <= value <= high:
        raise ValueError(f"value out of bound when converting [{text}] to integer")
    return value


def to_double(text: str) -> float:
    match = _DOUBLE.match(text)
    if match is None:
        raise ValueError(f"can't convert string [{text}] to double")
    number = match.group(1).lower()
    value = float.fromhex(number) if "0x" in number else float(number.split("(")[0])
    if math.isinf(value) and "inf" not in number:
        raise ValueError(f"[{text}] is out of the range of a double")
    return value


def to_bool(text: str) -> bool:
    try:
        return _BOOLS[text]
    except KeyError:
        raise ValueError(f"[{text}] is not a bool") from None


def to_status(text: str) -> str:
    if text not in STATUSES:
        raise ValueError(f"cannot convert [{text}] to NodeStatus")
    return text


def split_queue(text: str) -> list[str]:
    """BT.CPP's ``splitString(text, ';')``: no item for an empty text or a trailing ';'."""
    return text.split(";")[:-1] if text.endswith(";") else (text.split(";") if text else [])


def converter(type_name: str | None) -> Callable[[str], object] | None:
    """The conversion of a port of ``type_name``; ``None`` for strings and untyped ports (kept as text).
    A ``SharedQueue<T>`` (a loop's queue) is ';'-separated items, each converted as ``T``."""
    if type_name and type_name.startswith("SharedQueue<"):
        item = converter(type_name[len("SharedQueue<"):-1]) or str
        return lambda text: [item(part) for part in split_queue(text)]
    if type_name in _BOUNDS:
        low, high = _BOUNDS[type_name]
        return lambda text: to_integer(text, low, high)
    return {"double": to_double, "float": to_double, "bool": to_bool, "NodeStatus": to_status}.get(type_name or "")
