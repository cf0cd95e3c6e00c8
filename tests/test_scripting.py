"""BT.CPP's scripting language, its script nodes and the pre/post-condition attributes, against the real
BehaviorTree.CPP (``behaviortreepy``): the same tree loads or is refused in both, and tick by tick gives
the same root status (or an error in both) and the same blackboard, every entry as BT.CPP prints it.

``data/btcpp_script_cases.txt`` holds one tree body a line: the rules of the scripting language one by one
(types, conversions, precedence, errors) as BT.CPP's sources and tests state them. Hypothesis adds random
scripts and random condition attributes over leaves that log their calls.
"""

from __future__ import annotations

from pathlib import Path

import behaviortreepy as btpy
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from abte_dsl import runtime
from abte_dsl.bt.nodes import BUILTINS, NodeModel
from abte_dsl.bt.script import ScriptError, parse
from abte_dsl.bt.xml import parse_tree
from abte_dsl.errors import AbteError
from abte_dsl.runtime import StatefulLeaf
from abte_dsl.runtime.blackboard import EMPTY
from abte_dsl.runtime.script import to_text

CASES = [line for line in (Path(__file__).parent / "data" / "btcpp_script_cases.txt").read_text().splitlines()
         if line.strip()]
TICKS = 3
PALETTE = BUILTINS | [NodeModel(f"L{i}", "Action") for i in range(3)]


def xml(body: str) -> str:
    return f'<root BTCPP_format="4"><BehaviorTree ID="Main">{body}</BehaviorTree></root>'


def run_btcpp(body: str, leaves=(), ticks: int = TICKS, log=None) -> list:
    factory = btpy.BehaviorTreeFactory()
    for name, fn in leaves:
        callback = lambda _node, fn=fn: getattr(btpy.NodeStatus, fn().name)  # noqa: E731
        factory.register_simple_stateful_action(name, callback, callback)
    try:
        tree = factory.create_tree_from_text(xml(body))
    except (RuntimeError, IndexError):  # std::out_of_range from stod comes through as IndexError
        return ["refused"]
    out = []
    for _ in range(ticks):
        try:
            status = tree.tick_once().name
        except RuntimeError:
            out.append("error")
            break
        out.append((status, _btcpp_board(tree.root_blackboard()), list(log or ())))
    return out


def _btcpp_board(board) -> dict[str, str]:
    def text(key):
        try:
            return board.get_string(key)
        except RuntimeError:
            return "EMPTY"
    return {key: text(key) for key in board.get_keys()}


def run_ours(body: str, leaves=(), ticks: int = TICKS, log=None) -> list:
    try:
        tree = runtime.load(parse_tree(xml(body), palette=PALETTE), {n: StatefulLeaf(fn, fn) for n, fn in leaves})
    except AbteError as err:
        assert err.pos.line >= 1, err
        return ["refused"]
    out = []
    for _ in range(ticks):
        try:
            status = tree.tick_once().name
        except AbteError:
            out.append("error")
            break
        board = tree.blackboard
        out.append((status, {k: "EMPTY" if board[k] is EMPTY else to_text(board[k]) for k in board.keys()},
                    list(log or ())))
    return out


@pytest.mark.parametrize("body", CASES)
def test_case_runs_as_in_btcpp(body: str):
    assert run_ours(body) == run_btcpp(body)


def test_syntax_errors_name_the_column_inside_the_script():
    with pytest.raises(AbteError) as info:
        parse_tree(xml('<Script code="x := := 3"/>'))
    assert info.value.pos.col == 56 and "script error at column 6" in str(info.value)
    with pytest.raises(ScriptError) as bad:
        parse("a := 1 +")
    assert bad.value.col == 9


# ---------------------------------------------------------------------------------------- generated

NAMES = ("a", "b", "c")
atoms = st.one_of(st.sampled_from(NAMES), st.integers(-3, 12).map(str), st.sampled_from(
    ("0.5", "2.0", "1e1", "'x'", "'3'", "''", "true", "false", "0x1f")))


def expressions(depth: int = 0):
    if depth >= 2:
        return atoms
    sub = expressions(depth + 1)
    return st.one_of(
        atoms,
        st.tuples(sub, st.sampled_from(("+", "-", "*", "/", "..", "&", "|", "^", "&&", "||", "==", "!=", "<", ">=")),
                  sub).map(lambda t: f"{t[0]} {t[1]} {t[2]}"),
        st.tuples(st.sampled_from(("-", "!", "~")), sub).map(lambda t: f"{t[0]}({t[1]})"),
        st.tuples(sub, sub, sub).map(lambda t: f"({t[0]}) ? ({t[1]}) : ({t[2]})"),
        sub.map(lambda e: f"({e})"),
    )


statements = st.tuples(st.sampled_from(NAMES), st.sampled_from((":=", ":=", "=", "+=", "-=", "*=", "/=")),
                       expressions()).map(lambda t: f"{t[0]} {t[1]} {t[2]}")
scripts = st.lists(statements, min_size=1, max_size=4).map("; ".join)


def escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")


initial = st.lists(st.sampled_from(("1", "0", "3", "2.5", "0.0", "'x'", "'4'", "''", "true")), min_size=3,
                   max_size=3).map(lambda vs: "; ".join(f"{n} := {v}" for n, v in zip(NAMES, vs)))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(initial, st.lists(scripts, min_size=1, max_size=3))
def test_random_scripts_run_as_in_btcpp(init: str, codes: list[str]):
    body = "<Sequence>" + "".join(f'<Script code="{escape(c)}"/>' for c in [init, *codes]) + "</Sequence>"
    assert run_ours(body, ticks=1) == run_btcpp(body, ticks=1)


CONDITIONS = ("_failureIf", "_successIf", "_skipIf", "_while", "_onSuccess", "_onFailure", "_post", "_onHalted")
DECORATORS = ('Precondition if="a &lt; 2"', 'Precondition if="b" else="SKIPPED"', 'SkipUnlessUpdated entry="a"',
              'WaitValueUpdate entry="b"', 'LoopInt queue="1;2" value="{c}"', "Inverter", "KeepRunningUntilFailure",
              'RunOnce then_skip="false"', 'Repeat num_cycles="2"', 'Delay delay_msec="20000"',
              'Timeout msec="20000"')  # a 0 ms timer races with BT.CPP's tick, so deadlines stay far away
conditions = st.sampled_from(("a < 2", "a == 1", "b", "true", "false", "a += 1", "b := !b", "a := a * 2"))


@st.composite
def conditioned_trees(draw):
    """A control over leaves that count down from RUNNING, each node with random condition attributes."""
    def attrs():
        chosen = draw(st.lists(st.sampled_from(CONDITIONS), max_size=2, unique=True))
        return "".join(f' {k}="{escape(draw(conditions))}"' for k in chosen)
    def wrapped(leaf: str) -> str:
        kind = draw(st.sampled_from(("", "", "", *DECORATORS)))
        return leaf if not kind else f"<{kind}{attrs()}>{leaf}</{kind.split()[0]}>"
    leaves = [wrapped(f"<L{i}{attrs()}/>") for i in range(draw(st.integers(1, 3)))]
    control = draw(st.sampled_from(("Sequence", "Fallback", "ReactiveSequence", "ReactiveFallback",
                                    "SequenceWithMemory", "AsyncSequence", "AsyncFallback", "Switch")))
    if control == "Switch":
        n = len(leaves) - 1
        if n < 2:
            control = "Sequence"
        else:
            control = f"Switch{n}"
            leaves_cases = "".join(f' case_{i}="{i}"' for i in range(1, n + 1))
            return (f'<Sequence><Script code="a := 0; b := 1"/><{control} variable="{{a}}"{leaves_cases}{attrs()}>'
                    f'{"".join(leaves)}</{control}></Sequence>')
    return f'<Sequence><Script code="a := 0; b := 1"/><{control}{attrs()}>{"".join(leaves)}</{control}></Sequence>'


def counting_leaves(log: list[str]):
    def leaf(name):
        seq = iter(["RUNNING", "SUCCESS", "FAILURE", "RUNNING", "FAILURE", "SUCCESS"] * 3)
        def fn():
            log.append(name)
            return getattr(runtime.Status, next(seq))
        return fn
    return [(f"L{i}", leaf(f"L{i}")) for i in range(3)]


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(conditioned_trees())
def test_random_conditions_run_as_in_btcpp(body: str):
    ours_log, theirs_log = [], []
    ours = run_ours(body, counting_leaves(ours_log), ticks=4, log=ours_log)
    theirs = run_btcpp(body, counting_leaves(theirs_log), ticks=4, log=theirs_log)
    assert ours == theirs
