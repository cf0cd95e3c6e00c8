"""Groot2's monitor for our runtime: the protocol BT.CPP 4.8 speaks (version 2, ``groot2_protocol.h`` and
``groot2_publisher.cpp``), served for one running tree, on loopback unless told otherwise.

Groot2 asks over a ZeroMQ REQ socket on ``port`` and listens on ``port + 1`` (PUB) for breakpoints. A
request's first frame is 6 bytes, ``protocol, type, unique id`` (``<BBI``); a reply's first frame is the
same 6 bytes (protocol 2) and a 16-byte tree id, then the payload; a bad request gets two frames,
``error`` and why. The requests, as BT.CPP answers them:

====  ==================  ============================================================================
``T`` full tree         the tree as BT.CPP's ``WriteTreeToXML`` writes it: every node with ``name`` (or a
                        SubTree's ``ID`` and ``_fullpath``), its ``_uid`` and its ports (defaults filled
                        in), each subtree instance as a ``<BehaviorTree>`` of its own, then a
                        ``<TreeNodesModel>`` with every model of the palette, built-ins included
``S`` status            3 bytes a node, in subtree order: uid (u16), status (u8; ``10 + s`` when IDLE
                        again after ``s``)
``B`` blackboard        second frame ``name;name...`` (a subtree instance: the main tree's ID, or its
                        ``_fullpath``); MessagePack of ``{name: {key: value}}``, as nlohmann's
                        ``to_msgpack`` writes it (an empty board is nil, a value without a JSON form nil)
``I`` / ``R`` / ``U``   insert, remove, unlock a hook: JSON (``uid``, ``position``, ``mode`` 0 breakpoint /
                        1 replace, ``desired_status``, ``once``, ``enabled``)
``D`` hooks dump        the hooks as JSON
``A`` / ``X``           remove / disable every hook
``r`` / ``t``           start or stop recording; the recorded transitions (6-byte µs, uid, status)
====  ==================  ============================================================================

A hook acts before a node's tick while the node is IDLE or RUNNING: a *replace* hook gives the node its
``desired_status`` instead of ticking it; a *breakpoint* also tells Groot2 (``N`` on ``port + 1``) and holds
the tick until Groot2 unlocks it. Hooks are disabled after 5 s without a request from Groot2, as in
BT.CPP. Three things differ from BT.CPP's publisher, each on purpose: it binds ``127.0.0.1`` (BT.CPP binds
every interface), the main tree is published under its real ID (a tree run from a document keeps its
``ID``), and the tree id in every reply is derived from the tree's XML (BT.CPP's generator is never
seeded, so every BT.CPP publisher sends the same id for every tree). And where our runtime differs: a
hook acts outside a node's pre- and post-condition scripts, and a recording notes a node's return to
IDLE at the end of the root tick (or when Groot2 fetches the transitions), not the moment it happens.
"""

from __future__ import annotations

import hashlib
import json
import struct
import threading
import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field

from ..bt.nodes import Palette
from ..bt.tree import Node, Path
from ..bt.xml import CONDITIONS, Document
from ..errors import AbteError
from .blackboard import EMPTY, Blackboard
from .status import FAILURE, IDLE, SKIPPED, SUCCESS, Status

PROTOCOL = 2
HEADER = struct.Struct("<BBI")  # protocol, request type, unique id
IDLE_AFTER = 10  # a status byte of 10 + s: IDLE again after s
HEARTBEAT = 5.0  # seconds without a request after which hooks are disabled
POLL_MS = 10
MAX_TRANSITIONS = 1000
FLT_MAX = 3.4028234663852886e38
NAMES = {s.name: int(s) for s in Status}


# ------------------------------------------------------------------------------------------ the tree

@dataclass
class Instance:
    """One subtree instance as BT.CPP makes it: its name (the main tree's is ``""``), tree ID, the path of
    the SubTree node that made it (``None`` for the main tree) and its nodes' uids, in creation order."""

    name: str
    tree_id: str
    path: Path | None
    uids: list[int] = field(default_factory=list)

    @property
    def label(self) -> str:
        """How Groot2's blackboard request names it."""
        return self.name or self.tree_id


@dataclass
class Layout:
    """A tree numbered as BT.CPP numbers it: uids from 1 in creation order (depth first, a SubTree's tree
    right after the SubTree node), grouped by subtree instance."""

    nodes: list[tuple[int, Path, Node, str]] = field(default_factory=list)  # (uid, path, node, full path)
    instances: list[Instance] = field(default_factory=list)
    uids: dict[Path, int] = field(default_factory=dict)
    children: dict[int, list[int]] = field(default_factory=dict)  # a SubTree's tree is an instance, not a child


def layout(root: Node, trees: Mapping[str, Node], tree_id: str) -> Layout:
    """``root`` (the tree ``tree_id``) with the SubTrees it names in ``trees``, numbered."""
    out = Layout()
    out.instances.append(Instance("", tree_id, None))

    def visit(node: Node, path: Path, instance: Instance, prefix: str) -> int:
        """Number ``node`` and what it holds (BT.CPP's ``recursiveStep``); its uid."""
        uid = len(out.nodes) + 1
        type_id = node.get("ID") if node.tag == "SubTree" else node.tag
        name = node.get("name") or type_id
        out.nodes.append((uid, path, node, prefix + name + ("" if name != type_id else f"::{uid}")))
        out.uids[path] = uid
        instance.uids.append(uid)
        out.children[uid] = []
        if node.tag != "SubTree":
            out.children[uid] = [visit(child, path + (i,), instance, prefix) for i, child in enumerate(node.children)]
            return uid
        sub_id = node.get("ID")
        name = (f"{instance.name}/" if instance.name else "") + (node.get("name") or f"{sub_id}::{uid}")
        inner = Instance(name, sub_id, path)
        out.instances.append(inner)
        if sub_id in trees:
            visit(trees[sub_id], path + (0,), inner, name + "/")
        return uid

    visit(root, (), out.instances[0], "")
    return out


def tree_xml(tree: Layout, palette: Palette) -> str:
    """The full tree as BT.CPP's ``WriteTreeToXML(tree, true, true)`` writes it (tinyxml2's layout)."""
    lines = ['<root BTCPP_format="4">']
    by_uid = {uid: (path, node, full) for uid, path, node, full in tree.nodes}
    children = tree.children
    for instance in tree.instances:
        lines.append(f'    <BehaviorTree ID="{_esc(instance.tree_id)}" _fullpath="{_esc(instance.name)}">')
        _node_xml(instance.uids[0], by_uid, children, palette, 2, lines)
        lines.append("    </BehaviorTree>")
    lines.append("    <TreeNodesModel>")
    for model_id in sorted(palette):
        lines += _model_xml(palette[model_id])
    lines += ["    </TreeNodesModel>", "</root>"]
    return "\n".join(lines) + "\n"


def _node_xml(uid: int, by_uid, children, palette: Palette, level: int, lines: list[str]) -> None:
    path, node, full = by_uid[uid]
    pad = "    " * level
    if node.tag == "SubTree":
        attrs = [("ID", node.get("ID")), ("_fullpath", full), ("_uid", str(uid))]
    else:
        attrs = [("name", node.get("name", node.tag)), ("_uid", str(uid))]
    attrs += _ports(node, palette) + [(k, v) for k in CONDITIONS if (v := node.get(k)) is not None]
    text = " ".join(f'{k}="{_esc(v)}"' for k, v in attrs)
    kids = children[uid]
    if not kids:
        lines.append(f"{pad}<{node.tag} {text}/>")
        return
    lines.append(f"{pad}<{node.tag} {text}>")
    for kid in kids:
        _node_xml(kid, by_uid, children, palette, level + 1, lines)
    lines.append(f"{pad}</{node.tag}>")


def _ports(node: Node, palette: Palette) -> list[tuple[str, str]]:
    """The node's ports as BT.CPP keeps them: those written, then the declared defaults of the others."""
    given = node.ports
    model = palette.get(node.tag)
    defaults = [(p.name, p.default) for p in (model.ports if model else ())
                if p.default is not None and p.direction != "output" and p.name not in given]
    return [*given.items(), *defaults]


def _model_xml(model) -> list[str]:
    head = f'        <{model.kind} ID="{_esc(model.id)}"'
    if not model.ports:
        return [head + "/>"]
    lines = [head + ">"]
    for port in model.ports:
        attrs = f'name="{_esc(port.name)}"' + (f' type="{_esc(port.type)}"' if port.type else "") + \
                (f' default="{_esc(port.default)}"' if port.default is not None else "")
        tag = f"{port.direction}_port"
        lines.append(f"            <{tag} {attrs}>{_esc(port.description)}</{tag}>" if port.description
                     else f"            <{tag} {attrs}/>")
    return lines + [f"        </{model.kind}>"]


def _esc(text: str) -> str:
    """tinyxml2's escaping of attribute values and text."""
    return (text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")
            .replace("'", "&apos;"))


# ------------------------------------------------------------------------------------------ MessagePack

def msgpack(value) -> bytes:
    """``value`` as nlohmann's ``json::to_msgpack`` writes the JSON BT.CPP exports it to: integers in
    their smallest form, a float as a float32 when that holds it exactly, maps with sorted keys."""
    out = bytearray()
    _pack(value, out)
    return bytes(out)


def _pack(v, out: bytearray) -> None:
    if v is None:
        out.append(0xC0)
    elif isinstance(v, bool):
        out.append(0xC3 if v else 0xC2)
    elif isinstance(v, int):
        _pack_int(v, out)
    elif isinstance(v, float):  # nlohmann's write_compact_float
        if -FLT_MAX <= v <= FLT_MAX and struct.unpack("<f", struct.pack("<f", v))[0] == v:
            out += b"\xca" + struct.pack(">f", v)
        else:
            out += b"\xcb" + struct.pack(">d", v)
    elif isinstance(v, str):
        data = v.encode()
        _length(len(data), out, 0xA0, 31, (0xD9, 0xDA, 0xDB))
        out += data
    elif isinstance(v, (list, tuple)):
        _length(len(v), out, 0x90, 15, (None, 0xDC, 0xDD))
        for item in v:
            _pack(item, out)
    else:
        _length(len(v), out, 0x80, 15, (None, 0xDE, 0xDF))
        for key in sorted(v):
            _pack(key, out)
            _pack(v[key], out)


def _pack_int(v: int, out: bytearray) -> None:
    if v >= 0:
        for limit, code, fmt in ((0x7F, None, None), (0xFF, 0xCC, ">B"), (0xFFFF, 0xCD, ">H"),
                                 (0xFFFFFFFF, 0xCE, ">I")):
            if v <= limit:
                out += bytes([v]) if code is None else bytes([code]) + struct.pack(fmt, v)
                return
        out += b"\xcf" + struct.pack(">Q", v)
        return
    for limit, code, fmt in ((-32, None, None), (-128, 0xD0, ">b"), (-32768, 0xD1, ">h"), (-2 ** 31, 0xD2, ">i")):
        if v >= limit:
            out += struct.pack(">b", v) if code is None else bytes([code]) + struct.pack(fmt, v)
            return
    out += b"\xd3" + struct.pack(">q", v)


def _length(n: int, out: bytearray, fix: int, fix_max: int, codes) -> None:
    if n <= fix_max:
        out.append(fix | n)
    elif n <= 0xFF and codes[0] is not None:
        out += bytes([codes[0], n])
    elif n <= 0xFFFF:
        out += bytes([codes[1]]) + struct.pack(">H", n)
    else:
        out += bytes([codes[2]]) + struct.pack(">I", n)


def _json_value(value):
    """A board value as BT.CPP's ``JsonExporter`` writes it: strings, numbers, lists of them; else nil."""
    if value is EMPTY or value is None:
        return None
    if isinstance(value, (str, int, float)):
        return int(value) if isinstance(value, bool) else value
    if isinstance(value, (list, tuple)) and all(isinstance(v, (str, int, float)) for v in value):
        return list(value)
    return None


def board_json(board: Blackboard):
    """``ExportBlackboardToJSON``: every key stored on the board (nil for none at all)."""
    data = dict(board._data)
    return {key: _json_value(value) for key, value in data.items()} or None


# ------------------------------------------------------------------------------------------ hooks

@dataclass
class Hook:
    """A Groot2 hook (``Monitor::Hook``): before the node ``uid`` ticks, give it ``desired`` (a breakpoint
    first waits to be unlocked)."""

    uid: int
    position: int = 0
    mode: int = 0  # 0 breakpoint, 1 replace
    desired: int = SKIPPED
    once: bool = False
    enabled: bool = True
    ready: bool = False

    def json(self) -> dict:
        return {"desired_status": Status(self.desired).name, "enabled": self.enabled, "mode": self.mode,
                "once": self.once, "position": self.position, "uid": self.uid}

    def update(self, obj: dict) -> None:
        """``from_json``: every field must be there, ``desired_status`` a status name."""
        desired = obj["desired_status"]
        if desired not in NAMES:
            raise ValueError(f"desired_status {desired!r}")
        self.enabled, self.once = bool(obj["enabled"]), bool(obj["once"])
        self.mode, self.position, self.desired = int(obj["mode"]), int(obj["position"]), NAMES[desired]


class Monitor:
    """What Groot2 sees of one tree of our runtime. Load the tree with :meth:`on_tick` and :meth:`pre_tick`
    (``runtime.load(..., on_tick=monitor.on_tick, pre_tick=monitor.pre_tick)``), then :meth:`attach` it."""

    def __init__(self, root: Node, trees: Mapping[str, Node], tree_id: str, palette: Palette):
        self.layout = layout(root, trees, tree_id)
        self.xml = tree_xml(self.layout, palette).encode()
        self.uuid = _uuid(self.xml)
        self.tree = None
        self.on_break = lambda uid: None  # set by the publisher: tell Groot2 a breakpoint was reached
        self._last = [IDLE] * (len(self.layout.nodes) + 1)  # the latest status each node's tick gave
        self._hooks: dict[int, Hook] = {}
        self._lock = threading.Condition()
        self._recording: float | None = None
        self._logged = [IDLE] * (len(self.layout.nodes) + 1)
        self.transitions: deque[tuple[float, int, int]] = deque(maxlen=MAX_TRANSITIONS)

    def attach(self, tree) -> None:
        """The compiled tree whose nodes' statuses Groot2 is shown; one node for each of the layout's."""
        if len(tree._nodes) != len(self.layout.nodes):
            raise AbteError(f"Groot2: the compiled tree has {len(tree._nodes)} nodes, the file "
                            f"{len(self.layout.nodes)}", hint="publish the tree the runtime loaded")
        self.tree = tree

    # ---- the runtime's hooks
    def on_tick(self, path: Path, node: Node, status: Status) -> None:
        uid = self.layout.uids[path]
        if status is not Status.SKIPPED:
            self._last[uid] = int(status)
        if self._recording is not None:
            self._log(uid, int(status))
            if not path:
                self.settle()

    def pre_tick(self, path: Path, node: Node) -> Status | None:
        """A hook's status for the node, or None to tick it (BT.CPP's ``injectedCallback``)."""
        uid = self.layout.uids[path]
        with self._lock:
            hook = self._hooks.get(uid)
            if hook is None or not hook.enabled:
                return None
        self.on_break(uid)
        with self._lock:
            if hook.mode == 0:
                self._lock.wait_for(lambda: hook.ready or not hook.enabled)
                hook.ready = False
                if not hook.enabled:
                    return None
            if hook.once:
                self._hooks.pop(uid, None)
            desired = hook.desired
        return Status(desired) if desired in (SUCCESS, FAILURE) else None

    # ---- what the replies carry
    def statuses(self) -> bytes:
        nodes, last = self.tree._nodes if self.tree is not None else None, self._last
        out = bytearray()
        for instance in self.layout.instances:
            for uid in instance.uids:
                now = nodes[uid - 1].status if nodes is not None else last[uid]
                out += struct.pack("<HB", uid, now if now != IDLE else (IDLE_AFTER + last[uid] if last[uid] else 0))
        return bytes(out)

    def blackboards(self, names: str) -> bytes:
        boards = getattr(self.tree, "boards", {}) if self.tree is not None else {}
        found = {}
        for instance in self.layout.instances:
            board = boards.get(instance.path if instance.path is not None else ())
            if instance.label in names.split(";") and board is not None:
                found[instance.label] = board_json(board)
        return msgpack(found or None)

    # ---- hooks
    def insert(self, obj: dict) -> None:
        with self._lock:
            hook = self._hooks.get(int(obj["uid"])) if int(obj["position"]) == 0 else None
            if hook is None:  # BT.CPP looks a post-tick hook up among post hooks, finds none, makes a new one
                hook = Hook(int(obj["uid"]))
                hook.update(obj)
                if 1 <= hook.uid <= len(self.layout.nodes):
                    self._hooks[hook.uid] = hook
                return
            was_breakpoint = hook.mode == 0
            hook.update(obj)
            if was_breakpoint and hook.mode == 1:
                hook.ready = True
                self._lock.notify_all()

    def unlock(self, obj: dict) -> bool:
        desired = {"SUCCESS": SUCCESS, "FAILURE": FAILURE}.get(obj["desired_status"], SKIPPED)
        uid, position, once = int(obj["uid"]), int(obj["position"]), bool(obj["remove_when_done"])
        with self._lock:
            hook = self._hooks.get(uid) if position == 0 else None
            if hook is None:
                return False
            hook.desired, hook.once = desired, hook.once or once
            if hook.mode == 0:
                hook.ready = True
                self._lock.notify_all()
        return True

    def remove(self, uid: int, position: int = 0) -> bool:
        with self._lock:
            hook = self._hooks.pop(uid, None) if position == 0 else None
            if hook is None:
                return False
            hook.enabled = False
            self._lock.notify_all()
        return True

    def remove_all(self) -> None:
        for uid in list(self._hooks):
            self.remove(uid)

    def enable_all(self, enabled: bool) -> None:
        with self._lock:
            for hook in self._hooks.values():
                hook.enabled = enabled
            self._lock.notify_all()

    def hooks_json(self) -> bytes:
        with self._lock:
            return json.dumps([h.json() for _, h in sorted(self._hooks.items())], separators=(",", ":")).encode()

    # ---- recording
    def record(self, start: bool) -> int:
        """Start (the wall clock in µs is the reply) or stop recording."""
        with self._lock:
            self.transitions.clear()
            self._recording = time.monotonic() if start else None
            self._logged = list(self._last)
        return int(time.time() * 1e6)

    def _log(self, uid: int, status: int) -> None:
        if status != SKIPPED and status != self._logged[uid]:
            self._logged[uid] = status
            self.transitions.append((time.monotonic() - self._recording, uid, status))

    def settle(self) -> None:
        """Note the returns to IDLE since the last look."""
        if self._recording is None or self.tree is None:
            return
        for uid, _, _, _ in self.layout.nodes:
            if self.tree._nodes[uid - 1].status == IDLE and self._logged[uid] != IDLE:
                self._log(uid, IDLE)

    def transitions_bytes(self) -> bytes:
        self.settle()
        out = bytearray()
        while self.transitions:
            at, uid, status = self.transitions.popleft()
            out += struct.pack("<Q", int(at * 1e6))[:6] + struct.pack("<HB", uid, status)
        return bytes(out)


def monitor(tree: Node | Document, palette: Palette) -> Monitor:
    """A :class:`Monitor` for ``tree``: a document's main tree under its ID, with the trees its SubTrees
    name; a lone node as BT.CPP names a tree it is not told the ID of, ``MainTree``."""
    if isinstance(tree, Document):
        return Monitor(tree.tree(), tree.all_trees(), tree.main, tree.palette(palette))
    return Monitor(tree, {}, "MainTree", palette)


def _uuid(xml: bytes) -> bytes:
    """A version-4-shaped id for the tree, the same for the same tree."""
    raw = bytearray(hashlib.sha256(xml).digest()[:16])
    raw[8] = (raw[8] & 0xBF) | 0x80
    raw[6] = (raw[6] & 0x4F) | 0x40
    return bytes(raw)


# ------------------------------------------------------------------------------------------ the server

class Publisher:
    """Serves a :class:`Monitor` to Groot2 on ``host:port`` (requests) and ``host:port + 1`` (breakpoints)
    from a thread, while the block runs; ``host`` is loopback unless told otherwise (``*``: every interface)."""

    def __init__(self, monitor: Monitor, port: int, host: str = "127.0.0.1"):
        import zmq

        if not 1 <= port <= 65534:
            raise AbteError(f"Groot2 port {port} is out of range", hint="a port from 1 to 65534; it also uses port + 1")
        self.monitor, self.port, self.host = monitor, port, host
        self._context = zmq.Context()
        self._server, self._pub = self._context.socket(zmq.REP), self._context.socket(zmq.PUB)
        for sock in (self._server, self._pub):
            sock.setsockopt(zmq.LINGER, 0)
            sock.setsockopt(zmq.SNDTIMEO, 1000)
        try:
            self._server.bind(f"tcp://{host}:{port}")
            self._pub.bind(f"tcp://{host}:{port + 1}")
        except zmq.ZMQError as exc:
            self._close()
            raise AbteError(f"cannot publish to Groot2 on port {port}: {exc}",
                            hint="choose another port; Groot2 uses the port and the one after it") from None
        self._pub_lock = threading.Lock()
        monitor.on_break = self._breakpoint
        self._stop = threading.Event()
        self._heard = time.monotonic()
        self._thread = threading.Thread(target=self._serve, daemon=True, name=f"groot2-{port}")
        self._thread.start()

    def __enter__(self) -> Publisher:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.monitor.remove_all()
        self._stop.set()
        self._thread.join(2.0)
        self._close()

    def _close(self) -> None:
        self._server.close(0)
        self._pub.close(0)
        self._context.term()

    def _breakpoint(self, uid: int) -> None:
        import random

        with self._pub_lock:
            self._pub.send_multipart([HEADER.pack(PROTOCOL, ord("N"), random.getrandbits(32)), str(uid).encode()])

    def _serve(self) -> None:
        hooked = True
        while not self._stop.is_set():
            if self._server.poll(POLL_MS):
                frames = self._server.recv_multipart()
                self._heard = time.monotonic()
                self._server.send_multipart(self.reply(frames))
            alive = time.monotonic() - self._heard < HEARTBEAT
            if alive != hooked:  # Groot2 gone, or back: hooks off, or on
                self.monitor.enable_all(alive)
                hooked = alive

    def reply(self, frames: list[bytes]) -> list[bytes]:
        """The answer to one request, as BT.CPP's ``serverLoop`` gives it."""
        if len(frames[0]) != HEADER.size:
            return [b"error", b"wrong request header"]
        _, kind, unique = HEADER.unpack(frames[0])
        head = HEADER.pack(PROTOCOL, kind, unique) + self.monitor.uuid
        try:
            answer = self._answer(chr(kind), frames)
        except (ValueError, KeyError, TypeError, AttributeError) as exc:  # BT.CPP would crash (nlohmann throws)
            return [b"error", f"bad request: {type(exc).__name__}".encode()]
        return answer if answer[:1] == [b"error"] else [head, *answer]

    def _answer(self, kind: str, frames: list[bytes]) -> list[bytes]:
        monitor = self.monitor
        simple = {"T": lambda: [monitor.xml], "S": lambda: [monitor.statuses()], "D": lambda: [monitor.hooks_json()],
                  "A": lambda: (monitor.remove_all(), [])[1], "X": lambda: (monitor.enable_all(False), [])[1],
                  "t": lambda: [monitor.transitions_bytes()]}
        if kind in simple:
            return simple[kind]()
        if kind not in "BIURr":
            return [b"error", b"Request not recognized"]
        if len(frames) != 2:
            return [b"error", b"must be 2 parts message"]
        return self._with_body(kind, frames[1])

    def _with_body(self, kind: str, body: bytes) -> list[bytes]:
        monitor = self.monitor
        if kind == "B":
            return [monitor.blackboards(body.decode())]
        if kind == "r":
            command = body.decode()
            if command in ("start", "stop"):
                now = monitor.record(command == "start")
                return [str(now).encode()] if command == "start" else []
            return []
        obj = json.loads(body)
        if kind == "I":
            for one in obj if isinstance(obj, list) else [obj]:
                monitor.insert(one)
            return []
        found = monitor.unlock(obj) if kind == "U" else monitor.remove(int(obj["uid"]), int(obj["position"]))
        return [] if found else [b"error", b"Node ID not found"]
