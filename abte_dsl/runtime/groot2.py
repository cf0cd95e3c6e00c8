"""BT.CPP's Groot2 publisher over a watched tree (:class:`~.observe.Watch`), so that Groot2's Monitor
follows a tree our runtime ticks as it follows one BT.CPP ticks (``groot2_publisher.cpp``, protocol 2).

A ZeroMQ reply socket on ``port`` answers Groot2's requests, each a 6-byte header (protocol, request kind,
id) and maybe a second part; a reply starts with the header and the tree's 16-byte id. ``T``: the tree XML
(:func:`~.btlog.tree_xml`); ``S``: every node's uid and status (10 + the previous one when it is IDLE
again), tree instance by tree instance; ``B``: the named instances' blackboards, as JSON in MessagePack;
``r``/``t``: record transitions and send them (9 bytes each, as in a ``.btlog``); ``I``, ``R``, ``U``,
``A``, ``X``, ``D``: insert, remove, unlock, remove all, disable and list the hooks. A hook runs before a
node's tick (after its preconditions): it replaces the tick by its status, or, as a breakpoint, waits for
Groot2 to unlock it, after telling it on the publishing socket (``port + 1``) that the breakpoint was
reached. Hooks are disabled while Groot2 sends nothing for ``max_heartbeat_delay`` ms. The server runs in a
thread of its own. It binds ``host``: loopback unless told otherwise (``abte run``, ``abte robot``: every
interface only with ``--remote``), since whoever reaches it can read every blackboard and hold the tree at
a breakpoint; BT.CPP's publisher binds every interface, and so does :mod:`abte_dsl.behaviortree`'s, which
is BT.CPP's API (``host="*"``).
"""

from __future__ import annotations

import json
import random
import struct
import threading
import time
from dataclasses import dataclass, field

from lxml import etree

from ..errors import AbteError
from .btlog import Transition, tree_xml
from .observe import NodeInfo, Watch
from .status import _STATUS, FAILURE, IDLE, SKIPPED, SUCCESS, Status

PROTOCOL = 2
# CreateRandomUUID: four numbers of a std::mt19937 seeded as by default (the same id each time), version and
# variant bits set
TREE_UUID = bytes.fromhex("5cbb91d0f69e4e22aefae1e7791fc3d5")
_used_ports: set[int] = set()  # BT.CPP's Groot2Publisher::used_ports: one publisher per port in a process
_used_lock = threading.Lock()


@dataclass
class Hook:
    """``Monitor::Hook``: what Groot2 asked for a node's tick."""

    uid: int
    enabled: bool = True
    breakpoint: bool = True  # mode 0; mode 1 replaces the tick
    once: bool = False
    desired: int = SKIPPED
    position: int = 0
    ready: bool = False
    wakeup: threading.Condition = field(default_factory=threading.Condition, repr=False)

    def update(self, js: dict) -> None:
        self.enabled, self.once = bool(js["enabled"]), bool(js["once"])
        self.breakpoint, self.position = int(js["mode"]) == 0, int(js["position"])
        self.desired = _STATUS_NAMES.get(js["desired_status"], SKIPPED)

    def to_json(self) -> dict:
        return {"desired_status": _STATUS[self.desired].name, "enabled": self.enabled, "mode": 0 if self.breakpoint else 1,
                "once": self.once, "position": self.position, "uid": self.uid}


_STATUS_NAMES = {s.name: int(s) for s in Status}


class Publisher:
    """Publishes ``watch``'s tree on ``host``'s ``port`` and ``port + 1`` until :meth:`close` (``*``: every
    interface)."""

    def __init__(self, watch: Watch, port: int, models: dict[str, etree._Element], host: str = "127.0.0.1"):
        zmq = _zmq()
        with _used_lock:
            if port in _used_ports or port + 1 in _used_ports:
                raise AbteError(f"another Groot2 publisher uses port {port}", hint="one publisher per port",
                                btcpp=f"Another instance of Groot2Publisher is using port {port}")
            _used_ports.update((port, port + 1))
        self.watch, self.port, self.enabled = watch, port, True
        self.max_heartbeat_delay = 5000
        self.xml = tree_xml(watch, models).encode()
        self.order = [info.uid for i in range(len(watch.instances)) for info in watch.nodes if info.subtree == i]
        self.shown = {uid: IDLE for uid in self.order}
        self.hooks: dict[int, Hook] = {}
        self.recording, self.recorded, self.record_start = False, [], 0.0
        self.lock = threading.Lock()
        self.context = zmq.Context()
        self.server, self.publisher = self.context.socket(zmq.REP), self.context.socket(zmq.PUB)
        for sock in (self.server, self.publisher):
            sock.setsockopt(zmq.LINGER, 0)
            sock.setsockopt(zmq.RCVTIMEO, 100)
            sock.setsockopt(zmq.SNDTIMEO, 1000)
        try:
            self.server.bind(f"tcp://{host}:{port}")
            self.publisher.bind(f"tcp://{host}:{port + 1}")
        except zmq.ZMQError as exc:
            self._release()
            raise AbteError(f"cannot publish to Groot2 on port {port}: {exc}",
                            hint="choose another port; Groot2 uses the port and the one after it", btcpp=str(exc)) from None
        self.heartbeat, self.active, self.alive = time.monotonic(), True, True
        watch.subscribers.append(self._changed)
        watch.pre_tick = self._pre_tick
        self.thread = threading.Thread(target=self._serve, name=f"groot2-{port}", daemon=True)
        self.thread.start()

    # ---------------------------------------------------------------- the tree's side
    def _changed(self, now: float, info: NodeInfo, prev: Status, status: Status) -> None:
        if not self.enabled:
            return
        with self.lock:
            self.shown[info.uid] = 10 + int(prev) if status == Status.IDLE else int(status)
            if self.recording:
                self.recorded.append(Transition(int((now - self.record_start) * 1e6), info.uid, int(status)))
                del self.recorded[:-1000]

    def _pre_tick(self, uid: int) -> int | None:
        """The status a hook replaces node ``uid``'s tick with, or None to tick it (``injectedCallback``)."""
        hook = self.hooks.get(uid)
        if hook is None:
            return None
        with hook.wakeup:
            if not hook.enabled:
                return None
            self._send_publisher(b"N", str(uid).encode())
            if hook.breakpoint:
                hook.wakeup.wait_for(lambda: hook.ready or not hook.enabled)
                hook.ready = False
                if not hook.enabled:
                    return None
            if hook.once:
                self.hooks.pop(uid, None)
            return hook.desired if hook.desired in (SUCCESS, FAILURE) else None

    # ---------------------------------------------------------------- Groot2's side
    def _serve(self) -> None:
        zmq = _zmq()
        while self.active:
            self._check_heartbeat()
            try:
                parts = self.server.recv_multipart()
            except zmq.Again:
                continue
            except zmq.ZMQError:
                break
            self.heartbeat = time.monotonic()
            reply = self._answer(parts)
            try:
                self.server.send_multipart(reply)
            except zmq.ZMQError:
                continue

    def _answer(self, parts: list[bytes]) -> list[bytes]:
        if len(parts[0]) != 6:
            return [b"error", b"wrong request header"]
        protocol, kind, request_id = struct.unpack("<BBI", parts[0])
        head = struct.pack("<BBI", PROTOCOL, kind, request_id) + TREE_UUID
        handler = _HANDLERS.get(chr(kind))
        if handler is None:
            return [b"error", b"Request not recognized"]
        needs_body = chr(kind) in "BIURr"
        if needs_body and len(parts) != 2:
            return [b"error", b"must be 2 parts message"]
        try:
            body = handler(self, parts[1] if needs_body else b"")
        except (KeyError, ValueError) as exc:
            return [b"error", str(exc).encode()]
        if body is _NOT_FOUND:
            return [b"error", b"Node ID not found"]
        return [head] if body is None else [head, body]

    def _tree(self, _body: bytes) -> bytes:
        return self.xml

    def _status(self, _body: bytes) -> bytes:
        with self.lock:
            return b"".join(struct.pack("<HB", uid, self.shown[uid]) for uid in self.order)

    def _blackboards(self, body: bytes) -> bytes:
        named = {i.instance or i.tree_id: i.board for i in self.watch.instances}
        dump = {name: _board_json(named[name]) for name in body.decode().split(";") if name in named}
        return msgpack(dump)

    def _insert(self, body: bytes):
        found = json.loads(body)
        for js in found if isinstance(found, list) else [found]:
            uid = int(js["uid"])
            if not 1 <= uid <= len(self.watch.nodes):
                continue
            hook = self.hooks.get(uid)
            if hook is None:
                hook = Hook(uid)
                hook.update(js)
                self.hooks[uid] = hook
                continue
            with hook.wakeup:
                was_breakpoint = hook.breakpoint
                hook.update(js)
                if was_breakpoint and not hook.breakpoint:
                    hook.ready = True
                    hook.wakeup.notify_all()
        return None

    def _unlock(self, body: bytes):
        js = json.loads(body)
        hook = self.hooks.get(int(js["uid"]))
        if hook is None:
            return _NOT_FOUND
        with hook.wakeup:
            hook.desired = {"SUCCESS": SUCCESS, "FAILURE": FAILURE}.get(js["desired_status"], SKIPPED)
            hook.once |= bool(js["remove_when_done"])
            if hook.breakpoint:
                hook.ready = True
                hook.wakeup.notify_all()
        return None

    def _remove(self, body: bytes):
        hook = self.hooks.pop(int(json.loads(body)["uid"]), None)
        if hook is None:
            return _NOT_FOUND
        self._disable(hook)
        return None

    def _remove_all(self, _body: bytes = b""):
        for hook in list(self.hooks.values()):
            self.hooks.pop(hook.uid, None)
            self._disable(hook)
        return None

    def _disable_all(self, _body: bytes = b""):
        for hook in list(self.hooks.values()):
            self._disable(hook, remove=False)
        return None

    @staticmethod
    def _disable(hook: Hook, remove: bool = True) -> None:
        with hook.wakeup:
            if hook.breakpoint or not remove:
                hook.enabled = False
                hook.wakeup.notify_all()

    def _dump(self, _body: bytes) -> bytes:
        return json.dumps([h.to_json() for h in self.hooks.values()], separators=(",", ":")).encode()

    def _toggle_recording(self, body: bytes):
        if body == b"start":
            with self.lock:
                self.recording, self.recorded, self.record_start = True, [], self.watch.clock()
            return str(int(time.time() * 1e6)).encode()
        if body == b"stop":
            self.recording = False
        return None

    def _transitions(self, _body: bytes) -> bytes:
        with self.lock:
            data, self.recorded = b"".join(t.pack() for t in self.recorded), []
        return data

    def _check_heartbeat(self) -> None:
        """``heartbeatLoop``: when Groot2 falls silent, or speaks again, every hook is disabled or enabled."""
        alive = (time.monotonic() - self.heartbeat) * 1000 < self.max_heartbeat_delay
        if alive != self.alive:
            self.alive = alive
            for hook in list(self.hooks.values()):
                with hook.wakeup:
                    hook.enabled = alive
                    hook.wakeup.notify_all()

    def _send_publisher(self, kind: bytes, body: bytes) -> None:
        header = struct.pack("<BBI", PROTOCOL, ord(kind), random.getrandbits(32))
        try:
            self.publisher.send_multipart([header, body])
        except Exception:  # noqa: BLE001 - nobody listening is not the tree's problem
            pass

    # ---------------------------------------------------------------- closing
    def __enter__(self) -> Publisher:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if not getattr(self, "active", False):
            return
        self._remove_all()
        self.active = False
        self.thread.join()
        if self._changed in self.watch.subscribers:
            self.watch.subscribers.remove(self._changed)
        self.watch.pre_tick = None
        self.server.close()
        self.publisher.close()
        self.context.term()
        self._release()

    def _release(self) -> None:
        with _used_lock:
            _used_ports.difference_update((self.port, self.port + 1))


_NOT_FOUND = object()
_HANDLERS = {"T": Publisher._tree, "S": Publisher._status, "B": Publisher._blackboards, "I": Publisher._insert,
             "U": Publisher._unlock, "R": Publisher._remove, "A": Publisher._remove_all, "X": Publisher._disable_all,
             "D": Publisher._dump, "r": Publisher._toggle_recording, "t": Publisher._transitions}


def _board_json(board) -> dict | None:
    """``ExportBlackboardToJSON``: a board's own entries; a string, a whole number or a double as such,
    an entry without a value as null."""
    found = {}
    for key in board.keys():
        value = board[key]
        found[key] = value if isinstance(value, (str, int, float)) and not isinstance(value, bool) else None
    return found or None


def msgpack(value) -> bytes:
    """``nlohmann::json::to_msgpack`` of JSON-like values: keys sorted, integers and floats in their
    smallest exact form."""
    if value is None:
        return b"\xc0"
    if isinstance(value, bool):
        return b"\xc3" if value else b"\xc2"
    if isinstance(value, int):
        return _msgpack_int(value)
    if isinstance(value, float):
        single = struct.unpack("<f", struct.pack("<f", value))[0] if abs(value) <= 3.4028234663852886e38 else None
        return b"\xca" + struct.pack(">f", value) if single == value else b"\xcb" + struct.pack(">d", value)
    if isinstance(value, str):
        data = value.encode()
        n = len(data)
        head = bytes([0xA0 | n]) if n < 32 else b"\xd9" + bytes([n]) if n < 256 else (
            b"\xda" + struct.pack(">H", n) if n < 65536 else b"\xdb" + struct.pack(">I", n))
        return head + data
    if isinstance(value, dict):
        n = len(value)
        head = bytes([0x80 | n]) if n < 16 else b"\xde" + struct.pack(">H", n) if n < 65536 else b"\xdf" + struct.pack(">I", n)
        return head + b"".join(msgpack(k) + msgpack(value[k]) for k in sorted(value))
    raise TypeError(f"no MessagePack for {value!r}")


def _msgpack_int(n: int) -> bytes:
    if n >= 0:
        for limit, prefix, fmt in ((128, b"", ">B"), (256, b"\xcc", ">B"), (65536, b"\xcd", ">H"),
                                   (1 << 32, b"\xce", ">I"), (1 << 64, b"\xcf", ">Q")):
            if n < limit:
                return prefix + struct.pack(fmt, n)
    for limit, prefix, fmt in ((-32, b"", ">b"), (-128, b"\xd0", ">b"), (-32768, b"\xd1", ">h"),
                               (-(1 << 31), b"\xd2", ">i"), (-(1 << 63), b"\xd3", ">q")):
        if n >= limit:
            return prefix + struct.pack(fmt, n)
    raise OverflowError(n)


def _zmq():
    try:
        import zmq
    except ImportError:
        raise AbteError("publishing to Groot2 needs pyzmq", hint="pip install 'abte_dsl[btcpp]'") from None
    return zmq
