"""Blackboards, and the ports through which a built-in node reads its inputs: a literal converted at load,
or a ``{key}`` read from a board on every tick.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from ..bt.convert import converter
from ..bt.nodes import NodeModel
from ..bt.tree import Node
from ..errors import AbteError
from .status import TickError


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


def _typed(convert):
    """A port's conversion of a board value: text is converted, other values pass as they are."""
    if convert is None:
        return str
    return lambda value: convert(value) if isinstance(value, str) else value


def _blackboard_key(text: str) -> str | None:
    """``{key}`` (spaces allowed around it, as BT.CPP strips them) gives ``key``; anything else None."""
    text = text.strip(" ")
    return text[1:-1] if len(text) >= 3 and text[0] == "{" and text[-1] == "}" else None


def _port(node: Node, model: NodeModel, name: str, board: Blackboard) -> _Port:
    """The port ``name`` of a built-in, converted as its declared type (BT.CPP's ``convertFromString``)."""
    declared = model.port(name)
    kind = declared.type if declared is not None else "std::string"
    convert = _typed(converter(kind))
    raw = node.get(name)
    if raw is None:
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
