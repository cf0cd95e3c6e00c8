"""BT.CPP's FileLogger2 replay file (``.btlog``, which Groot2 opens), byte for byte, and the tree XML it
carries (BT.CPP's ``WriteTreeToXML``, which the Groot2 publisher sends too).

A ``.btlog`` (``bt_file_logger_v2.cpp``) is ``BTCPP4-FileLogger2``, the protocol byte 1, the tree XML's
length (4 bytes) and the XML, the time the logger started (8 bytes, microseconds since the epoch), then one
9-byte record per status change: microseconds since the start (6 bytes), the node's uid (2), its new
status (1), all little-endian. The XML is tinyxml2's print (:mod:`abte_dsl.bt.tinyxml`) of every tree
instance with each node's name, ``_uid`` and ``_fullpath``, its ports in the order of BT.CPP's maps
(:mod:`abte_dsl.bt.unordered`: those the file gives, then the defaults of those it does not) and its
condition scripts, then a ``<TreeNodesModel>`` of every node the factory knows: BT.CPP's built-ins
(``btcpp_models.xml``, as BT.CPP 4.8 prints them) and the registered ones, by ID.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from lxml import etree

from ..bt.load_rules import CONDITIONS
from ..bt.nodes import NodeModel
from ..bt.tinyxml import Printer, print_element
from ..bt.unordered import UnorderedMap
from ..errors import AbteError
from .observe import NodeInfo, Watch

MAGIC = b"BTCPP4-FileLogger2"
PROTOCOL = 1
# BT.CPP's order of the condition attributes (PreCond, then PostCond)
_SCRIPT_ORDER = ("_failureIf", "_successIf", "_skipIf", "_while", "_onHalted", "_onFailure", "_onSuccess", "_post")
assert set(_SCRIPT_ORDER) == set(CONDITIONS)


@cache
def builtin_models() -> dict[str, etree._Element]:
    """BT.CPP 4.8's models of its built-ins, by ID, as its ``TreeNodesModel`` prints them."""
    root = etree.parse(str(Path(__file__).with_name("btcpp_models.xml"))).getroot()
    return {elem.get("ID"): elem for elem in root if isinstance(elem.tag, str)}


@dataclass(frozen=True)
class _Manifest:
    """A registered node's ports, in the order of its ``PortsList``: (name, direction, default)."""

    ports: tuple[tuple[str, str, str], ...]

    def port(self, name: str):
        return next((p for p in self.ports if p[0] == name), None)


def _manifest(elem: etree._Element) -> _Manifest:
    return _Manifest(tuple((p.get("name"), p.tag.split("_")[0], p.get("default") or "")
                           for p in elem if p.tag.endswith("_port")))


def manifest_elements(models: Iterable[NodeModel]) -> dict[str, etree._Element]:
    """The model elements BT.CPP prints for a factory that registered ``models`` beside its built-ins: the
    built-ins as BT.CPP has them, each registered node with its ports in its ``PortsList``'s order."""
    found = dict(builtin_models())
    for model in models:
        if model.builtin or model.id in found or model.kind == "SubTree":
            continue
        elem = etree.Element(model.kind, ID=model.id)
        ports = {p.name: p for p in model.ports}
        for name in UnorderedMap.from_list(ports):
            port = ports[name]
            sub = etree.SubElement(elem, f"{port.direction}_port", name=name)
            if port.type:
                sub.set("type", port.type)
            if port.default:
                sub.set("default", port.default)
            if port.description:
                sub.text = port.description
        found[model.id] = elem
    return found


def tree_xml(watch: Watch, models: dict[str, etree._Element], canonical: bool = False) -> str:
    """``WriteTreeToXML(tree, true, true)`` of the watched tree, ``models`` being the factory's
    (:func:`manifest_elements`). ``canonical`` orders each node's attributes as our canonical XML writes
    them, as BT.CPP reads a tree from a file we wrote (by default, as the file read wrote them)."""
    manifests = {key: _manifest(elem) for key, elem in models.items()}
    printer = Printer()
    printer.open("root")
    printer.attribute("BTCPP_format", "4")
    for instance in watch.instances:
        printer.open("BehaviorTree")
        printer.attribute("ID", instance.tree_id)
        printer.attribute("_fullpath", instance.instance)
        _node(printer, watch.nodes, instance.root, manifests, canonical)
        printer.close()
    printer.open("TreeNodesModel")
    for key in sorted(models):
        print_element(printer, models[key])
    printer.close()
    printer.close()
    return printer.result()


def _node(printer: Printer, nodes: list[NodeInfo], uid: int, manifests: dict[str, _Manifest], canonical: bool) -> None:
    info = nodes[uid - 1]
    node = info.node
    written = [k for k, _ in node.attrs] if canonical or not node.order else list(node.order)
    printer.open(info.registration)
    if info.kind == "SubTree":
        printer.attribute("ID", node.get("ID"))
        printer.attribute("_fullpath", info.path)
        printer.attribute("_uid", str(uid))
        for key in UnorderedMap(k for k in written if _is_port(k)):
            printer.attribute(key, node.get(key))
        printer.close()  # its tree is printed as a BehaviorTree of its own
        return
    printer.attribute("name", info.name)
    printer.attribute("_uid", str(uid))
    inputs, outputs = _ports(node, written, manifests.get(node.tag, _Manifest(())))
    for key in inputs:
        printer.attribute(key, inputs[key])
    for key in outputs:
        if key not in inputs:
            printer.attribute(key, outputs[key])
    for key in _SCRIPT_ORDER:
        if node.get(key) is not None:
            printer.attribute(key, node.get(key))
    for child in info.children:
        _node(printer, nodes, child, manifests, canonical)
    printer.close()


class _Ordered(dict):
    """A ``dict`` iterated in the order of an :class:`UnorderedMap` of its keys."""

    def __init__(self):
        super().__init__()
        self.order = UnorderedMap()

    def put(self, key: str, value: str) -> None:
        if key not in self:
            self[key] = value
            self.order.insert(key)

    def __iter__(self) -> Iterator[str]:
        return iter(self.order)


def _ports(node, written: list[str], manifest: _Manifest) -> tuple[_Ordered, _Ordered]:
    """``config.input_ports`` and ``output_ports`` as ``createNodeFromXML`` fills them."""
    inputs, outputs = _Ordered(), _Ordered()
    for key in UnorderedMap(k for k in written if _is_port(k)):  # port_remap
        port = manifest.port(key)
        if port is None:
            continue
        if port[1] != "output":
            inputs.put(key, node.get(key))
        if port[1] != "input":
            outputs.put(key, node.get(key))
    for name, direction, default in manifest.ports:
        if default and direction != "output" and name not in inputs:
            inputs.put(name, default)
        if default and direction != "input" and name not in outputs and _is_pointer(default):
            outputs.put(name, default)
    return inputs, outputs


def _is_port(key: str) -> bool:
    """``IsAllowedPortName``: a letter first, and not ``name`` or ``ID``."""
    return key[:1].isalpha() and key not in ("name", "ID")


def _is_pointer(text: str) -> bool:
    return len(text) >= 3 and text[0] == "{" and text[-1] == "}"


# ---------------------------------------------------------------------------------------------- the file

@dataclass(frozen=True)
class Transition:
    """One status change: microseconds since the log started, the node's uid, its new status."""

    usec: int
    uid: int
    status: int

    def pack(self) -> bytes:
        return (self.usec & 0xFFFF_FFFF_FFFF).to_bytes(6, "little") + struct.pack("<HB", self.uid, self.status)


def header(xml: str, start_usec: int) -> bytes:
    """Everything a ``.btlog`` holds before its transitions."""
    data = xml.encode("utf-8")
    return MAGIC + bytes([PROTOCOL]) + struct.pack("<i", len(data)) + data + struct.pack("<q", start_usec)


@dataclass(frozen=True)
class Replay:
    """A ``.btlog`` read back: the tree XML, when the log started (microseconds since the epoch) and the
    transitions."""

    xml: str
    start_usec: int
    transitions: tuple[Transition, ...]


def read_btlog(data: bytes, path: str = "<btlog>") -> Replay:
    """Read a ``.btlog``'s bytes; an :class:`AbteError` when they are not one."""
    head = len(MAGIC) + 1
    if data[:len(MAGIC)] != MAGIC or len(data) < head + 4:
        raise AbteError(f"{path} is not a BT.CPP FileLogger2 file", hint="a .btlog starts with BTCPP4-FileLogger2")
    (size,) = struct.unpack_from("<i", data, head)
    body = head + 4 + size
    if size < 0 or len(data) < body + 8 or (len(data) - body - 8) % 9:
        raise AbteError(f"{path} is cut short", hint="its tree or a transition record is incomplete")
    (start,) = struct.unpack_from("<q", data, body)
    records = data[body + 8:]
    transitions = tuple(Transition(int.from_bytes(records[i:i + 6], "little"), *struct.unpack_from("<HB", records, i + 6))
                        for i in range(0, len(records), 9))
    return Replay(data[head + 4:body].decode("utf-8"), start, transitions)
