"""Ticks per second of abte_dsl's runtime against BehaviorTree.CPP (behaviortreepy) and py_trees.

The same trees run in all three: a 15-node and a 200-node tree laid out as a heap (node k's parent is
(k - 1) // 3), controls cycling Sequence, Fallback, ReactiveSequence, ReactiveFallback (py_trees:
memory=True for the first two, memory=False for the reactive ones), and Python leaves that each cycle
deterministically through SUCCESS, SUCCESS, FAILURE, RUNNING, SUCCESS from their own offset. Leaves are
stateful in BT.CPP (its synchronous actions may not return RUNNING) and both stateful and plain callables
in ours; on every side a leaf is a Python function that steps its cycle (BT.CPP's receives the node too).
A third tree is the 15-node one with scripts: a Script sets up the board once (under a RunOnce), every
leaf has a ``_skipIf`` on a counter, the root's ``_post`` advances the counter and the controls count their
failures in ``_onFailure``. A fourth is reactive throughout: ReactiveSequences and ReactiveFallbacks over
leaves that stay RUNNING for a few ticks, so that an earlier child's change halts a running one on about
every other tick (the count is printed).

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


def reactive_tree(size: int) -> Node:
    """The heap tree with only reactive controls (ReactiveSequence and ReactiveFallback in turn)."""
    def swap(node: Node, k: int = 0) -> Node:
        if not node.children:
            return node
        kids = tuple(swap(c, FANOUT * k + 1 + i) for i, c in enumerate(node.children))
        return Node(("ReactiveSequence", "ReactiveFallback")[k % 2], (), kids)
    return swap(heap_tree(size))


REACTIVE_PATTERN = ("SUCCESS", "RUNNING", "RUNNING", "FAILURE", "SUCCESS", "RUNNING", "SUCCESS")


def leaf_names(tree: Node) -> list[str]:
    return [n.tag for n in tree.walk() if not n.children and n.tag.startswith("L")]


def pattern(name: str, values, cycle: tuple[str, ...] = PATTERN):
    """Leaf ``name``'s step: a Python function returning the next status of its cycle."""
    offset = int(name[1:]) % len(cycle)
    step = itertools.cycle([values[p] for p in cycle[offset:] + cycle[:offset]]).__next__

    def leaf(*_node):
        return step()
    return leaf


# ------------------------------------------------------------------------------------------ runners

def counted(step, calls: dict, name: str):
    """``step`` that also counts its calls in ``calls[name]`` (only for the work check)."""
    def call(*node):
        calls[name] += 1
        return step(*node)
    return call


def halts(calls: dict | None, name: str):
    """The ``on_halted`` of leaf ``name``: counts halts in ``calls["halts"]`` when counting."""
    if calls is None:
        return lambda *_node: None

    def halted(*_node):
        calls["halts"] += 1
    return halted


def ours(tree: Node, stateful: bool, calls: dict | None = None, cycle: tuple[str, ...] = PATTERN):
    values = {s.name: s for s in Status}
    leaves = {}
    for name in leaf_names(tree):
        step = pattern(name, values, cycle)
        if calls is not None:
            step = counted(step, calls, name)
        leaves[name] = StatefulLeaf(step, step, halts(calls, name)) if stateful else step
    loaded = runtime.load(tree, leaves)
    board = loaded.blackboard
    return _keep(loaded.tick_once, board=lambda: {k: to_text(board[k]) for k in board.keys()})


def btcpp(tree: Node, calls: dict | None = None, cycle: tuple[str, ...] = PATTERN):
    import behaviortreepy as bt

    factory = bt.BehaviorTreeFactory()
    values = {s.name: getattr(bt.NodeStatus, s.name) for s in Status}
    for name in leaf_names(tree):
        step = pattern(name, values, cycle)  # called with the TreeNode BT.CPP passes
        if calls is not None:
            step = counted(step, calls, name)
        factory.register_simple_stateful_action(name, step, step, halts(calls, name))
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
            self.step = pattern(name, values)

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


def runners(cycle: tuple[str, ...], stateful_only: bool) -> dict:
    """The runtimes compared, each ``make(tree, calls)``; plain callables cannot be halted (they never stay
    RUNNING), so a tree whose leaves stay RUNNING runs StatefulLeafs only."""
    found = {"abte (StatefulLeaf)": lambda tree, calls: ours(tree, True, calls, cycle)}
    if not stateful_only:
        found["abte (callables)"] = lambda tree, calls: ours(tree, False, calls, cycle)
    found["behaviortreepy"] = lambda tree, calls: btcpp(tree, calls, cycle)
    return found


def work(make, tree: Node, ticks: int) -> tuple[list, dict, dict]:
    """The root statuses, per-leaf call counts (and halts) and final blackboard (as text) of ``ticks``
    ticks of a fresh copy of ``tree``."""
    calls = dict.fromkeys([*leaf_names(tree), "halts"], 0)
    tick = make(tree, calls)
    statuses = [int(tick()) for _ in range(ticks)]
    return statuses, dict(calls), tick.board()  # counted while the tree lives: BT.CPP halts it as it goes


def check_same_work(tree: Node, ticks: int, runners: dict) -> int:
    """Every runtime of ``runners`` must do BT.CPP's work on ``tree``, tick for tick; the halts in it."""
    reference = work(runners["behaviortreepy"], tree, ticks)
    for label, make in runners.items():
        done = work(make, tree, ticks)
        if "callables" in label:  # plain callables have no on_halted to count
            done[1]["halts"] = reference[1]["halts"]
        if done != reference:
            raise SystemExit(f"{label} did not do BT.CPP's work on this tree: statuses equal "
                             f"{done[0] == reference[0]}, leaf calls and halts equal {done[1] == reference[1]}, "
                             f"blackboards equal {done[2] == reference[2]}")
    return reference[1]["halts"]


def bench(tree: Node, ticks: int, repeat: int, with_pytrees: bool, cycle: tuple[str, ...] = PATTERN,
          stateful_only: bool = False) -> tuple[dict[str, list[float]], int]:
    """Every runner's ticks per second in each of ``repeat`` rounds, and the halts in 500 ticks. The
    runners take turns in a round, in an order reversed from one round to the next, so that neither
    side always runs first (on a warm or a cold cache, before or after the other's garbage)."""
    found = runners(cycle, stateful_only)
    try:
        import behaviortreepy  # noqa: F401
    except ImportError:
        raise SystemExit("behaviortreepy is needed as the baseline: pip install 'abte_dsl[btcpp]'") from None
    halted = check_same_work(tree, 500, found)
    makers = {label: (lambda make=make: make(tree, None)) for label, make in found.items()}
    if with_pytrees:
        makers["py_trees (not compared)"] = lambda: pytrees(tree)
    ticking = {}
    for label, make in makers.items():
        try:
            ticking[label] = make()
        except ImportError:
            continue
    rounds = []
    for k in range(repeat):
        order = list(ticking) if k % 2 == 0 else list(reversed(ticking))
        rounds.append({label: rate(ticking[label], ticks) for label in order})
    return {label: [r[label] for r in rounds] for label in ticking}, halted


def report(title: str, figures: dict[str, list[float]], halted: int) -> None:
    baseline = figures["behaviortreepy"]
    print(f"\n{title} (the same statuses, leaf calls, halts and blackboard as BT.CPP; {halted} halts in 500 "
          f"ticks): ticks per second of CPU time, best of {len(baseline)} rounds; ratio to BT.CPP, median of the "
          "rounds [lowest, highest]")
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
    parser.add_argument("--profile", choices=("15", "200", "scripted", "reactive"),
                        help="cProfile our runtime on a tree")
    args = parser.parse_args()
    if args.profile:
        trees = {"scripted": scripted_tree(15), "reactive": reactive_tree(15)}
        cycle = REACTIVE_PATTERN if args.profile == "reactive" else PATTERN
        tick = ours(trees.get(args.profile) or heap_tree(int(args.profile)), True, cycle=cycle)
        profile = cProfile.Profile()
        profile.runctx("for _ in range(2000): tick()", {"tick": tick}, {})
        pstats.Stats(profile).sort_stats("tottime").print_stats(12)
        return
    cases = [(f"{size}-node tree", heap_tree(size), ticks, True, PATTERN, False)
             for size, ticks in ((15, args.ticks), (200, max(args.ticks // 10, 1)))]
    cases += [("15-node tree with scripts and pre/post conditions", scripted_tree(15), args.ticks, False, PATTERN,
               False),
              ("15-node reactive tree that halts", reactive_tree(15), args.ticks, False, REACTIVE_PATTERN, True)]
    for title, tree, ticks, with_pytrees, cycle, stateful_only in cases:
        report(title, *bench(tree, ticks, args.repeat, with_pytrees, cycle, stateful_only))


if __name__ == "__main__":
    main()
