"""Nodes with ports, written in Python, on ``behaviortreepy``'s API: what BT.CPP's tutorials need of C++.

``behaviortreepy`` registers Python callbacks without ports, and BT.CPP refuses a port it was not told of,
so a tutorial's ``<SaySomething message="hello"/>`` cannot load as it is. :class:`Ported` keeps each
node's ports on the Python side: :func:`prepare` gives BT.CPP a copy of the XML whose ported nodes carry
no ports and a ``name`` that says which node they are, and each callback finds its node's ports by that
name. A port reads as BT.CPP's ``getInput`` reads it: a literal converted by the port's type (BT.CPP's
``convertFromString``), or a ``{key}`` (``{=}``: the port's own name) from the node's blackboard, and its
default when the XML leaves it out; an output is written to the blackboard. The blackboard holds
strings, numbers and bools only: a value of another type is written as its text and kept here beside
it, so that reading it back gives the object, as BT.CPP's typed blackboard does.

Nothing here knows which API it runs on: it uses ``bt.BehaviorTreeFactory``, ``node.name()`` and
``node.config().blackboard`` alone, so the same code runs on ``behaviortreepy`` and on
``abte_dsl.behaviortree``.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from typing import Any, Callable

from lxml import etree


@dataclass(frozen=True)
class Port:
    direction: str = "input"  # input | output | inout
    default: Any = None  # a string as BT.CPP's default text, or an object of the port's type
    convert: Callable[[str], Any] = str


def InputPort(default=None, convert=str) -> Port:
    return Port("input", default, convert)


def OutputPort(convert=str) -> Port:
    return Port("output", None, convert)


def BidirectionalPort(convert=str) -> Port:
    return Port("inout", None, convert)


class Ported:
    """A node: ``ports`` (name to :class:`Port`), ``tick`` for a sync action, or ``on_start``,
    ``on_running``, ``on_halted`` (``stateful``). Made once per node of the tree, when first ticked."""

    ports: dict[str, Port] = {}
    stateful = False

    def __init__(self, name: str, attrs: dict[str, str], registry: Registry):
        self._name, self.attrs, self.registry, self.node = name, attrs, registry, None

    def name(self) -> str:
        return self._name

    def _key(self, name: str) -> str | None:
        raw = self.attrs.get(name)
        if raw is None:
            raw = self.ports[name].default
        if isinstance(raw, str) and len(raw) >= 3 and raw[0] == "{" and raw[-1] == "}":
            return name if raw == "{=}" else raw[1:-1]
        return None

    def get_input(self, name: str):
        """``getInput``: the value, or None when there is none (BT.CPP's unexpected)."""
        key, port = self._key(name), self.ports[name]
        if key is None:
            raw = self.attrs.get(name, port.default)
            return raw if raw is None or not isinstance(raw, str) else port.convert(raw)
        board = self.node.config().blackboard
        try:
            text = board.get_string(key)
        except RuntimeError:  # no such entry, or one without a value
            return None
        kept = self.registry.objects.get(key)
        return kept[1] if kept is not None and kept[0] == text else port.convert(text)

    def set_output(self, name: str, value) -> None:
        key = self._key(name)
        board = self.node.config().blackboard
        if isinstance(value, str):
            board.set_string(key, value)
        else:
            text = str(value)
            board.set_string(key, text)
            self.registry.objects[key] = (text, value)

    def locked(self, name: str):
        """``getLockedPortContent``: the object kept at the port's key (None if empty), and how to set it."""
        key = self._key(name)
        kept = self.registry.objects.get(key)

        def assign(value) -> None:
            self.set_output(name, value)

        return (kept[1] if kept is not None else None), assign


class Registry:
    """Which Python node each BT.CPP node is, by the name :func:`prepare` gave it."""

    def __init__(self, bt):
        self.bt = bt
        self.types: dict[str, type[Ported]] = {}
        self.nodes: dict[str, tuple[str, dict[str, str]]] = {}  # key: (its own name, its ports)
        self.made: dict[str, Ported] = {}
        self.objects: dict[str, tuple[str, Any]] = {}  # blackboard key: (the text written, the object)
        self.keys = itertools.count(1)

    def register(self, factory, tag: str, cls: type[Ported], *args) -> None:
        self.types[tag] = cls
        if cls.stateful:
            factory.register_simple_stateful_action(tag, self._call(tag, "on_start", args),
                                                    self._call(tag, "on_running", args),
                                                    self._call(tag, "on_halted", args))
        else:
            factory.register_simple_action(tag, self._call(tag, "tick", args))

    def _call(self, tag: str, method: str, args: tuple):
        bt = self.bt

        def callback(node):
            key = node.name()
            if key not in self.made:
                name, attrs = self.nodes[key]
                self.made[key] = self.types[tag](name, attrs, self, *args)
            made = self.made[key]
            made.node = node
            result = getattr(made, method)()
            return None if method == "on_halted" else getattr(bt.NodeStatus, result)

        return callback

    def of_type(self, cls: type[Ported]) -> list[Ported]:
        """Every node of ``cls`` in the tree (``applyVisitor``), made now if not yet ticked."""
        for key, (name, attrs) in self.nodes.items():
            tag = key.split("#")[0]
            if self.types[tag] is cls and key not in self.made:
                self.made[key] = cls(name, attrs, self)
        return [node for node in self.made.values() if type(node) is cls]

    def prepare(self, text: str) -> str:
        """The XML BT.CPP gets: each ported node without its ports, named by its key (``Tag#3``)."""
        root = _parse(text)
        for elem in root.iter():
            if not isinstance(elem.tag, str) or elem.tag not in self.types:
                continue
            key = f"{elem.tag}#{next(self.keys)}"
            ports = {k: v for k, v in elem.attrib.items() if k in self.types[elem.tag].ports}
            self.nodes[key] = (elem.get("name", elem.tag), ports)
            for k in ports:
                del elem.attrib[k]
            elem.set("name", key)
        return etree.tostring(root, encoding="unicode")

    def declare(self, tree, text: str, main: str | None = None) -> None:
        """BT.CPP creates, when it loads a tree, an entry for each ``{key}`` port (as a string here: the
        blackboard API cannot make one without a value): those of the main tree, and those of its SubTrees
        that reach the main tree's blackboard (remapped, or autoremapped)."""
        board = tree.root_blackboard()
        root = _parse(text)
        trees = {t.get("ID"): t for t in root.iter("BehaviorTree")}
        main = main or root.get("main_tree_to_execute") or next(iter(trees))

        def walk(tree_id: str, remap: dict[str, str], auto: bool) -> None:
            for elem in trees[tree_id].iter():
                if not isinstance(elem.tag, str):
                    continue
                if elem.tag == "SubTree":
                    inner = {k: _outer(v[1:-1], remap, auto) for k, v in elem.attrib.items() if v[:1] == "{"}
                    walk(elem.get("ID"), {k: v for k, v in inner.items() if v},
                         auto and elem.get("_autoremap") == "true")
                for name in (self.types[elem.tag].ports if elem.tag in self.types else ()):
                    raw = elem.get(name, "")
                    key = _outer(raw[1:-1], remap, auto) if raw[:1] == "{" and raw != "{=}" else None
                    if key and key not in board.get_keys():
                        board.set_string(key, "")

        walk(main, {}, True)


def _outer(key: str, remap: dict[str, str], auto: bool) -> str | None:
    """The main tree's key a tree's ``key`` stands for, or None when it is the tree's own."""
    return remap.get(key) or (key if auto else None)


def _parse(text: str):
    """The tutorials' XML, read as tinyxml2 reads it (a bare ``&`` is itself)."""
    return etree.fromstring(re.sub(r"&(?!(?:amp|lt|gt|quot|apos|#\d+);)", "&amp;", text.strip()).encode())
