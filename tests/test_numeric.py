"""The fast path of scripts on numbers (``runtime/numeric.py``) against the general evaluation it hands over
to (``runtime/script.py``, itself held to BT.CPP by ``test_scripting.py``): for random statements on random
boards, the same value or the same error, and the same board after, entry for entry and write for write.
Boards hold what leaves the fast path too (big ints, doubles that are not whole, strings, empty entries,
Python bools), so every hand-over is exercised. Then the leaves with one precondition, ticked as one node,
against the general wrapper, over plain and stateful leaves."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from abte_dsl import runtime
from abte_dsl.bt.script import ScriptError, parse
from abte_dsl.bt.xml import parse_tree
from abte_dsl.runtime import StatefulLeaf, Status, conditions, numeric
from abte_dsl.runtime.blackboard import EMPTY, Blackboard
from abte_dsl.runtime.script import ScriptFailure, compile_script

NAMES = ("a", "b", "c")
ENUMS = {"RED": 1, "BIG": 2**50}
VALUES = st.one_of(
    st.integers(-4, 6), st.sampled_from([2**48, 2**48 + 1, -2**48, 2**53 + 1, 2**62, -2**63]),
    st.sampled_from([0.0, 0.5, -1.5, 3.0, 1e300, -0.0, math.inf, math.nan, 2.0**53]),
    st.sampled_from(["x", "3", "", True, False, EMPTY]))
BOARDS = st.dictionaries(st.sampled_from(NAMES), VALUES)

atoms = st.one_of(st.sampled_from(NAMES), st.sampled_from(("RED", "BIG")), st.integers(-3, 9).map(str),
                  st.sampled_from(("0.5", "2.0", "1e1", "true", "false", "0x10", "281474976710657", "'s'")))


def expressions(depth: int = 0):
    if depth >= 3:
        return atoms
    sub = expressions(depth + 1)
    binary = st.sampled_from(("+", "-", "*", "/", "&", "|", "^", "&&", "||", "==", "!=", "<", "<=", ">", ">="))
    return st.one_of(
        atoms,
        st.tuples(sub, binary, sub).map(lambda t: f"({t[0]} {t[1]} {t[2]})"),
        st.tuples(sub, st.sampled_from(("<", "==", "!=")), sub, st.sampled_from(("<=", "==")), sub)
        .map(lambda t: f"({t[0]} {t[1]} {t[2]} {t[3]} {t[4]})"),
        st.tuples(st.sampled_from(("-", "!")), sub).map(lambda t: f"{t[0]}({t[1]})"),
        st.tuples(sub, sub, sub).map(lambda t: f"(({t[0]}) ? ({t[1]}) : ({t[2]}))"),
    )


statements = st.one_of(
    expressions(),
    st.tuples(st.sampled_from(NAMES), st.sampled_from((":=", "=", "+=", "-=", "*=", "/=")), expressions())
    .map(lambda t: f"{t[0]} {t[1]} {t[2]}"))


def board_of(entries: dict, typed: bool) -> Blackboard:
    board = Blackboard()
    for key, value in entries.items():
        board[key] = value
    if typed and "c" in entries:
        board.retype("c", "int")  # a port's type: the fast path leaves such an entry to the general one
    return board


def outcome(run, board: Blackboard):
    try:
        result = ("value", type(run()).__name__, repr(run_value(run)))
    except ScriptFailure as exc:
        result = ("error", str(exc))
    return result, {k: (type(v).__name__, repr(v)) for k, v in board._data.items()}, dict(board._writes)


def run_value(run):
    return run.last  # the value of the one call, kept by ``once``


def once(fn):
    """``fn`` called at most once; later calls give that call's value (outcome reads it twice)."""
    def call():
        if not hasattr(call, "last"):
            call.last = fn()
        return call.last
    return call


def parsed(text: str) -> tuple | None:
    try:
        statements_ = parse(text)
    except ScriptError:
        return None
    return statements_[0]


@settings(max_examples=600, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(statements, BOARDS, st.booleans())
def test_a_fast_statement_does_what_the_general_one_does(text: str, entries: dict, typed: bool):
    node = parsed(text)
    if node is None:
        return
    general = compile_script((node,), ENUMS)
    slow_board, fast_board = board_of(entries, typed), board_of(entries, typed)
    expected = outcome(once(lambda: general(slow_board)), slow_board)
    fast = numeric.statement(node, ENUMS, fast_board, lambda: general(fast_board))
    if fast is not None:
        assert outcome(once(fast), fast_board) == expected


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(expressions(), BOARDS)
def test_a_fast_condition_holds_where_the_general_one_does(text: str, entries: dict):
    node = parsed(text)
    if node is None:
        return
    fast = numeric.condition(node, ENUMS)
    if fast is None:
        return
    general, board = compile_script((node,), ENUMS), board_of(entries, False)

    def slow():
        return general(board) != 0.0

    def result(fn):
        try:
            return fn()
        except ScriptFailure as exc:
            return str(exc)

    assert result(numeric.test(fast, board, slow)) == result(slow)


@pytest.mark.parametrize("text", ["k = k == 4 ? 0 : k + 1", "n += 1", "x := a < b <= c", "k == 3",
                                  "!(a) && b == 2", "a / 0 + 1"])
def test_the_usual_scripts_take_the_fast_path(text: str):
    node = parse(text)[0]
    assert numeric.statement(node, {}, Blackboard(), lambda: None) is not None


@pytest.mark.parametrize("text", ["s := 'x'", "a .. b", "~a", "a := (b := 2)"])
def test_strings_concatenation_complement_and_nested_assignments_have_no_fast_path(text: str):
    assert numeric.statement(parse(text)[0], {}, Blackboard(), lambda: None) is None


# ---------------------------------------------------------------------------------------- guarded leaves

PRE = ("_skipIf", "_successIf", "_failureIf")
CONDITIONS = ("a < 2", "a == 1", "b", "a != 0 && b == 1", "!(a > 2)", "a == 'x'")


def escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


@st.composite
def guarded_trees(draw):
    leaves = "".join(f'<L{i} {draw(st.sampled_from(PRE))}="{escape(draw(st.sampled_from(CONDITIONS)))}"/>'
                     for i in range(3))
    control = draw(st.sampled_from(("Sequence", "Fallback", "ReactiveSequence", "ReactiveFallback")))
    values = draw(st.sampled_from(("0", "1", "2", "3", "'x'")))
    return (f'<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence>'
            f'<Script code="a := {values}; b := 1"/><{control}>{leaves}</{control}>'
            f'<Script code="a := a == 3 ? 0 : 3"/></Sequence></BehaviorTree></root>')


def run_tree(xml: str, stateful: bool, fused: bool, monkeypatch) -> list:
    log = []

    def leaf(name):
        seq = iter(["RUNNING", "SUCCESS", "FAILURE", "RUNNING", "FAILURE", "SUCCESS"] * 4)

        def fn():
            log.append(name)
            return getattr(Status, next(seq))
        return StatefulLeaf(fn, fn) if stateful else fn

    with monkeypatch.context() as patch:
        if not fused:
            patch.setattr(conditions, "_guarded_leaf", lambda *_: None)
        tree = runtime.load(parse_tree(xml, palette=runtime_palette()), {f"L{i}": leaf(f"L{i}") for i in range(3)})
    out = []
    for _ in range(6):
        try:
            out.append((tree.tick_once().name, list(log)))
        except runtime.TickError as exc:
            out.append(("error", str(exc)))
            break
    return out


def runtime_palette():
    from abte_dsl.bt.nodes import BUILTINS, NodeModel
    return BUILTINS | [NodeModel(f"L{i}", "Action") for i in range(3)]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                 HealthCheck.function_scoped_fixture])
@given(xml=guarded_trees(), stateful=st.booleans())
def test_a_leaf_with_one_precondition_ticks_as_the_general_wrapper_does(xml: str, stateful: bool, monkeypatch):
    assert run_tree(xml, stateful, True, monkeypatch) == run_tree(xml, stateful, False, monkeypatch)


def test_the_guarded_leaves_are_fused():
    xml = ('<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence><L0 _skipIf="a == 1"/><L1 _successIf="b"/>'
           '<L2 _failureIf="a == \'x\'"/></Sequence></BehaviorTree></root>')
    done = lambda: Status.SUCCESS  # noqa: E731
    tree = runtime.load(parse_tree(xml, palette=runtime_palette()),
                        {"L0": done, "L1": StatefulLeaf(done, done), "L2": done})
    kinds = [type(n).__name__ for n in tree._nodes]
    assert kinds == ["_Sequence", "_GuardedSync", "_Guarded", "_Guarded"]  # b and a == 'x' have no fast path
