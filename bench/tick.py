"""Ticks per second of abte_dsl's runtime against BehaviorTree.CPP (behaviortreepy) and py_trees.

The same trees run in all three: a 15-node and a 200-node tree laid out as a heap (node k's parent is
(k - 1) // 3), controls cycling Sequence, Fallback, ReactiveSequence, ReactiveFallback (py_trees:
memory=True for the first two, memory=False for the reactive ones), and Python leaves that each cycle
deterministically through SUCCESS, SUCCESS, FAILURE, RUNNING, SUCCESS from their own offset. Leaves are
stateful in BT.CPP (its synchronous actions may not return RUNNING) and both stateful and plain callables
in ours. Figures are best of ``--repeat`` runs; ratios are against this run's own baselines.

    python bench/tick.py [--ticks 20000] [--repeat 3] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import itertools
import pstats
import time

from abte_dsl import runtime
from abte_dsl.bt.tree import Node
from abte_dsl.bt.xml import document, to_xml
from abte_dsl.runtime import StatefulLeaf, Status

CONTROLS = ("Sequence", "Fallback", "ReactiveSequence", "ReactiveFallback")
PATTERN = ("SUCCESS", "SUCCESS", "FAILURE", "RUNNING", "SUCCESS")
FANOUT = 3


def heap_tree(size: int) -> Node:
    """``size`` nodes; node k has children 3k+1..3k+3 (those below ``size``), so inner nodes are controls."""
    def build(k: int) -> Node:
        kids = [build(c) for c in range(FANOUT * k + 1, min(FANOUT * k + FANOUT + 1, size))]
        return Node(CONTROLS[k % len(CONTROLS)], (), tuple(kids)) if kids else Node(f"L{k}")
    return build(0)


def leaf_names(tree: Node) -> list[str]:
    return [n.tag for n in tree.walk() if not n.children and n.tag.startswith("L")]


def pattern(name: str, values) -> itertools.cycle:
    offset = int(name[1:]) % len(PATTERN)
    return itertools.cycle([values[p] for p in PATTERN[offset:] + PATTERN[:offset]])


# ------------------------------------------------------------------------------------------ runners

def ours(tree: Node, stateful: bool):
    values = {s.name: s for s in Status}
    leaves = {}
    for name in leaf_names(tree):
        step = pattern(name, values).__next__
        leaves[name] = StatefulLeaf(step, step) if stateful else step
    return _keep(runtime.load(tree, leaves).tick_once)


def btcpp(tree: Node):
    import behaviortreepy as bt

    factory = bt.BehaviorTreeFactory()
    values = {s.name: getattr(bt.NodeStatus, s.name) for s in Status}
    for name in leaf_names(tree):
        step = pattern(name, values).__next__
        callback = lambda _node, step=step: step()  # noqa: E731 - BT.CPP passes the TreeNode
        factory.register_simple_stateful_action(name, callback, callback)
    created = factory.create_tree_from_text(to_xml(document(tree)))
    return _keep(created.tick_once, factory, created)


def _keep(tick, *alive):
    """``tick`` with the objects it needs kept alive (BT.CPP's factory must outlive its tree); the one
    extra call is measured too, and is the same for every runner."""
    def run():
        return tick()
    run.alive = alive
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

def rate(tick, ticks: int, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(ticks):
            tick()
        best = min(best, time.perf_counter() - start)
    return ticks / best


def bench(size: int, ticks: int, repeat: int) -> dict[str, float]:
    tree = heap_tree(size)
    runners = {"abte (StatefulLeaf)": lambda: ours(tree, True), "abte (callables)": lambda: ours(tree, False),
               "behaviortreepy": lambda: btcpp(tree), "py_trees": lambda: pytrees(tree)}
    figures = {}
    for label, make in runners.items():
        try:
            tick = make()
        except ImportError:
            continue
        figures[label] = rate(tick, ticks, repeat)
    return figures


def report(size: int, figures: dict[str, float]) -> None:
    print(f"\n{size}-node tree, ticks per second:")
    for label, value in figures.items():
        ratios = [f"{value / figures[b]:5.1f}x {b}" for b in ("behaviortreepy", "py_trees")
                  if b in figures and b != label and label.startswith("abte")]
        print(f"  {label:20s} {value:12,.0f}   " + "   ".join(ratios))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=20_000, help="ticks of the 15-node tree (200-node: a tenth)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--profile", action="store_true", help="cProfile our runtime on the 200-node tree")
    args = parser.parse_args()
    if args.profile:
        tick = ours(heap_tree(200), True)
        cProfile.runctx("for _ in range(2000): tick()", {"tick": tick}, {}, "/tmp/abte_tick.prof")
        pstats.Stats("/tmp/abte_tick.prof").sort_stats("tottime").print_stats(12)
        return
    for size, ticks in ((15, args.ticks), (200, max(args.ticks // 10, 1))):
        report(size, bench(size, ticks, args.repeat))


if __name__ == "__main__":
    main()
