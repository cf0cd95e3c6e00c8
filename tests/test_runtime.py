"""Node-by-node semantics of the Python runtime, table-driven, as BehaviorTree.CPP 4.8 behaves.

Each row is a tree, a script per leaf (S/F/R, cycled; leaves are StatefulLeafs unless marked sync) and
the expected trace: the root's status per tick and the leaf calls of that tick (``A`` started, ``a`` on
running, ``~A`` halted). The differential test checks the same against the real BT.CPP at random.
"""

from __future__ import annotations

import pytest

from abte_dsl.bt.nodes import BUILTINS, NodeModel
from abte_dsl.bt.tree import Node
from abte_dsl.bt.xml import parse_tree
from abte_dsl.errors import AbteError
from abte_dsl.runtime import Blackboard, StatefulLeaf, Status, TickError, load

CODES = {"S": Status.SUCCESS, "F": Status.FAILURE, "R": Status.RUNNING, "K": Status.SKIPPED}
PALETTE = BUILTINS | [NodeModel(n, "Action") for n in "ABCDE"] | [NodeModel("Q", "Condition")]


class Script:
    def __init__(self, scripts: dict[str, str], sync: str = ""):
        self.log: list[str] = []
        self.leaves = {n: (self._sync if n in sync else self._stateful)(n, s) for n, s in scripts.items()}

    def _step(self, script: str, mark: str, step: list[int]):
        def fn():
            code = script[step[0] % len(script)]
            step[0] += 1
            self.log.append(f"{mark}{code}")
            return CODES[code]
        return fn

    def _stateful(self, name: str, script: str) -> StatefulLeaf:
        step = [0]  # one script for both callbacks
        return StatefulLeaf(self._step(script, name, step), self._step(script, name.lower(), step),
                            lambda: self.log.append(f"~{name}"))

    def _sync(self, name: str, script: str):
        return self._step(script, name, [0])


def doc(body: str, *subtrees: str):
    trees = "".join(f'<BehaviorTree ID="{t.split()[0]}">{t.split(" ", 1)[1]}</BehaviorTree>' for t in subtrees)
    return parse_tree(f'<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main">{body}'
                      f'</BehaviorTree>{trees}</root>', palette=PALETTE)


def trace(tree, script: Script, ticks: int) -> list[str]:
    out = []
    for _ in range(ticks):
        script.log.clear()
        status = tree.tick_once()
        out.append(" ".join([status.name[0] if status != Status.SKIPPED else "K", *script.log]))
    return out


SEMANTICS = [
    # Sequence resumes at the RUNNING child and resets on failure
    ("sequence", "<Sequence><A/><B/></Sequence>", {"A": "S", "B": "RS"}, ["R AS BR", "S bS", "R AS BR"]),
    ("sequence-fail", "<Sequence><A/><B/><C/></Sequence>", {"A": "S", "B": "F", "C": "S"}, ["F AS BF"]),
    ("sequence-memory", "<SequenceWithMemory><A/><B/></SequenceWithMemory>", {"A": "S", "B": "FS"},
     ["F AS BF", "S BS"]),
    # ReactiveSequence re-ticks the first children; a RUNNING child halts the others
    ("reactive-sequence", "<ReactiveSequence><A/><B/></ReactiveSequence>", {"A": "SSF", "B": "R"},
     ["R AS BR", "R AS bR", "F AF ~B"]),
    ("reactive-sequence-turns", "<ReactiveSequence><A/><B/></ReactiveSequence>", {"A": "RS", "B": "R"},
     ["R AR", "R aS BR", "R AR ~B"]),
    ("fallback", "<Fallback><A/><B/></Fallback>", {"A": "F", "B": "RS"}, ["R AF BR", "S bS"]),
    ("fallback-fail", "<Fallback><A/><B/></Fallback>", {"A": "F", "B": "F"}, ["F AF BF"]),
    ("reactive-fallback", "<ReactiveFallback><A/><B/></ReactiveFallback>", {"A": "FFS", "B": "R"},
     ["R AF BR", "R AF bR", "S AS ~B"]),
    # Parallel: checks after every child, negative counts from the child total
    ("parallel-all-succeed", "<Parallel><A/><B/></Parallel>", {"A": "S", "B": "RS"}, ["R AS BR", "S bS"]),
    ("parallel-one-fails", "<Parallel><A/><B/></Parallel>", {"A": "F", "B": "R"}, ["F AF"]),
    ("parallel-success-1", '<Parallel success_count="1"><A/><B/></Parallel>', {"A": "R", "B": "S"},
     ["S AR BS ~A"]),
    ("parallel-check-in-loop", '<Parallel success_count="1" failure_count="2"><A/><B/></Parallel>',
     {"A": "S", "B": "S"}, ["S AS"]),
    ("parallel-negative", '<Parallel success_count="-2" failure_count="-1"><A/><B/><C/></Parallel>',
     {"A": "S", "B": "F", "C": "S"}, ["S AS BF CS"]),
    ("parallel-cannot-succeed", '<Parallel success_count="3" failure_count="3"><A/><B/><C/></Parallel>',
     {"A": "F", "B": "R", "C": "R"}, ["F AF"]),
    ("parallel-failure-0", '<Parallel failure_count="0"><A/><B/></Parallel>', {"A": "R", "B": "S"}, ["F AR ~A"]),
    ("parallel-all", '<ParallelAll max_failures="2"><A/><B/><C/></ParallelAll>', {"A": "F", "B": "RF", "C": "S"},
     ["R AF BR CS", "F bF"]),
    ("parallel-all-succeeds", '<ParallelAll max_failures="2"><A/><B/></ParallelAll>', {"A": "F", "B": "S"},
     ["S AF BS"]),
    # IfThenElse ticks its condition once; WhileDoElse on every tick (a finished stateful leaf answers
    # with its last status without being called) and halts the branch it leaves
    ("if-then", "<IfThenElse><A/><B/><C/></IfThenElse>", {"A": "S", "B": "RS", "C": "S"}, ["R AS BR", "S bS"]),
    ("if-else", "<IfThenElse><A/><B/><C/></IfThenElse>", {"A": "F", "B": "S", "C": "F"}, ["F AF CF"]),
    ("if-no-else", "<IfThenElse><A/><B/></IfThenElse>", {"A": "FS", "B": "S"}, ["F AF", "F", "F"]),
    ("while-do", "<WhileDoElse><A/><B/><C/></WhileDoElse>", {"A": "S", "B": "RRS", "C": "S"},
     ["R AS BR", "R bR", "S bS"]),
    ("while-switches", "<ReactiveSequence><D/><WhileDoElse><A/><B/><C/></WhileDoElse></ReactiveSequence>",
     {"A": "SF", "B": "R", "C": "R", "D": "S"}, ["R DS AS BR", "R DS bR"]),
    # decorators
    ("inverter", "<Inverter><A/></Inverter>", {"A": "SRF"}, ["F AS", "R AR", "S aF"]),
    ("force-success", "<ForceSuccess><A/></ForceSuccess>", {"A": "FR"}, ["S AF", "R AR"]),
    ("force-failure", "<ForceFailure><A/></ForceFailure>", {"A": "S"}, ["F AS"]),
    ("keep-running", "<KeepRunningUntilFailure><A/></KeepRunningUntilFailure>", {"A": "SF"}, ["R AS", "F AF"]),
    ("repeat", '<Repeat num_cycles="3"><A/></Repeat>', {"A": "S"}, ["S AS AS AS", "S AS AS AS"]),
    ("repeat-running", '<Repeat num_cycles="2"><A/></Repeat>', {"A": "RS"}, ["R AR", "R aS AR", "S aS"]),
    ("repeat-fail", '<Repeat num_cycles="3"><A/></Repeat>', {"A": "SF"}, ["F AS AF"]),
    ("repeat-zero", '<Repeat num_cycles="0"><A/></Repeat>', {"A": "S"}, ["S"]),
    ("retry", '<RetryUntilSuccessful num_attempts="3"><A/></RetryUntilSuccessful>', {"A": "FFS"}, ["S AF AF AS"]),
    ("retry-gives-up", '<RetryUntilSuccessful num_attempts="2"><A/></RetryUntilSuccessful>', {"A": "F"},
     ["F AF AF"]),
    # yields with the wake-up signal: a reactive parent sees the RUNNING and re-ticks its first child
    ("wake-up", "<ReactiveSequence><A/><SequenceWithMemory><B/><C/></SequenceWithMemory></ReactiveSequence>",
     {"A": "S", "B": "S", "C": "S"}, ["S AS BS AS CS"]),
    # RunOnce and SKIPPED
    ("run-once-skip", "<Sequence><RunOnce><A/></RunOnce><B/></Sequence>", {"A": "S", "B": "S"},
     ["S AS BS", "S BS"]),
    ("run-once-keep", '<RunOnce then_skip="false"><A/></RunOnce>', {"A": "F"}, ["F AF", "F", "F"]),
    ("skipped-root", "<Sequence><RunOnce><A/></RunOnce></Sequence>", {"A": "S"}, ["S AS", "K", "K"]),
    ("skipped-in-fallback", "<Fallback><RunOnce><A/></RunOnce><B/></Fallback>", {"A": "F", "B": "F"},
     ["F AF BF", "F BF"]),
    ("skipped-repeat", '<Repeat num_cycles="2"><RunOnce><A/></RunOnce></Repeat>', {"A": "S"}, ["K AS", "K"]),
    ("always", "<Sequence><AlwaysSuccess/><Fallback><AlwaysFailure/><A/></Fallback></Sequence>", {"A": "S"},
     ["S AS"]),
]


@pytest.mark.parametrize("body, scripts, expected", [row[1:] for row in SEMANTICS],
                         ids=[row[0] for row in SEMANTICS])
def test_semantics(body, scripts, expected):
    script = Script(scripts)
    assert trace(load(doc(body), script.leaves, PALETTE), script, len(expected)) == expected


def test_sync_leaf_is_called_every_tick_and_may_run():
    """A plain callable has no memory: called on every tick, even after it succeeded."""
    script = Script({"A": "S", "B": "RS"}, sync="AB")
    tree = load(doc("<WhileDoElse><A/><B/></WhileDoElse>"), script.leaves, PALETTE)
    assert trace(tree, script, 2) == ["R AS BR", "S AS BS"]


def test_while_do_else_switches_branch_with_a_sync_condition():
    script = Script({"A": "SF", "B": "R", "C": "R"}, sync="A")
    tree = load(doc("<WhileDoElse><A/><B/><C/></WhileDoElse>"), script.leaves, PALETTE)
    assert trace(tree, script, 2) == ["R AS BR", "R AF ~B CR"]


def test_condition_kind_binds_a_callable():
    tree = load(doc("<Fallback><Q/><A/></Fallback>"), {"Q": lambda: Status.SUCCESS, "A": lambda: Status.FAILURE},
                PALETTE)
    assert tree.tick_once() is Status.SUCCESS


def test_halt_reaches_running_leaves_only():
    script = Script({"A": "S", "B": "R", "C": "R"})
    tree = load(doc("<Parallel><Sequence><A/><B/></Sequence><C/></Parallel>"), script.leaves, PALETTE)
    tree.tick_once()
    script.log.clear()
    tree.halt()
    assert script.log == ["~B", "~C"]
    script.log.clear()
    tree.halt()
    assert script.log == []


def test_halt_keeps_sequence_with_memory_position_but_reset_forgets():
    """BT.CPP 4.8's SequenceWithMemory::halt does not rewind, and RunOnce never forgets; reset does."""
    script = Script({"A": "S", "B": "R", "C": "S"})
    body = "<Sequence><RunOnce><C/></RunOnce><SequenceWithMemory><A/><B/></SequenceWithMemory></Sequence>"
    tree = load(doc(body), script.leaves, PALETTE)
    assert trace(tree, script, 1) == ["R CS AS BR"]
    tree.halt()
    assert trace(tree, script, 1) == ["R BR"]
    tree.reset()
    assert trace(tree, script, 1) == ["R CS AS BR"]


def test_tick_while_running_and_root_reset():
    script = Script({"A": "RRS"})
    tree = load(doc("<Sequence><A/></Sequence>"), script.leaves, PALETTE)
    assert tree.tick_while_running() is Status.SUCCESS
    assert tree.root.status == Status.IDLE
    assert tree.tick_while_running(max_ticks=2) is Status.RUNNING


def test_never_settling_tree_is_an_error_not_a_hang():
    tree = load(doc('<Repeat num_cycles="-1"><A/></Repeat>'), {"A": StatefulLeaf(lambda: Status.SUCCESS,
                                                                                  lambda: Status.SUCCESS)}, PALETTE)
    with pytest.raises(TickError, match="waking itself up"):
        tree.tick_once()


# ------------------------------------------------------------------------------------ SubTree and ports

SUBTREES = [
    ("literal", '<SubTree ID="Sub" n="3"/>', ['Sub <Repeat num_cycles="{n}"><A/></Repeat>'], {}, 3),
    ("remapped", '<SubTree ID="Sub" n="{count}"/>', ['Sub <Repeat num_cycles="{n}"><A/></Repeat>'],
     {"count": 2}, 2),
    ("chained", '<SubTree ID="Outer" n="2"/>',
     ['Outer <SubTree ID="Inner" m="{n}"/>', 'Inner <Repeat num_cycles="{m}"><A/></Repeat>'], {}, 2),
    ("autoremap", '<SubTree ID="Sub" _autoremap="true"/>', ['Sub <Repeat num_cycles="{count}"><A/></Repeat>'],
     {"count": 4}, 4),
    ("root-key", '<SubTree ID="Sub"/>', ['Sub <Repeat num_cycles="{@count}"><A/></Repeat>'], {"count": 1}, 1),
]


@pytest.mark.parametrize("body, subtrees, board, calls", [row[1:] for row in SUBTREES],
                         ids=[row[0] for row in SUBTREES])
def test_subtree_ports(body, subtrees, board, calls):
    script = Script({"A": "S"})
    tree = load(doc(body, *subtrees), script.leaves, PALETTE)
    for key, value in board.items():
        tree.blackboard[key] = value
    assert tree.tick_once() is Status.SUCCESS
    assert script.log == ["AS"] * calls


def test_subtree_board_is_its_own():
    script = Script({"A": "S"})
    tree = load(doc('<SubTree ID="Sub"/>', 'Sub <Repeat num_cycles="{count}"><A/></Repeat>'), script.leaves,
                PALETTE)
    tree.blackboard["count"] = 2
    with pytest.raises(TickError, match="'count' is not set"):
        tree.tick_once()


def test_blackboard_routes():
    root = Blackboard(data={"x": 1, "_private": 2})
    child = Blackboard(root, remap={"y": "x"}, auto=True)
    assert child["y"] == 1 and child["x"] == 1 and "_private" not in child and child["@_private"] == 2
    child["y"] = 5
    child["z"] = 6
    child["_own"] = 7
    assert root["x"] == 5 and root["z"] == 6 and "_own" not in root and child["_own"] == 7
    assert child.get("missing", 0) == 0


# ------------------------------------------------------------------------------------ on_tick


def test_on_tick_reports_every_node_after_its_tick():
    seen = []
    script = Script({"A": "S", "B": "R"})
    tree = load(doc('<Sequence><A/><SubTree ID="Sub"/></Sequence>', "Sub <Inverter><B/></Inverter>"),
                script.leaves, PALETTE, on_tick=lambda path, node, status: seen.append((path, node.tag, status)))
    tree.tick_once()
    assert seen == [((0,), "A", Status.SUCCESS), ((1, 0, 0), "B", Status.RUNNING),
                    ((1, 0), "Inverter", Status.RUNNING), ((1,), "SubTree", Status.RUNNING),
                    ((), "Sequence", Status.RUNNING)]


@pytest.mark.parametrize("row", SEMANTICS, ids=[row[0] for row in SEMANTICS])
def test_on_tick_does_not_change_semantics(row):
    _, body, scripts, expected = row
    script = Script(scripts)
    tree = load(doc(body), script.leaves, PALETTE, on_tick=lambda *_: None)
    assert trace(tree, script, len(expected)) == expected


def test_untraced_tree_has_no_wrappers():
    tree = load(doc("<Sequence><A/></Sequence>"), Script({"A": "S"}).leaves, PALETTE)
    assert type(tree.root).__name__ == "_Sequence"


# ------------------------------------------------------------------------------------ errors

LOAD_ERRORS = [
    ("unbound", "<Sequence><A/><B/></Sequence>", {"A": lambda: Status.SUCCESS},
     "leaf <B> has no implementation"),
    ("did-you-mean", "<Sequence><C/></Sequence>", {"CC": lambda: Status.SUCCESS}, "did you mean <CC>?"),
    ("missing-port", "<Repeat><AlwaysSuccess/></Repeat>", {}, "needs the port 'num_cycles'"),
    ("bad-literal", '<Repeat num_cycles="many"><AlwaysSuccess/></Repeat>', {}, 'num_cycles="many" is not a valid int'),
    ("bad-bool", '<RunOnce then_skip="maybe"><AlwaysSuccess/></RunOnce>', {}, "is not a valid bool"),
]


@pytest.mark.parametrize("body, leaves, message", [row[1:] for row in LOAD_ERRORS], ids=[r[0] for r in LOAD_ERRORS])
def test_load_errors(body, leaves, message):
    with pytest.raises(AbteError, match=message.replace("?", r"\?").replace("(", r"\(")) as info:
        load(doc(body), leaves, PALETTE)
    assert info.value.pos.line > 0 or "implementation" not in message


def test_unbound_leaf_error_has_position_and_hint():
    with pytest.raises(AbteError) as info:
        load(doc("<Sequence>\n<A/>\n<B/></Sequence>"), {"A": lambda: Status.SUCCESS}, PALETTE)
    assert info.value.pos.line == 3 and "bind 'B'" in str(info.value)


def test_node_built_in_code_needs_no_palette_entry():
    tree = load(Node("Sequence", (), (Node("Custom"),)), {"Custom": lambda: Status.SUCCESS})
    assert tree.tick_once() is Status.SUCCESS


def test_subtree_without_document():
    with pytest.raises(AbteError, match="names no tree"):
        load(Node("SubTree", {"ID": "Sub"}), {})


def test_custom_control_cannot_run():
    palette = BUILTINS | [NodeModel("MyControl", "Control")]
    with pytest.raises(AbteError, match="custom control <MyControl>"):
        load(Node("MyControl", (), (Node("AlwaysSuccess"),)), {}, palette)


@pytest.mark.parametrize("leaves, message", [
    ({"AlwaysSuccess": lambda: Status.SUCCESS}, "is a built-in node"),
    ({"A": 42}, "bind a callable or a StatefulLeaf"),
])
def test_bad_bindings(leaves, message):
    with pytest.raises(AbteError, match=message):
        load(Node("AlwaysSuccess"), leaves)


@pytest.mark.parametrize("leaf", [lambda: None, lambda: Status.IDLE, StatefulLeaf(lambda: Status.IDLE, lambda: 0)],
                         ids=["none", "idle", "stateful-idle"])
def test_bad_leaf_result_is_a_tick_error(leaf):
    tree = load(Node("Sequence", (), (Node("A"),)), {"A": leaf})
    with pytest.raises(TickError, match="leaf <A>"):
        tree.tick_once()


def test_leaf_exception_propagates():
    def boom():
        raise ValueError("boom")
    with pytest.raises(ValueError, match="boom"):
        load(Node("A"), {"A": boom}).tick_once()


def test_skipped_condition_is_a_tick_error():
    tree = load(doc("<Sequence><AlwaysSuccess/><IfThenElse><RunOnce><A/></RunOnce><A/></IfThenElse></Sequence>"),
                Script({"A": "S"}).leaves, PALETTE)
    tree.tick_once()
    with pytest.raises(TickError, match="condition of <IfThenElse> was skipped"):
        tree.tick_once()


def test_docs_example_runs():
    from pathlib import Path

    text = (Path(__file__).parent.parent / "docs" / "runtime.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    exec(compile(code, "docs/runtime.md", "exec"), {})
