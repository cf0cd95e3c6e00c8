""":func:`load` compiles a :class:`~abte_dsl.bt.tree.Node` tree once into the node classes, refusing what
this runtime cannot run, and returns the :class:`Tree` that ticks them.

A :class:`Loader` compiles many trees against one leaves mapping and palette, as the GE's fitness does
for every new phenotype. It checks the leaves once and remembers, per tag, the model and the checks that
depend on the tag alone; a later node with that tag only has its child count and attributes checked.
The first node of a tag always takes every check, so a bad tree fails with the same message either way.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import partial
from math import inf

from ..bt.convert import to_bool
from ..bt.nodes import BUILTINS, NodeModel, Palette
from ..bt.tree import Node, Path
from ..bt.load_rules import Lint
from ..bt.xml import Document, check_children
from ..errors import AbteError, did_you_mean
from .actions import Code, _Script, _ScriptCondition, _SetBlackboard, _UnsetBlackboard
from .blackboard import Blackboard, _blackboard_key, _port
from .conditions import POST, PRE, condition
from .controls import (
    _AsyncFallback,
    _AsyncSequence,
    _Fallback,
    _IfThenElse,
    _Parallel,
    _ParallelAll,
    _ReactiveFallback,
    _ReactiveSequence,
    _Sequence,
    _SequenceWithMemory,
    _WhileDoElse,
)
from .decorators import (
    _Force,
    _Inverter,
    _KeepRunningUntilFailure,
    _Precondition,
    _Repeat,
    _Retry,
    _RunOnce,
    _SubTree,
)
from .entries import LOOP_ITEMS, _EntryUpdated, _Loop, _Switch, _WasEntryUpdated
from .leaves import (
    Leaf,
    PerNode,
    SimpleDecorator,
    _Constant,
    check_leaves,
    decorator_maker,
    leaf_maker,
)
from .status import _STATUS, FAILURE, RUNNING, SKIPPED, SUCCESS, Status, TickError, _Throwing, _Wake, _Wrapper
from .timed import Clock, _Delay, _Sleep, _Timeout
from .tree import Layout, Tree


OnTick = Callable[[Path, Node, Status], None]


class _Traced(_Wrapper):
    """Wraps a compiled node to report each tick; only built when ``on_tick`` is given, so an untraced
    tree pays nothing for the feature."""

    __slots__ = ("path", "node", "hook")

    def __init__(self, inner, path: Path, node: Node, hook: OnTick):
        self.inner, self.path, self.node, self.hook = inner, path, node, hook

    def tick(self) -> int:
        s = self.inner.tick()
        self.hook(self.path, self.node, _STATUS[s])
        return s


# ------------------------------------------------------------------------------------------ compiling

@dataclass(frozen=True, slots=True)
class _Kind:
    """What a tag's first node established: its model, its allowed child counts, and for nodes that need
    no ports, board or wake-up signal, ``make`` that builds one: ``make(node)`` for a leaf (``leaf``),
    ``make(node, kids)`` otherwise."""

    model: NodeModel
    least: int
    most: float
    leaf: bool
    make: Callable | None


@dataclass(frozen=True)
class _Build:
    """What compiling one tree needs; ``nodes`` collects every compiled node, parents first; ``kinds``
    outlives the tree when a :class:`Loader` passes its own."""

    leaves: Mapping[str, Leaf]
    palette: Palette
    trees: Mapping[str, Node]
    on_tick: OnTick | None
    kinds: dict[str, _Kind] = field(default_factory=dict)
    enums: Mapping[str, int] = field(default_factory=dict)
    clock: Clock = time.monotonic
    wake: _Wake = field(default_factory=_Wake)
    nodes: list = field(default_factory=list)
    subtree_models: Mapping[str, NodeModel] = field(default_factory=dict)
    like_btcpp: bool = False
    watched: bool = False  # no node fused with its precondition: :mod:`.observe` sees each status change
    boards: list = field(default_factory=list)


def _controls(node: Node, kids: list, board: Blackboard, b: _Build):
    model = b.palette[node.tag]
    tag = node.tag
    if tag == "Parallel":
        return _Parallel(node, kids, _port(node, model, "success_count", board, b.like_btcpp),
                         _port(node, model, "failure_count", board, b.like_btcpp))
    if tag == "ParallelAll":
        return _ParallelAll(node, kids, _port(node, model, "max_failures", board, b.like_btcpp))
    if tag in _YIELDING:
        return _YIELDING[tag](node, kids, b.wake)
    if tag.startswith("Switch"):
        return _Switch(node, kids, board, b.enums)
    return _SIMPLE_CONTROLS[tag](node, kids)


def _decorators(node: Node, child, board: Blackboard, b: _Build):
    model = b.palette[node.tag]
    tag = node.tag
    if tag == "Repeat":
        return _Repeat(node, child, _port(node, model, "num_cycles", board, b.like_btcpp), b.wake)
    if tag == "RetryUntilSuccessful":
        return _Retry(node, child, _port(node, model, "num_attempts", board, b.like_btcpp), b.wake)
    if tag == "RunOnce":
        return _RunOnce(node, child, _port(node, model, "then_skip", board, b.like_btcpp))
    if tag == "Precondition":
        return _Precondition(node, child, Code(node, "if", node.get("if", ""), board, b.enums),
                             _port(node, model, "else", board, b.like_btcpp))
    if tag in ("ForceSuccess", "ForceFailure"):
        return _Force(node, child, SUCCESS if tag == "ForceSuccess" else FAILURE)
    if tag in _WAITING:
        name = "msec" if tag == "Timeout" else "delay_msec"
        return _WAITING[tag](node, child, _port(node, model, name, board, b.like_btcpp), b.clock, b.wake)
    if tag in LOOP_ITEMS:
        return _Loop(node, child, board)
    if tag in _UPDATED:
        return _EntryUpdated(node, child, board, _UPDATED[tag])
    return _SIMPLE_DECORATORS[tag](node, child)


def _actions(node: Node, board: Blackboard, b: _Build):
    tag = node.tag
    if tag in ("Script", "ScriptCondition"):
        cls = _Script if tag == "Script" else _ScriptCondition
        return cls(node, Code(node, "code", node.get("code", ""), board, b.enums))
    if tag == "Sleep":
        return _Sleep(node, _port(node, b.palette[tag], "msec", board, b.like_btcpp), b.clock, b.wake)
    return _BOARD_ACTIONS[tag](node, board)


_BOARD_ACTIONS = {"SetBlackboard": _SetBlackboard, "UnsetBlackboard": _UnsetBlackboard,
                  "WasEntryUpdated": _WasEntryUpdated}
_YIELDING = {"SequenceWithMemory": _SequenceWithMemory, "AsyncSequence": _AsyncSequence,
             "AsyncFallback": _AsyncFallback}
_WAITING = {"Timeout": _Timeout, "Delay": _Delay}
_UPDATED = {"SkipUnlessUpdated": SKIPPED, "WaitValueUpdate": RUNNING}
_SIMPLE_CONTROLS = {"Sequence": _Sequence, "Fallback": _Fallback, "ReactiveSequence": _ReactiveSequence,
                    "ReactiveFallback": _ReactiveFallback, "IfThenElse": _IfThenElse,
                    "WhileDoElse": _WhileDoElse}
_SIMPLE_DECORATORS = {"Inverter": _Inverter, "KeepRunningUntilFailure": _KeepRunningUntilFailure}
CONTROLS = frozenset({*_SIMPLE_CONTROLS, *_YIELDING, "Parallel", "ParallelAll",
                      *(f"Switch{n}" for n in range(2, 7))})
DECORATORS = frozenset({*_SIMPLE_DECORATORS, *_WAITING, *LOOP_ITEMS, *_UPDATED, "Repeat", "RetryUntilSuccessful",
                        "RunOnce", "ForceSuccess", "ForceFailure", "Precondition"})
CONSTANTS = {"AlwaysSuccess": SUCCESS, "AlwaysFailure": FAILURE}
ACTIONS = frozenset({*_BOARD_ACTIONS, "Script", "ScriptCondition", "Sleep"})
SUPPORTED = frozenset({*CONTROLS, *DECORATORS, *CONSTANTS, *ACTIONS, "SubTree"})
# BT.CPP's pre- and post-condition attributes, in the order it tries them.
SCRIPT_ATTRIBUTES = (*PRE, *POST)


def _compile(node: Node, path: Path, board: Blackboard, b: _Build):
    kind = b.kinds.get(node.tag)
    children = node.children
    if kind is None or node.attrs or not kind.least <= len(children) <= kind.most:
        try:
            kind = _kind(node, b)
        except Lint as lint:
            if not b.like_btcpp:
                raise
            return _failing(node, lint, path, board, b)
    nodes = b.nodes
    slot = len(nodes)
    nodes.append(None)
    if kind.make is None:
        built = _build(node, kind.model, path, board, b)
        if node.attrs:
            built = _conditioned(built, node, board, b)
    elif kind.leaf:
        built = kind.make(node) if not node.attrs else _conditioned(kind.make(node), node, board, b)
    elif b.on_tick is None:
        kids = []
        for c in children:  # a loop, not a comprehension: this is the GE's compile path
            kids.append(_compile(c, path, board, b))
        built = kind.make(node, kids)
    else:
        built = kind.make(node, [_compile(c, path + (i,), board, b) for i, c in enumerate(children)])
    if node.attrs and kind.make is not None and not kind.leaf:
        built = _conditioned(built, node, board, b)
    nodes[slot] = built
    return built if b.on_tick is None else _Traced(built, path, node, b.on_tick)


def _failing(node: Node, lint: Lint, path: Path, board: Blackboard, b: _Build):
    """A node that BT.CPP builds and that throws when first ticked (``lint`` says why), with its children
    built as BT.CPP builds them (their uids follow)."""
    slot = len(b.nodes)
    b.nodes.append(None)
    kids = [_compile(c, path + (i,), board, b) for i, c in enumerate(node.children)]
    b.nodes[slot] = built = _Throwing(node, kids, TickError(lint.message, lint.pos, lint.hint, lint.btcpp))
    return built


def _conditioned(built, node: Node, board: Blackboard, b: _Build):
    """``built`` wrapped with its pre/post-condition scripts, if it has any (most nodes have none)."""
    scripts = {k: Code(node, k, v, board, b.enums) for k, v in node.attrs if k in SCRIPT_ATTRIBUTES}
    return condition(built, scripts, fuse=not b.watched) if scripts else built


def _declare_ports(node: Node, model: NodeModel, board: Blackboard) -> None:
    """BT.CPP creates an empty entry, typed as the port, for every ``{key}`` port when it builds the tree."""
    for port in model.ports:
        raw = node.get(port.name)
        key = _blackboard_key(raw) if raw is not None and raw[:1] == "{" and raw[-1:] == "}" else None
        if key is not None and key != "=":
            board.declare(key, None if port.type in (None, "BT::AnyTypeAllowed", "BT::Any") else port.type)


def _build(node: Node, model: NodeModel, path: Path, board: Blackboard, b: _Build):
    """A node that needs its ports, board or the wake-up signal."""
    if model.kind == "SubTree":
        return _SubTree(node, _subtree(node, path, board, b))
    _declare_ports(node, model, board)
    if model.is_leaf:
        return _actions(node, board, b)
    kids = [_compile(c, path + (i,), board, b) for i, c in enumerate(node.children)]
    return _controls(node, kids, board, b) if model.kind == "Control" else _decorators(node, kids[0], board, b)


def _kind(node: Node, b: _Build) -> _Kind:
    """Every check of ``node`` (:func:`_model`); the first time its tag is seen, the tag's :class:`_Kind`."""
    model = _model(node, b)
    kind = b.kinds.get(node.tag)
    if kind is None:
        least, most = model.children_range
        leaf = model.is_leaf or node.tag in CONSTANTS
        most = 0 if model.is_leaf else inf if most is None else most
        kind = b.kinds[node.tag] = _Kind(model, least, most, leaf, _maker(node.tag, model, b.leaves))
    return kind


def _maker(tag: str, model: NodeModel, leaves: Mapping[str, Leaf]) -> Callable | None:
    """The ``make`` of :class:`_Kind`, for the nodes built from the node and its children alone."""
    if model.kind == "SubTree":
        return None
    if tag in CONSTANTS:
        return partial(_Constant, value=CONSTANTS[tag])
    if tag in ACTIONS:
        return None
    if not model.builtin:
        return leaf_maker(leaves[tag]) if model.is_leaf else decorator_maker(leaves[tag])
    if tag in _SIMPLE_CONTROLS:
        return _SIMPLE_CONTROLS[tag]
    if tag in _SIMPLE_DECORATORS:
        cls = _SIMPLE_DECORATORS[tag]
        return lambda node, kids: cls(node, kids[0])
    if tag in ("ForceSuccess", "ForceFailure"):
        value = SUCCESS if tag == "ForceSuccess" else FAILURE
        return lambda node, kids: _Force(node, kids[0], value)
    return None


def _model(node: Node, b: _Build) -> NodeModel:
    """The node's model, after refusing what this runtime cannot run."""
    if node.tag in b.leaves and node.tag not in BUILTINS:
        model = b.palette.get(node.tag) or NodeModel(node.tag, "Action")
    else:
        model = b.palette.require(node.tag, node.pos)
    check_children(node, model)
    if model.builtin and node.tag not in SUPPORTED:
        raise AbteError(f"<{node.tag}> cannot run in the Python runtime", node.pos,
                        "use --runtime btcpp to run it with BehaviorTree.CPP")
    if not model.builtin and not model.is_leaf and not _decorator_bound(model, b.leaves.get(node.tag)):
        raise AbteError(f"custom {model.kind.lower()} <{node.tag}> cannot run in the Python runtime", node.pos,
                        "only leaves and SimpleDecorator-bound decorators can be bound to Python")
    if not model.builtin and node.tag not in b.leaves:
        raise AbteError(f"leaf <{node.tag}> has no implementation", node.pos,
                        did_you_mean(node.tag, b.leaves, lambda s: f"<{s}>")
                        or f"bind '{node.tag}' in the leaves mapping")
    return model


def _decorator_bound(model: NodeModel, impl) -> bool:
    return model.kind == "Decorator" and isinstance(impl, (SimpleDecorator, PerNode))


def _subtree(node: Node, path: Path, parent: Blackboard, b: _Build):
    """The SubTree's tree compiled against a new board: ``{key}`` attributes remap to the parent's
    keys, other attributes are set as literal strings, ``_autoremap`` shares every public key."""
    tree_id = node.get("ID")
    if tree_id not in b.trees:
        raise AbteError(f"<SubTree ID=\"{tree_id}\"> names no tree", node.pos,
                        did_you_mean(tree_id, b.trees) or "load a Document that defines it",
                        f"Can't find a tree with name: {tree_id}")
    remap, literals = {}, {}
    auto = to_bool(node.get("_autoremap", "false"))
    for key, value in _remapping(node, b.subtree_models.get(tree_id), auto).items():
        target = _blackboard_key(value)
        if target is None:
            literals[key] = value
        else:
            remap[key] = key if target == "=" else target
    board = Blackboard(parent, remap, auto, literals)
    b.boards.append(board)
    return _compile(b.trees[tree_id], path + (0,), board, b)


def _remapping(node: Node, model: NodeModel | None, auto: bool) -> dict[str, str]:
    """The SubTree's port remapping: its attributes, then (unless ``_autoremap``) the default of each port
    of its tree's model it leaves out; a port of the model without a default must be remapped
    (``recursivelyCreateSubtree``)."""
    ports = dict(node.ports)
    for port in model.ports if model is not None and not auto else ():
        if port.name in ports:
            continue
        if not port.default:
            tree_id = node.get("ID")
            raise AbteError(f"<SubTree ID=\"{tree_id}\"> does not remap '{port.name}'", node.pos,
                            f"the model of '{tree_id}' declares the port without a default; add {port.name}=\"...\"",
                            f"In the <TreeNodesModel> the <Subtree ID=\"{tree_id}\"> is defining a mandatory port "
                            f"called [{port.name}], but you are not remapping it")
        ports[port.name] = port.default
    return ports


class Loader:
    """``Loader(leaves, palette).load(node)``: :func:`load` for many trees bound to the same leaves and
    palette, with the leaves checked once and each tag's model looked up and checked once."""

    __slots__ = ("leaves", "palette", "on_tick", "clock", "_kinds")

    def __init__(self, leaves: Mapping[str, Leaf], palette: Palette = BUILTINS, on_tick: OnTick | None = None,
                 clock: Clock = time.monotonic):
        check_leaves(leaves)
        self.leaves, self.palette, self.on_tick, self.clock = leaves, palette, on_tick, clock
        self._kinds: dict[str, _Kind] = {}

    def load(self, root: Node, trees: Mapping[str, Node] | None = None) -> Tree:
        """Compile ``root``; ``trees`` are the trees its SubTrees may name."""
        build = _Build(self.leaves, self.palette, trees or {}, self.on_tick, self._kinds, clock=self.clock)
        return _tree(root, build)


def load(tree: Document | Node, leaves: Mapping[str, Leaf], palette: Palette = BUILTINS,
         tree_id: str | None = None, on_tick: OnTick | None = None, clock: Clock = time.monotonic,
         enums: Mapping[str, int] | None = None, blackboard: Blackboard | None = None,
         like_btcpp: bool = False, watched: bool = False) -> Tree:
    """Compile ``tree`` (a document's main tree, or ``tree_id``) with ``leaves`` bound by name.

    Every custom leaf must be bound; a node this runtime cannot run is an :class:`AbteError` here, with
    its position. ``on_tick(path, node, status)`` is called after every node's tick; paths are child
    indices from the tree's root, and a SubTree's tree hangs below its ``<SubTree>`` as child 0.
    ``clock`` gives the time in seconds to Sleep, Timeout and Delay (the simulation's clock in the
    world); ``enums`` are the names scripts may use for integers (BT.CPP's ``registerScriptingEnum``);
    ``blackboard`` is the root board to use (default: a new one). ``like_btcpp`` builds, as BT.CPP does,
    the nodes it would refuse only when they first tick (a :class:`~abte_dsl.bt.load_rules.Lint`: an
    IfThenElse with one child, a Repeat without ``num_cycles``), which then raise :class:`TickError`.
    ``watched`` compiles every node so that :class:`~.observe.Watch` sees each change of its status (no
    leaf fused with its precondition)."""
    check_leaves(leaves)
    models = {}
    if isinstance(tree, Document):
        trees, models = palette.trees | tree.all_trees(), tree.subtree_models()
        root, palette = tree.tree(tree_id), tree.palette(palette)
    else:
        trees, root = palette.trees, tree
    build = _Build(leaves, palette, trees, on_tick, enums=dict(enums or {}), clock=clock, subtree_models=models,
                   like_btcpp=like_btcpp, watched=watched)
    return _tree(root, build, blackboard)


def _tree(root: Node, b: _Build, board: Blackboard | None = None) -> Tree:
    board = Blackboard() if board is None else board
    compiled = _compile(root, (), board, b)
    return Tree(compiled, board, b.nodes, b.wake, Layout(root, b.trees, b.palette, (board, *b.boards)))
