"""The Python runtime against the real BehaviorTree.CPP 4.8: random trees, scripted leaves, same trace.

Hypothesis builds trees from the built-ins the runtime implements, with port-free leaves L0, L1, … that
each return a scripted cycle of SUCCESS/FAILURE/RUNNING and log every call. Both runtimes tick the tree,
halt it, and tick it again; the root status per tick and the exact order of leaf calls and halts must
be equal. Trees that make BT.CPP throw (a skipped IfThenElse/WhileDoElse condition) must make ours raise
at the same point.

Some trees never settle inside one ``tickOnce`` in BT.CPP (two Repeats in a ReactiveSequence halting
each other while yielding with the wake-up signal): a leaf called more than ``BUDGET`` times in one tick
returns IDLE, which both runtimes reject with an exception, so such a tree ends the same way in both.
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from abte_dsl import runtime
from abte_dsl.bt.nodes import BUILTINS, NodeModel
from abte_dsl.bt.tree import Node
from abte_dsl.bt.xml import Document, document, parse_tree, to_xml
from abte_dsl.errors import AbteError
from abte_dsl.runtime import StatefulLeaf, Status, btcpp

pytest.importorskip("behaviortreepy")

TICKS = 6
BUDGET = 60
CODES = {"S": Status.SUCCESS, "F": Status.FAILURE, "R": Status.RUNNING}

# ---------------------------------------------------------------------------------------- generating

LEAF = Node("Leaf")
SEQUENCES = ("Sequence", "SequenceWithMemory", "ReactiveSequence", "Fallback", "ReactiveFallback")
PLAIN_DECORATORS = ("Inverter", "ForceSuccess", "ForceFailure", "KeepRunningUntilFailure")


MAX_DEPTH = 4
KINDS = ("leaf", "sequence", "parallel", "parallel_all", "branch", "decorator", "repeat", "retry",
         "run_once", "subtree")


@st.composite
def shapes(draw, depth: int = 0) -> Node:
    """A random tree, bushier near the root: the chance of a leaf grows with depth."""
    if depth >= MAX_DEPTH or draw(st.integers(0, 9)) >= 9 - 2 * depth:
        return draw(st.sampled_from((LEAF, LEAF, LEAF, LEAF, Node("AlwaysSuccess"), Node("AlwaysFailure"))))
    kind = draw(st.sampled_from(KINDS[1:]))
    kids = lambda least, most: tuple(draw(st.lists(shapes(depth + 1), min_size=least, max_size=most)))
    if kind == "sequence":
        return Node(draw(st.sampled_from(SEQUENCES)), (), kids(1, 4))
    if kind in ("parallel", "parallel_all"):
        children = kids(1, 4)
        count = lambda: str(draw(st.integers(-(len(children) + 1), len(children))))  # 0..n, or from the end
        attrs = ({"success_count": count(), "failure_count": count()} if kind == "parallel"
                 else {"max_failures": count()})
        return Node("Parallel" if kind == "parallel" else "ParallelAll", attrs, children)
    if kind == "branch":
        return Node(draw(st.sampled_from(("IfThenElse", "WhileDoElse"))), (), kids(2, 3))
    # Counts stay finite and small: -1 over an always-succeeding leaf never settles in BT.CPP.
    attrs = {"repeat": lambda: {"num_cycles": str(draw(st.integers(0, 3)))},
             "retry": lambda: {"num_attempts": str(draw(st.integers(0, 3)))},
             "run_once": lambda: {"then_skip": draw(st.sampled_from(("true", "false")))},
             "subtree": lambda: {"_autoremap": draw(st.sampled_from(("true", "false")))},
             "decorator": lambda: {}}[kind]()
    tag = {"repeat": "Repeat", "retry": "RetryUntilSuccessful", "run_once": "RunOnce", "subtree": "SubTree",
           "decorator": None}[kind] or draw(st.sampled_from(PLAIN_DECORATORS))
    return Node(tag, attrs, kids(1, 1))


def _name_leaves(shape: Node, counter: list[int]) -> Node:
    if shape.tag == "Leaf":
        counter[0] += 1
        return Node(f"L{counter[0] - 1}")
    return Node(shape.tag, shape.attrs, tuple(_name_leaves(c, counter) for c in shape.children))


def _split_subtrees(node: Node, trees: list[Node]) -> Node:
    """Generated ``<SubTree>`` nodes carry their tree as a child; move it to its own ``<BehaviorTree>``."""
    kids = tuple(_split_subtrees(c, trees) for c in node.children)
    if node.tag != "SubTree":
        return Node(node.tag, node.attrs, kids)
    tree_id = f"Sub{len(trees)}"
    trees.append(Node("BehaviorTree", {"ID": tree_id}, kids))
    return Node("SubTree", {"ID": tree_id, **dict(node.attrs)})


def _document(shape: Node) -> tuple[Document, int]:
    counter = [0]
    named = _name_leaves(shape, counter)
    subtrees: list[Node] = []
    root = _split_subtrees(named, subtrees)
    main = Node("BehaviorTree", {"ID": "MainTree"}, (root,))
    return Document((main, *subtrees), "MainTree"), counter[0]


SCRIPT = st.text("SFR", min_size=1, max_size=4)

# ---------------------------------------------------------------------------------------- running


class Script:
    """Scripted leaves that log every call to one shared list; ``BUDGET`` calls per tick at most."""

    def __init__(self, scripts: list[str]):
        self.scripts = scripts
        self.log: list[str] = []
        self.calls = 0

    def leaves(self, count: int) -> dict[str, StatefulLeaf]:
        return {f"L{i}": self._leaf(i) for i in range(count)}

    def _leaf(self, i: int) -> StatefulLeaf:
        name, script, step = f"L{i}", self.scripts[i], [0]

        def call(kind: str):
            def fn():
                self.calls += 1
                if self.calls > BUDGET:
                    return Status.IDLE  # both runtimes throw on this: ends a tree that never settles
                code = script[step[0] % len(script)]
                step[0] += 1
                self.log.append(f"{kind}:{name}:{code}")
                return CODES[code]
            return fn

        return StatefulLeaf(call("start"), call("running"), lambda: self.log.append(f"halt:{name}"))


def trace(load, doc: Document, count: int, scripts: list[str]) -> list:
    """(what happened, leaf calls) for each of TICKS ticks, a halt and two more ticks."""
    script = Script(scripts)
    tree = load(doc, script.leaves(count))
    steps = [*(["tick"] * TICKS), "halt", "tick", "tick"]
    events = []
    for step in steps:
        script.log, script.calls = [], 0
        try:
            result = tree.tick_once() if step == "tick" else tree.halt()
        except AbteError:
            events.append(("raised", list(script.log)))
            break
        # a copy: BT.CPP halts the tree again when it is destroyed, after the last step
        events.append((None if result is None else Status(result).name, list(script.log)))
    return events


@settings(max_examples=1500, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(shapes(), st.data())
def test_same_trace_as_btcpp(shape, data):
    doc, count = _document(shape)
    scripts = data.draw(st.lists(SCRIPT, min_size=count, max_size=count), label="scripts")
    ours = trace(runtime.load, doc, count, scripts)
    theirs = trace(btcpp.load, doc, count, scripts)
    assert ours == theirs, to_xml(doc)


def test_generated_documents_are_valid_bt_cpp_files():
    """The generator's trees pass our own checker, so the comparison runs on legal files."""
    palette = BUILTINS | [NodeModel(f"L{i}", "Action") for i in range(8)]
    doc, _ = _document(Node("Sequence", (), (LEAF, Node("SubTree", {"_autoremap": "true"}, (LEAF,)))))
    assert parse_tree(to_xml(doc, palette), palette=palette).trees == doc.trees


def test_never_settling_tree_raises_in_both():
    """Two Repeats in a ReactiveSequence halt each other while yielding: BT.CPP never returns from
    tickOnce, ours gives up with an error after MAX_SETTLE re-ticks; with the leaf budget both raise."""
    tree = Node("ReactiveSequence", (), (Node("Repeat", {"num_cycles": "2"}, (Node("L0"),)),
                                         Node("Repeat", {"num_cycles": "2"}, (Node("L1"),))))
    doc = document(tree)
    ours, theirs = (trace(load, doc, 2, ["S"] * 8) for load in (runtime.load, btcpp.load))
    assert ours == theirs and ours[0][0] == "raised"


# ---------------------------------------------------------------------------------------- the tables hold in BT.CPP

from test_runtime import PALETTE, SEMANTICS, SUBTREES  # noqa: E402
from test_runtime import Script as TableScript
from test_runtime import doc as table_doc
from test_runtime import trace as table_trace  # noqa: E402


@pytest.mark.parametrize("body, scripts, expected", [row[1:] for row in SEMANTICS],
                         ids=[row[0] for row in SEMANTICS])
def test_semantics_table_holds_in_btcpp(body, scripts, expected):
    script = TableScript(scripts)
    tree = btcpp.load(table_doc(body), script.leaves, PALETTE)
    assert table_trace(tree, script, len(expected)) == expected


@pytest.mark.parametrize("body, subtrees, calls", [(r[1], r[2], r[4]) for r in SUBTREES if not r[3]],
                         ids=[r[0] for r in SUBTREES if not r[3]])
def test_subtree_literals_and_remapping_hold_in_btcpp(body, subtrees, calls):
    script = TableScript({"A": "S"})
    tree = btcpp.load(table_doc(body, *subtrees), script.leaves, PALETTE)
    assert tree.tick_once() is Status.SUCCESS and script.log == ["AS"] * calls


# ---------------------------------------------------------------------------------------- the bridge

def test_bridge_binds_by_palette_kind():
    """A Condition, a plain Action and a StatefulLeaf, each registered the way BT.CPP wants it."""
    calls = []
    leaves = {"Q": lambda: calls.append("Q") or Status.SUCCESS, "A": lambda: calls.append("A") or Status.SUCCESS,
              "B": StatefulLeaf(lambda: calls.append("B") or Status.RUNNING, lambda: Status.SUCCESS)}
    tree = btcpp.load(table_doc("<Sequence><Q/><A/><B/></Sequence>"), leaves, PALETTE)
    assert [tree.tick_once(), tree.tick_once()] == [Status.RUNNING, Status.SUCCESS]
    assert calls == ["Q", "A", "B"]


def test_bridge_halt_reaches_running_leaves():
    halted = []
    leaf = StatefulLeaf(lambda: Status.RUNNING, lambda: Status.RUNNING, lambda: halted.append(1))
    tree = btcpp.load(Node("Sequence", (), (Node("A"),)), {"A": leaf})
    tree.tick_once()
    tree.halt()
    assert halted == [1]


def test_bridge_keeps_its_factory_alive():
    import gc

    tree = btcpp.load(Node("Sequence", (), (Node("A"),)), {"A": lambda: Status.SUCCESS})
    gc.collect()
    assert tree.tick_once() is Status.SUCCESS and tree.factory is not None


def test_bridge_picks_a_tree_by_id():
    tree = btcpp.load(table_doc("<AlwaysSuccess/>", "Other <AlwaysFailure/>"), {}, PALETTE, tree_id="Other")
    assert tree.tick_once() is Status.FAILURE


def test_bridge_reraises_leaf_exceptions():
    def boom():
        raise ValueError("boom")
    tree = btcpp.load(Node("Sequence", (), (Node("A"),)), {"A": boom})
    with pytest.raises(ValueError, match="boom"):
        tree.tick_once()


@pytest.mark.parametrize("leaf, message", [
    (lambda: Status.RUNNING, "SyncActionNode MUST never return RUNNING"),  # sync actions cannot run in BT.CPP
    (lambda: None, "leaf returned None"),
])
def test_bridge_tick_errors(leaf, message):
    tree = btcpp.load(Node("Sequence", (), (Node("A"),)), {"A": leaf})
    with pytest.raises(AbteError, match=message):
        tree.tick_once()


def test_bridge_without_bindings(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "behaviortreepy", None)
    with pytest.raises(AbteError, match=r"pip install .abte_dsl\[btcpp\]."):
        btcpp.load(Node("AlwaysSuccess"), {})
