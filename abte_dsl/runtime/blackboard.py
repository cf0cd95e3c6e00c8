"""Blackboards, and the ports through which a built-in node reads its inputs: a literal converted at load,
or a ``{key}`` read from a board on every tick.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from ..bt.convert import converter
from ..bt.load_rules import missing_parameter
from ..bt.nodes import NodeModel
from ..bt.tree import Node
from ..errors import AbteError
from .status import TickError


class _Empty:
    __slots__ = ()

    def __repr__(self) -> str:
        return "EMPTY"


EMPTY = _Empty()  # an entry that exists without a value: BT.CPP creates one for every {key} port at load


class Blackboard:
    """A tree's key-value store. A SubTree's board is its own; it sees a parent's key through a port
    remapping (``key="{parent_key}"``) or, with ``_autoremap``, every non-private key (BT.CPP 4.8's
    ``Blackboard::getEntry``/``set``); ``@key`` always names the root board's key.

    An entry may exist without a value (:data:`EMPTY`, which reading as a mapping treats as missing only
    where BT.CPP does: ports and ``get``), may carry the type a port declared for it (``types``; an entry
    without one takes any type), and counts its writes (``sequence``) for EntryUpdated and its kin."""

    __slots__ = ("_data", "_parent", "_remap", "_auto", "types", "_writes")

    def __init__(self, parent: Blackboard | None = None, remap: Mapping[str, str] | None = None,
                 auto: bool = False, data: Mapping[str, object] | None = None):
        self._data = dict(data or {})
        self._parent = parent
        self._remap = dict(remap or {})
        self._auto = auto
        self.types: dict[str, str] = {}
        self._writes: dict[str, int] = {}

    def _route(self, key: str) -> tuple[Blackboard, str] | None:
        """The board and key that ``key`` stands for, when it is not stored here."""
        if self._parent is None:
            return None
        if key in self._remap:
            return self._parent, self._remap[key]
        if self._auto and not key.startswith("_"):
            return self._parent, key
        return None

    def owner(self, key: str) -> tuple[Blackboard, str]:
        """The board that stores ``key`` (or would store it, were it created now) and its key there."""
        if key.startswith("@"):
            return self.root().owner(key[1:])
        board = self
        while key not in board._data:
            route = board._route(key)
            if route is None:
                return board, key
            board, key = route
        return board, key

    def __getitem__(self, key: str):
        try:
            return self._data[key]  # a key stored here (an "@key" never is): the scripts' fast path
        except KeyError:
            board, key = self.owner(key)
            return board._data[key]

    def __setitem__(self, key: str, value) -> None:
        board = self
        if key not in self._data:
            board, key = self.owner(key)
        board._data[key] = value
        board._writes[key] = board._writes.get(key, 0) + 1

    def __contains__(self, key: str) -> bool:
        if key in self._data:
            return True
        board, key = self.owner(key)
        return key in board._data

    def get(self, key: str, default=None):
        try:
            value = self[key]
        except KeyError:
            return default
        return default if value is EMPTY else value

    def declare(self, key: str, type_name: str | None) -> None:
        """Create ``key`` without a value, typed as a port declares it, unless it exists (BT.CPP's
        ``createEntry`` for a remapped port at load)."""
        board, key = self.owner(key)
        if key not in board._data:
            board._data[key] = EMPTY
            if type_name is not None:
                board.types[key] = type_name

    def retype(self, key: str, type_name: str) -> None:
        board, key = self.owner(key)
        board.types[key] = type_name

    def type_of(self, key: str) -> str | None:
        board, key = self.owner(key)
        return board.types.get(key)

    def sequence(self, key: str) -> int:
        """How many times ``key`` was written (0: never, or it does not exist)."""
        board, key = self.owner(key)
        return board._writes.get(key, 0)

    def unset(self, key: str) -> None:
        board, key = self.owner(key)
        board._data.pop(key, None)
        board.types.pop(key, None)
        board._writes.pop(key, None)  # a new entry of that name counts its writes from 0

    def keys(self) -> list[str]:
        """The keys stored on this board itself."""
        return list(self._data)

    def root(self) -> Blackboard:
        return self if self._parent is None else self._parent.root()

    def __repr__(self) -> str:
        return f"Blackboard({self._data!r})"


# ------------------------------------------------------------------------------------------ ports

@dataclass(frozen=True)
class _Port:
    """A built-in node's input: a literal converted at load, or a ``{key}`` read from a board per tick;
    ``btcpp`` is what BT.CPP raises when the node cannot read it."""

    value: object = None
    key: str | None = None
    board: Blackboard | None = None
    convert: Callable[[object], object] = int
    where: Node | None = None
    btcpp: str | None = None

    def read(self):
        if self.key is None:
            return self.value
        try:
            value = self.board[self.key]
            if value is EMPTY:
                raise TickError(f"blackboard key '{self.key}' is not set", self.where.pos, btcpp=self.btcpp
                                or f"Blackboard::get() error. Entry [{self.key}] hasn't been initialized, yet")
            return self.convert(value)
        except KeyError:
            raise TickError(f"blackboard key '{self.key}' is not set", self.where.pos, btcpp=self.btcpp) from None
        except ValueError as exc:
            raise TickError(f"blackboard key '{self.key}': {exc}", self.where.pos, btcpp=self.btcpp) from None


@dataclass(frozen=True)
class _Missing(_Port):
    """A port a node reads only when it ticks, given no value: BT.CPP loads the tree and fails then."""

    name: str = ""

    def read(self):
        raise TickError(f"<{self.where.tag}> needs the port '{self.name}'", self.where.pos, f'add {self.name}="..."',
                        self.btcpp)


def _typed(convert, kind: str):
    """A port's conversion of a board value: text is converted; a double read as an integer must be whole
    (``Any::cast``); other values pass as they are."""
    if convert is None:
        return str
    whole = kind not in ("double", "float", "bool")

    def cast(value):
        if isinstance(value, str):
            return convert(value)
        if whole and isinstance(value, float) and not value.is_integer():
            raise ValueError(f"{value} is not a whole number")
        return int(value) if whole else value

    return cast


def _blackboard_key(text: str) -> str | None:
    """``{key}`` (spaces allowed around it, as BT.CPP strips them) gives ``key``; anything else None."""
    text = text.strip(" ")
    return text[1:-1] if len(text) >= 3 and text[0] == "{" and text[-1] == "}" else None


def _port(node: Node, model: NodeModel, name: str, board: Blackboard, like_btcpp: bool = False) -> _Port:
    """The port ``name`` of a built-in, converted as its declared type (BT.CPP's ``convertFromString``).
    One without a value is an error here, or ``like_btcpp`` when the node first reads it (as BT.CPP's
    nodes read these ports at their tick)."""
    declared = model.port(name)
    kind = declared.type if declared is not None else "std::string"
    convert = _typed(converter(kind) if kind != "NodeStatus" else None, kind)  # a status is checked when read
    raw = node.get(name)
    if raw is None:
        raw = declared.default if declared is not None else None
    btcpp = missing_parameter(node.tag, name)
    if raw is None and like_btcpp:
        return _Missing(where=node, btcpp=btcpp, name=name)
    if raw is None:
        raise AbteError(f"<{node.tag}> needs the port '{name}'", node.pos, f'add {name}="..."')
    key = _blackboard_key(raw)
    if key is not None:
        return _Port(key=key, board=board, convert=convert, where=node, btcpp=btcpp)
    try:
        return _Port(value=convert(raw), where=node)
    except ValueError:
        raise AbteError(f"<{node.tag}> {name}=\"{raw}\" is not a valid {kind}",
                        node.pos) from None
