"""The node palette: every node a tree may use, with its kind, ports and child counts.

The palette is the one source of truth. The XML checker, the runtime, the grammar checks and the renderer
all ask it. Built-ins are those BehaviorTree.CPP v4 registers itself; the project's own nodes are declared
in an editable ``<TreeNodesModel>`` file (``trees/nodes.xml``), the same element Groot2 imports as its
palette and BT.CPP files carry after their trees.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from copy import deepcopy
from dataclasses import dataclass, field

from lxml import etree

from ..errors import NOWHERE, AbteError, Position, TreeError, did_you_mean

KINDS = ("Action", "Condition", "Control", "Decorator", "SubTree")
DIRECTIONS = {"input_port": "input", "output_port": "output", "inout_port": "inout"}
FORBIDDEN_NAME_CHARS = set(" <>&\"'/\\:*?|.")


@dataclass(frozen=True)
class Port:
    name: str
    direction: str = "input"  # input | output | inout
    type: str | None = None
    default: str | None = None
    description: str = ""


@dataclass(frozen=True)
class NodeModel:
    id: str
    kind: str
    ports: tuple[Port, ...] = ()
    builtin: bool = False
    description: str = ""
    min_children: int | None = None  # None: the kind's rule
    max_children: int | None = None
    pos: Position = field(default=NOWHERE, compare=False, repr=False)
    # attributes of the model element this toolkit does not read (Groot2's editable="true"), kept to write
    extra: tuple[tuple[str, str], ...] = field(default=(), compare=False, repr=False)
    # the plugin that registered the node (abte_dsl.plugins): every TreeNodesModel written lists it
    plugin: str = field(default="", compare=False)
    # the model element as its file wrote it, when it holds what this toolkit does not read (Groot1's
    # <bidirectional_port>, a port without a name): written back as it was
    raw: str = field(default="", compare=False, repr=False)

    def port(self, name: str) -> Port | None:
        return next((p for p in self.ports if p.name == name), None)

    @property
    def children_range(self) -> tuple[int, int | None]:
        """(least, most) children; ``None`` is unbounded."""
        least, most = {"Control": (1, None), "Decorator": (1, 1)}.get(self.kind, (0, 0))
        return (least if self.min_children is None else self.min_children,
                most if self.max_children is None else self.max_children)

    @property
    def is_leaf(self) -> bool:
        return self.kind in ("Action", "Condition")


class Palette(Mapping[str, NodeModel]):
    """An ordered, immutable set of node models keyed by ID; ``a | b`` adds b's models to a's. ``trees`` are
    the trees a palette read from a Groot2 project brings (tree ID to its root): a file checked against it
    may call them as SubTrees."""

    def __init__(self, models: Iterable[NodeModel] = (), trees: Mapping | None = None):
        self._models: dict[str, NodeModel] = {}
        for model in models:
            if not (model.id in self._models and self._models[model.id].builtin):
                self._models[model.id] = model
        self.trees = dict(trees or {})

    def __getitem__(self, key: str) -> NodeModel:
        return self._models[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._models)

    def __len__(self) -> int:
        return len(self._models)

    def __or__(self, other: Iterable[NodeModel] | Palette) -> Palette:
        extra = other.values() if isinstance(other, Palette) else other
        trees = self.trees | other.trees if isinstance(other, Palette) else self.trees
        return Palette([*self._models.values(), *extra], trees)

    def __repr__(self) -> str:
        return f"Palette({len(self)} nodes)"

    def custom(self) -> list[NodeModel]:
        return [m for m in self._models.values() if not m.builtin]

    def require(self, node_id: str, pos: Position = NOWHERE) -> NodeModel:
        """The model of ``node_id``, or an error naming it with a suggestion (an :class:`AbteError`: trees and
        grammars both ask, and their readers give it their kind)."""
        model = self._models.get(node_id)
        if model is not None:
            return model
        if node_id in V3_NAMES:
            raise AbteError(f"<{node_id}> is a BT.CPP v3 name", pos, f"use <{V3_NAMES[node_id]}> in v4")
        raise AbteError(f"unknown node <{node_id}>", pos,
                        did_you_mean(node_id, self._models, lambda s: f"<{s}>")
                        or "declare it in a <TreeNodesModel>, pass --palette FILE, or load the plugin that defines it")


def _builtin(node_id: str, kind: str, *ports: Port, least: int | None = None,
             most: int | None = None) -> NodeModel:
    return NodeModel(node_id, kind, tuple(ports), builtin=True, min_children=least, max_children=most)


def _in(name: str, type_: str | None = None, default: str | None = None, description: str = "") -> Port:
    return Port(name, "input", type_, default, description)


def _builtins() -> list[NodeModel]:
    loop = lambda name, t: _builtin(name, "Decorator", _in("queue", f"SharedQueue<{t}>"),
                                    _in("if_empty", "NodeStatus", "SUCCESS"), Port("value", "output", t))
    switch = lambda n: _builtin(f"Switch{n}", "Control", _in("variable", "std::string"),
                                *(_in(f"case_{i}", "std::string") for i in range(1, n + 1)),
                                least=n + 1, most=n + 1)
    return [
        *(_builtin(name, "Control") for name in (
            "Sequence", "SequenceWithMemory", "ReactiveSequence", "AsyncSequence",
            "Fallback", "ReactiveFallback", "AsyncFallback")),
        _builtin("Parallel", "Control", _in("success_count", "int", "-1"), _in("failure_count", "int", "1")),
        _builtin("ParallelAll", "Control", _in("max_failures", "int", "1")),
        _builtin("IfThenElse", "Control", least=2, most=3),
        _builtin("WhileDoElse", "Control", least=2, most=3),
        *(switch(n) for n in range(2, 7)),
        *(_builtin(name, "Decorator") for name in (
            "Inverter", "ForceSuccess", "ForceFailure", "KeepRunningUntilFailure")),
        _builtin("Repeat", "Decorator", _in("num_cycles", "int")),
        _builtin("RetryUntilSuccessful", "Decorator", _in("num_attempts", "int")),
        _builtin("RunOnce", "Decorator", _in("then_skip", "bool", "true")),
        _builtin("Timeout", "Decorator", _in("msec", "unsigned int")),
        _builtin("Delay", "Decorator", _in("delay_msec", "unsigned int")),
        _builtin("Precondition", "Decorator", _in("if", "std::string"), _in("else", "NodeStatus", "FAILURE")),
        *(loop(f"Loop{t.title()}", c) for t, c in (
            ("int", "int"), ("double", "double"), ("string", "std::string"), ("bool", "bool"))),
        _builtin("SkipUnlessUpdated", "Decorator", _in("entry", "BT::Any")),
        _builtin("WaitValueUpdate", "Decorator", _in("entry", "BT::Any")),
        _builtin("AlwaysSuccess", "Action"),
        _builtin("AlwaysFailure", "Action"),
        _builtin("Script", "Action", _in("code", "std::string")),
        _builtin("ScriptCondition", "Condition", _in("code", "std::string")),
        _builtin("SetBlackboard", "Action", _in("value", "BT::AnyTypeAllowed"),
                 Port("output_key", "inout", "BT::AnyTypeAllowed")),
        _builtin("UnsetBlackboard", "Action", _in("key", "std::string")),
        _builtin("Sleep", "Action", _in("msec", "unsigned int")),
        _builtin("WasEntryUpdated", "Condition", _in("entry", "BT::Any")),
        _builtin("SubTree", "SubTree"),
    ]


BUILTINS = Palette(_builtins())

# BT.CPP v3 (and common pre-v4) names, with their v4 replacements.
V3_NAMES = {
    "SequenceStar": "SequenceWithMemory",
    "Selector": "Fallback",
    "FallbackStar": "Fallback",
    "ReactiveSelector": "ReactiveFallback",
    "RetryUntilSuccesful": "RetryUntilSuccessful",
    "SubTreePlus": "SubTree",
    "BlackboardCheckInt": "ScriptCondition",
    "BlackboardCheckDouble": "ScriptCondition",
    "BlackboardCheckString": "ScriptCondition",
    "BlackboardCheckBool": "ScriptCondition",
    "SetBlackboardNode": "SetBlackboard",
}


def check_name(name: str, what: str, pos: Position) -> None:
    """BT.CPP 4.10's naming rules for node, tree and port names (scenarios keep them too, for their names
    become blackboard keys: an :class:`AbteError`, which each reader gives its kind)."""
    bad = sorted(FORBIDDEN_NAME_CHARS & set(name))
    if not name:
        raise AbteError(f"empty {what}", pos)
    if bad:
        shown = " ".join("space" if c == " " else c for c in bad)
        raise AbteError(f"{what} '{name}' contains forbidden character(s) {shown}", pos,
                        "names may not contain spaces or any of < > & \" ' / \\ : * ? | .")
    if name == "Root":
        raise AbteError(f"{what} may not be 'Root'", pos, "'Root' is reserved by BT.CPP")


def models_from_element(elem: etree._Element, source, warnings: list[str] | None = None) -> list[NodeModel]:
    """The node models of a ``<TreeNodesModel>`` element; ``source`` gives positions. With ``warnings``,
    a model other than a SubTree's that this toolkit cannot read whole is kept as BT.CPP keeps it (it reads
    only SubTree models): what can be read is used, the rest is a warning, and the element is written back
    as it was. A model that is not even a node kind with an ID is left out, with a warning."""
    models = []
    for child in elem:
        if not isinstance(child.tag, str):
            continue
        if warnings is None:
            models.append(model_from_element(child, source))
            continue
        try:
            models.append(model_from_element(child, source, warnings))
        except AbteError as err:
            if child.tag == "SubTree":
                raise
            warnings.append(f"{err.pos}: warning: {err.message}; BT.CPP ignores this model, and so does abte")
    return models


def model_from_element(child: etree._Element, source, warnings: list[str] | None = None) -> NodeModel:
    """One model element of a ``<TreeNodesModel>`` (``<Action ID="…">`` and its ports); with ``warnings``,
    ports it cannot read are left out with a warning and the element is kept as written (``raw``)."""
    pos = source.pos(child)
    if child.tag not in KINDS:
        raise TreeError(f"<{child.tag}> is not a node kind", pos,
                        did_you_mean(child.tag, KINDS, lambda s: f"<{s}>") or "use one of " + ", ".join(KINDS))
    node_id = child.get("ID")
    if not node_id:
        raise TreeError(f"<{child.tag}> model has no ID", pos)
    check_name(node_id, "node ID", source.pos(child, "ID"))
    extra = tuple((k, v) for k, v in child.attrib.items() if k != "ID")
    ports, skipped = _ports(child, source, warnings is not None)
    for err in skipped:
        ignored = "ignores it" if child.tag == "SubTree" else "reads only SubTree models"
        warnings.append(f"{err.pos}: warning: {err.message} in the model of <{node_id}>; "
                        f"BT.CPP {ignored}, and fmt keeps the model as it is")
    raw = _unindented(child) if skipped else ""
    return NodeModel(node_id, child.tag, ports, description=_text(child), pos=pos, extra=extra, raw=raw)


def _unindented(elem) -> str:
    """The element as XML without the blank text between its elements (written again, it is indented anew)."""
    copy = deepcopy(elem)  # not a round trip through bytes: lxml writes a name beyond the BMP as &#...;
    copy.tail = None
    for e in copy.iter():
        e.text = e.text if e.text and e.text.strip() else None
        e.tail = e.tail if e.tail and e.tail.strip() else None
    return etree.tostring(copy, encoding="unicode")


def _ports(elem, source, lenient: bool = False) -> tuple[tuple[Port, ...], list[AbteError]]:
    """The ports of a model element; ``lenient``: those that cannot be read are left out and returned
    as errors instead of raised."""
    ports, skipped = [], []
    for p in elem:
        if not isinstance(p.tag, str) or p.tag in ("description", "MetadataFields"):
            continue
        try:
            ports.append(_port(p, source))
        except AbteError as err:
            if not lenient or (elem.tag == "SubTree" and err.btcpp):  # what BT.CPP refuses in a SubTree model
                raise
            skipped.append(err)
    return tuple(ports), skipped


def _port(p, source) -> Port:
    if p.tag not in DIRECTIONS:
        raise TreeError(f"<{p.tag}> is not a port", source.pos(p),
                        did_you_mean(p.tag, DIRECTIONS, lambda s: f"<{s}>") or "use input_port, output_port or inout_port")
    name = p.get("name")
    if not name:
        raise TreeError(f"<{p.tag}> has no name", source.pos(p), None,
                        "Missing attribute [name] in port (SubTree model)")
    check_name(name, "port name", source.pos(p, "name"))
    if name[0].isdigit():
        raise TreeError(f"port name '{name}' starts with a digit", source.pos(p, "name"))
    return Port(name, DIRECTIONS[p.tag], p.get("type"), p.get("default"), (p.text or "").strip())


def _text(elem) -> str:
    desc = elem.find("description")
    return ((desc.text if desc is not None else "") or "").strip()


def model_element(model: NodeModel) -> etree._Element:
    """``<Action ID="X">`` with its ports, as Groot2 writes it (or as its file wrote it: ``raw``)."""
    if model.raw:
        return etree.fromstring(model.raw)
    elem = etree.Element(model.kind, ID=model.id)
    for key, value in model.extra:
        elem.set(key, value)
    for port in model.ports:
        attrs = {"name": port.name}
        if port.type:
            attrs["type"] = port.type
        if port.default is not None:
            attrs["default"] = port.default
        p = etree.SubElement(elem, {v: k for k, v in DIRECTIONS.items()}[port.direction], attrs)
        if port.description:
            p.text = port.description
    if model.description:
        etree.SubElement(elem, "description").text = model.description
    return elem
