"""Ticks per second of abte_dsl's runtime against BehaviorTree.CPP (behaviortreepy) and py_trees.

The same trees run in all three: a 15-node and a 200-node tree laid out as a heap (node k's parent is
(k - 1) // 3), controls cycling Sequence, Fallback, ReactiveSequence, ReactiveFallback (py_trees:
memory=True for the first two, memory=False for the reactive ones), and Python leaves that each cycle
deterministically through SUCCESS, SUCCESS, FAILURE, RUNNING, SUCCESS from their own offset. Leaves are
stateful in BT.CPP (its synchronous actions may not return RUNNING) and both stateful and plain callables
in ours. A third tree is the 15-node one with scripts: a Script sets up the board once (under a RunOnce),
every leaf has a ``_skipIf`` on a counter, the root's ``_post`` advances the counter and the controls count
their failures in ``_onFailure``.

BT.CPP is ticked with ``tick_exactly_once``: its ``tick_once`` waits on the wake-up signal after every
RUNNING root (about 85 us each), which these trees never raise, so the two give the same statuses. Before
any figure is printed, each runtime ticks a fresh copy of each tree and the root statuses, the calls of
every leaf and the blackboard's entries must be equal to BT.CPP's (py_trees has its own semantics, so it
is timed but never compared, and no ratio is printed against it).

Times are CPU time (``time.process_time``: BT.CPP runs in this process, on this thread), so other work on
a loaded machine counts less. Each of ``--repeat`` rounds times every runtime once, one after the other;
a figure is the best round's ticks per second, and a ratio the median over the rounds of that round's
ratio to BT.CPP, so a change of load between rounds moves both sides of a ratio alike.

    python bench/tick.py [--ticks 20000] [--repeat 5] [--profile 15|200|scripted]
"""

from __future__ import annotations

import argparse
import cProfile
import itertools
import pstats
import statistics
import time

from abte_dsl import runtime
from abte_dsl.bt.tree import Node
from abte_dsl.bt.xml import document, to_xml
from abte_dsl.runtime import StatefulLeaf, Status
from abte_dsl.runtime.script import to_text

CONTROLS = ("Sequence", "Fallback", "ReactiveSequence", "ReactiveFallback")
PATTERN = ("SUCCESS", "SUCCESS", "FAILURE", "RUNNING", "SUCCESS")
FANOUT = 3


def heap_tree(size: int) -> Node:
    """``size`` nodes; node k has children 3k+1..3k+3 (those below ``size``), so inner nodes are controls."""
    def build(k: int) -> Node:
        kids = [build(c) for c in range(FANOUT * k + 1, min(FANOUT * k + FANOUT + 1, size))]
        return Node(CONTROLS[k % len(CONTROLS)], (), tuple(kids)) if kids else Node(f"L{k}")
    return build(0)


def scripted_tree(size: int) -> Node:
    """The heap tree with scripts and pre/post conditions (see the module docstring)."""
    def annotate(node: Node, k: int = 0) -> Node:
        if not node.children:
            return Node(node.tag, {"_skipIf": f"k == {int(node.tag[1:]) % len(PATTERN)}"})
        kids = tuple(annotate(c, FANOUT * k + 1 + i) for i, c in enumerate(node.children))
        return Node(node.tag, {"_onFailure": "failures += 1"} if k % 2 else {}, kids)
    root = annotate(heap_tree(size))
    root = Node(root.tag, dict(root.attrs) | {"_post": f"k = k == {len(PATTERN) - 1} ? 0 : k + 1"}, root.children)
    setup = Node("RunOnce", {"then_skip": "true"}, (Node("Script", {"code": "k := 0; failures := 0"}),))
    return Node("Sequence", (), (setup, root))


def leaf_names(tree: Node) -> list[str]:
    return [n.tag for n in tree.walk() if not n.children and n.tag.startswith("L")]


def pattern(name: str, values) -> itertools.cycle:
    offset = int(name[1:]) % len(PATTERN)
    return itertools.cycle([values[p] for p in PATTERN[offset:] + PATTERN[:offset]])


# ------------------------------------------------------------------------------------------ runners

def counted(step, calls: dict, name: str):
    """``step`` that also counts its calls in ``calls[name]`` (only for the work check)."""
    def call(*_node):
        calls[name] += 1
        return step()
    return call


def ours(tree: Node, stateful: bool, calls: dict | None = None):
    values = {s.name: s for s in Status}
    leaves = {}
    for name in leaf_names(tree):
        step = pattern(name, values).__next__
        if calls is not None:
            step = counted(step, calls, name)
        leaves[name] = StatefulLeaf(step, step) if stateful else step
    loaded = runtime.load(tree, leaves)
    board = loaded.blackboard
    return _keep(loaded.tick_once, board=lambda: {k: to_text(board[k]) for k in board.keys()})


def btcpp(tree: Node, calls: dict | None = None):
    import behaviortreepy as bt

    factory = bt.BehaviorTreeFactory()
    values = {s.name: getattr(bt.NodeStatus, s.name) for s in Status}
    for name in leaf_names(tree):
        step = pattern(name, values).__next__
        callback = lambda _node, step=step: step()  # noqa: E731 - BT.CPP passes the TreeNode
        if calls is not None:
            callback = counted(step, calls, name)
        factory.register_simple_stateful_action(name, callback, callback)
    created = factory.create_tree_from_text(to_xml(document(tree)))
    board = created.root_blackboard()
    return _keep(created.tick_exactly_once, factory, created,
                 board=lambda: {k: board.get_string(k) for k in board.get_keys()})


def _keep(tick, *alive, board=None):
    """``tick`` with the objects it needs kept alive (BT.CPP's factory must outlive its tree) and ``board``,
    the blackboard's entries as text, for the work check; the one extra call is measured too, and is the
    same for every runner."""
    def run():
        return tick()
    run.alive, run.board = alive, board
    return run


def pytrees(tree: Node):
    import py_trees

    values = {s.name: getattr(py_trees.common.Status, s.name) for s in Status if s.name in
              ("RUNNING", "SUCCESS", "FAILURE")}

    class Scripted(py_trees.behaviour.Behaviour):
        def __init__(self, name):
            super().__init__(name)
            self.step = pattern(name, values).__next__

        def update(self):
            return self.step()

    def build(node: Node):
        if not node.children:
            return Scripted(node.tag)
        kind = py_trees.composites.Sequence if "Sequence" in node.tag else py_trees.composites.Selector
        return kind(node.tag, memory=not node.tag.startswith("Reactive"), children=[build(c) for c in node.children])

    root = build(tree)
    root.setup_with_descendants()
    return _keep(root.tick_once, root)


# ------------------------------------------------------------------------------------------ measuring

def rate(tick, ticks: int) -> float:
    """Ticks per second of CPU time."""
    start = time.process_time()
    for _ in range(ticks):
        tick()
    return ticks / max(time.process_time() - start, 1e-9)


CHECKED = {"abte (StatefulLeaf)": lambda tree, calls: ours(tree, True, calls),
           "abte (callables)": lambda tree, calls: ours(tree, False, calls),
           "behaviortreepy": lambda tree, calls: btcpp(tree, calls)}


def work(make, tree: Node, ticks: int) -> tuple[list, dict, dict]:
    """The root statuses, per-leaf call counts and final blackboard (as text) of ``ticks`` ticks of a fresh
    copy of ``tree``."""
    calls = dict.fromkeys(leaf_names(tree), 0)
    tick = make(tree, calls)
    return [int(tick()) for _ in range(ticks)], calls, tick.board()


def check_same_work(tree: Node, ticks: int, runners: dict) -> None:
    """Every runtime of ``runners`` must do BT.CPP's work on ``tree``, tick for tick."""
    reference = work(runners["behaviortreepy"], tree, ticks)
    for label, make in runners.items():
        done = work(make, tree, ticks)
        if done != reference:
            raise SystemExit(f"{label} did not do BT.CPP's work on this tree: statuses equal "
                             f"{done[0] == reference[0]}, leaf calls equal {done[1] == reference[1]}, "
                             f"blackboards equal {done[2] == reference[2]}")


def bench(tree: Node, ticks: int, repeat: int, with_pytrees: bool) -> dict[str, list[float]]:
    """Every runner's ticks per second in each of ``repeat`` rounds (the runners take turns in a round)."""
    runners = dict(CHECKED)
    try:
        import behaviortreepy  # noqa: F401
    except ImportError:
        raise SystemExit("behaviortreepy is needed as the baseline: pip install 'abte_dsl[btcpp]'") from None
    check_same_work(tree, min(ticks, 500), runners)
    makers = {label: (lambda make=make: make(tree, None)) for label, make in runners.items()}
    if with_pytrees:
        makers["py_trees (not compared)"] = lambda: pytrees(tree)
    ticking = {}
    for label, make in makers.items():
        try:
            ticking[label] = make()
        except ImportError:
            continue
    rounds = [{label: rate(tick, ticks) for label, tick in ticking.items()} for _ in range(repeat)]
    return {label: [r[label] for r in rounds] for label in ticking}


def report(title: str, figures: dict[str, list[float]]) -> None:
    baseline = figures["behaviortreepy"]
    print(f"\n{title} (the same statuses, leaf calls and blackboard as BT.CPP): ticks per second of CPU "
          f"time, best of {len(baseline)} rounds; ratio to BT.CPP, median of the rounds [lowest, highest]")
    for label, values in figures.items():
        ratio = ""
        if label.startswith("abte"):
            ratios = [ours / theirs for ours, theirs in zip(values, baseline)]
            ratio = f"{statistics.median(ratios):5.2f}x behaviortreepy [{min(ratios):.2f}, {max(ratios):.2f}]"
        print(f"  {label:24s} {max(values):12,.0f}   {ratio}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=20_000, help="ticks of the 15-node tree (200-node: a tenth)")
    parser.add_argument("--repeat", type=int, default=5, help="rounds; each times every runtime once")
    parser.add_argument("--profile", choices=("15", "200", "scripted"), help="cProfile our runtime on a tree")
    args = parser.parse_args()
    if args.profile:
        tick = ours(scripted_tree(15) if args.profile == "scripted" else heap_tree(int(args.profile)), True)
        profile = cProfile.Profile()
        profile.runctx("for _ in range(2000): tick()", {"tick": tick}, {})
        pstats.Stats(profile).sort_stats("tottime").print_stats(12)
        return
    cases = ((f"{size}-node tree", heap_tree(size), ticks, True)
             for size, ticks in ((15, args.ticks), (200, max(args.ticks // 10, 1))))
    for title, tree, ticks, with_pytrees in (*cases, ("15-node tree with scripts and pre/post conditions",
                                                       scripted_tree(15), args.ticks, False)):
        report(title, bench(tree, ticks, args.repeat, with_pytrees))


if __name__ == "__main__":
    main()
