"""Run a tree in the real BehaviorTree.CPP through its Python bindings (``behaviortreepy``).

This is the oracle the Python runtime is tested against, and the ``--runtime btcpp`` choice for running a
tree in BT.CPP itself (custom controls, which only C++ can implement, or watching it in Groot2). The same ``leaves`` mapping binds both, and the
tree goes in as our canonical XML (:func:`~abte_dsl.bt.xml.to_xml`), so both runtimes see one file.

Binding follows the palette: a Condition becomes ``register_simple_condition``, a plain callable Action
``register_simple_action``, a :class:`~abte_dsl.runtime.StatefulLeaf` ``register_simple_stateful_action``.
BT.CPP forbids a synchronous action to return RUNNING (``SyncActionNode`` throws); a leaf that needs
RUNNING must be a StatefulLeaf. The factory is kept alive with the tree: BT.CPP crashes when a tree
outlives its factory. An exception raised by a leaf is carried out of BT.CPP and raised again from
``tick_once`` (the bindings alone would print it and report FAILURE).

:func:`groot2` publishes a running tree to Groot2. BT.CPP's publisher binds all interfaces on ``port``
(requests) and ``port + 1`` (its second socket), and holds pointers into the tree's nodes, so it lives
inside a ``with`` block that ends before the tree can go. Its server thread sets its "active" flag
only once it runs, so a publisher destroyed before that thread started would wait for it forever
(a BehaviorTree.CPP bug, GitHub #1057, fixed after 4.8): :func:`groot2` therefore asks it for the tree, as
Groot2 does, and waits for the answer before the block starts. That request needs ``pyzmq``.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from functools import partial

from ..bt.nodes import BUILTINS, Palette
from ..bt.tree import Node
from ..bt.xml import Document, document, to_xml
from ..errors import AbteError
from . import Leaf, PerNode, StatefulLeaf, Status, TickError, check_leaves


def _bindings():
    try:
        import behaviortreepy
    except ImportError:
        raise AbteError("BehaviorTree.CPP's Python bindings are not installed",
                        hint="pip install 'abte_dsl[btcpp]'") from None
    return behaviortreepy


@dataclass
class _Raised:
    """The first exception a leaf raised during the current tick."""

    error: BaseException | None = None


@dataclass(frozen=True)
class BtcppTree:
    """A tree created by BT.CPP, with the factory it came from (which must outlive it)."""

    factory: object
    tree: object
    raised: _Raised = field(repr=False)

    def tick_once(self) -> Status:
        return self._call(self.tree.tick_once)

    def tick_while_running(self) -> Status:
        return self._call(self.tree.tick_while_running)

    def halt(self) -> None:
        self._call(self.tree.halt_tree)

    def _call(self, tick):
        self.raised.error = None
        try:
            result = tick()
        except RuntimeError as exc:
            if self.raised.error is not None:
                raise self.raised.error from None
            raise TickError(f"BehaviorTree.CPP: {exc}") from None
        if self.raised.error is not None:
            raise self.raised.error
        return None if result is None else Status(int(result))


def load(tree: Document | Node, leaves: Mapping[str, Leaf], palette: Palette = BUILTINS,
         tree_id: str | None = None) -> BtcppTree:
    """Create ``tree`` in BT.CPP with ``leaves`` registered; ``tree_id`` picks a tree of a document."""
    bt = _bindings()
    check_leaves(leaves)
    doc = tree if isinstance(tree, Document) else document(tree)
    if tree_id is not None:
        doc = replace(doc, main=tree_id)
    palette = doc.palette(palette)
    used = {n.tag for root in doc.all_trees().values() for n in root.walk()}
    doc, named = _per_node(doc, {tag for tag in used & set(leaves) if isinstance(leaves[tag], PerNode)}, leaves)
    factory, raised = bt.BehaviorTreeFactory(), _Raised()
    for name in sorted(used & set(leaves)):
        _register(bt, factory, name, leaves[name], palette, raised, named.get(name))
    try:
        created = factory.create_tree_from_text(to_xml(doc, palette))
    except RuntimeError as exc:
        raise AbteError(f"BehaviorTree.CPP cannot load the tree: {exc}", hint=None) from None
    return BtcppTree(factory, created, raised)


def _per_node(doc: Document, tags: set[str], leaves: Mapping[str, Leaf]) -> tuple[Document, dict[str, dict]]:
    """BT.CPP's Python bindings register a leaf by name alone, with no ports. For the tags bound per
    node (:class:`~abte_dsl.runtime.PerNode`), each node is bound here from our tree, its ports read, and
    BT.CPP gets a copy of the tree in which the node's ports are left out and its ``name`` is a key
    (``Charge#2``) by which the callback finds its binding: per tag, the binding of each key."""
    if not tags:
        return doc, {}
    named: dict[str, dict] = {tag: {} for tag in tags}

    def rename(node: Node) -> Node:
        children = tuple(rename(c) for c in node.children)
        if node.tag not in tags:
            return replace(node, children=children)
        key = f"{node.tag}#{len(named[node.tag]) + 1}"
        named[node.tag][key] = leaves[node.tag].bind(node)
        kept = [(k, v) for k, v in node.attrs if k.startswith("_")]
        return replace(node, attrs=(*kept, ("name", key)), children=children)

    return replace(doc, trees=tuple(rename(t) for t in doc.trees)), named


def _register(bt, factory, name: str, leaf: Leaf, palette: Palette, raised: _Raised,
              named: Mapping[str, Leaf] | None = None) -> None:
    """Register ``leaf`` as its kind; ``named`` holds a per-node binding's leaf for each node's name."""
    sample = leaf if named is None else next(iter(named.values()))
    call = partial(_call_leaf, leaf, named)
    if isinstance(sample, StatefulLeaf):
        factory.register_simple_stateful_action(
            name, _adapt(bt, partial(call, "on_start"), raised), _adapt(bt, partial(call, "on_running"), raised),
            None if sample.on_halted is None else _adapt_halt(partial(call, "on_halted"), raised))
    elif palette.get(name) is not None and palette[name].kind == "Condition":
        factory.register_simple_condition(name, _adapt(bt, partial(call, None), raised))
    else:
        factory.register_simple_action(name, _adapt(bt, partial(call, None), raised))


def _call_leaf(leaf: Leaf, named: Mapping[str, Leaf] | None, method: str | None, node):
    """Call the leaf bound to BT.CPP's ``node`` (or its ``method``, a StatefulLeaf's callback)."""
    bound = leaf if named is None else named[node.name()]
    return (bound if method is None else getattr(bound, method))()


def _adapt(bt, fn, raised: _Raised):
    """A BT.CPP callback around ``fn(node)``, our leaf called for the TreeNode BT.CPP passes. On an
    exception it returns IDLE, which makes BT.CPP throw and so ends the tick; ``_call`` then raises the
    original."""
    statuses = {s: bt.NodeStatus(int(s)) for s in Status}

    def callback(node):
        try:
            result = fn(node)
        except BaseException as exc:  # noqa: BLE001 - carried across C++ and raised again
            return _abort(bt, raised, exc)
        status = statuses.get(result)
        if status is None:
            return _abort(bt, raised, TickError(f"leaf returned {result!r}", hint="a leaf returns a Status"))
        return status

    return callback


def _abort(bt, raised: _Raised, error: BaseException):
    if raised.error is None:
        raised.error = error
    return bt.NodeStatus.IDLE


def _adapt_halt(fn, raised: _Raised):
    def callback(node):
        try:
            fn(node)
        except BaseException as exc:  # noqa: BLE001
            if raised.error is None:
                raised.error = exc

    return callback


class FileRecording:
    """BT.CPP's FileLogger2 on ``tree`` until :meth:`data`, which closes it and gives the ``.btlog``'s bytes
    (BT.CPP writes them to a file from a thread of its own: a temporary file, removed after)."""

    def __init__(self, tree: BtcppTree):
        import os
        import tempfile

        handle, self.path = tempfile.mkstemp(suffix=".btlog")
        os.close(handle)
        self.logger = _bindings().FileLogger(tree.tree, self.path)
        self.written = False  # whether the writer thread is known to have written all it was given

    @staticmethod
    def await_all(recordings: Iterable[object]) -> None:
        """One wait for the writer threads of every :class:`FileRecording` among ``recordings`` (the others
        are left alone), so that a team's logs cost one wait, not one a robot."""
        pending = [r for r in recordings if isinstance(r, FileRecording) and not r.written]
        settled([r.path for r in pending])
        for recording in pending:
            recording.written = True

    def data(self) -> bytes:
        """The ``.btlog``'s bytes, once its writer thread has written them."""
        import os
        from pathlib import Path

        if self.logger is not None:
            FileRecording.await_all([self])
            self.logger.flush()
            self.logger = None  # BT.CPP's destructor closes the file
        try:
            return Path(self.path).read_bytes()
        finally:
            os.unlink(self.path)


def settled(paths: list[str], quiet: int = 5, poll: float = 0.01, deadline: float = 5.0) -> None:
    """Wait until FileLogger2's writer threads have written their queues to ``paths``: until the files have
    kept their sizes for ``quiet`` polls. A thread takes its queue when told of a transition or every
    10 ms, and BT.CPP's destructor stops it without writing what it has not taken yet, so a logger dropped
    at once loses the last transitions (all of them, on a loaded machine)."""
    import os
    import time

    sizes, same, end = None, 0, time.monotonic() + deadline
    while paths and same < quiet and time.monotonic() < end:
        time.sleep(poll)
        now = [os.stat(path).st_size for path in paths]
        same, sizes = (same + 1, sizes) if now == sizes else (0, now)


@contextmanager
def groot2(tree: BtcppTree, port: int, timeout: float = 10.0) -> Iterator[None]:
    """Publish ``tree`` to Groot2 on ``port`` and ``port + 1`` (all interfaces) for the block's duration.
    Closing takes BT.CPP about 0.1 s per publisher (its server thread finishes its poll)."""
    bt, zmq = _bindings(), _zmq()
    if not 1 <= port <= 65534:
        raise AbteError(f"Groot2 port {port} is out of range", hint="a port from 1 to 65534; it also uses port + 1")
    try:
        publisher = bt.Groot2Publisher(tree.tree, port)
    except RuntimeError as exc:
        raise AbteError(f"cannot publish to Groot2 on port {port}: {exc}",
                        hint="choose another port; Groot2 uses the port and the one after it") from None
    try:
        _await_server(zmq, port, timeout)
        yield
    finally:
        del publisher


def _zmq():
    try:
        import zmq
    except ImportError:
        raise AbteError("publishing to Groot2 needs pyzmq", hint="pip install 'abte_dsl[btcpp]'") from None
    return zmq


FULLTREE = struct.pack("<BBI", 2, ord("T"), 1)  # Groot2 protocol 2, request 'T' (the full tree), id 1


def _await_server(zmq, port: int, timeout: float) -> None:
    """Block until the publisher's server thread answers a request: from then on it can be destroyed."""
    context = zmq.Context()
    sock = context.socket(zmq.REQ)
    sock.setsockopt(zmq.LINGER, 0)
    sock.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
    try:
        sock.connect(f"tcp://127.0.0.1:{port}")
        sock.send(FULLTREE)
        sock.recv_multipart()
    except zmq.ZMQError as exc:
        raise AbteError(f"the Groot2 publisher on port {port} did not answer: {exc}") from None
    finally:
        sock.close()
        context.term()
