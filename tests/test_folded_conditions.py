"""Post-conditions folded into the Sequences and Fallbacks (``_Control.after``) against the real
BehaviorTree.CPP: nested controls, each with random post-conditions or a ``_skipIf``, over leaves that
return RUNNING, SUCCESS and FAILURE in turn and may be skipped, tick by tick the same root status,
blackboard and leaf calls as ``behaviortreepy``.
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_scripting import PALETTE, conditions, counting_leaves, escape, run_btcpp, run_ours, xml

from abte_dsl import runtime
from abte_dsl.bt.xml import parse_tree
from abte_dsl.runtime import Status

CONTROLS = ("Sequence", "Fallback", "ReactiveSequence", "ReactiveFallback", "SequenceWithMemory",
            "AsyncSequence", "AsyncFallback")
POST = ("_onSuccess", "_onFailure", "_post")
OTHERS = ("_skipIf", "_onHalted")  # a control with one of these is wrapped, not folded


@st.composite
def nested_trees(draw, depth: int = 0) -> str:
    """A control over 1-3 children (leaves, or controls while ``depth`` allows), with post-conditions
    (an ``_onHalted`` shows whether a skipped control that kept its RUNNING is halted, as BT.CPP does)."""
    def attrs(names) -> str:
        chosen = draw(st.lists(st.sampled_from(names), max_size=2, unique=True))
        return "".join(f' {k}="{escape(draw(conditions))}"' for k in chosen)

    def child() -> str:
        if depth < 2 and draw(st.booleans()):
            return draw(nested_trees(depth + 1))
        return f"<L{draw(st.integers(0, 2))}{attrs(('_skipIf',))}/>"
    control = draw(st.sampled_from(CONTROLS))
    names = POST if draw(st.integers(0, 3)) else (*OTHERS, *POST)
    kids = "".join(child() for _ in range(draw(st.integers(1, 3))))
    return f"<{control}{attrs(names)}>{kids}</{control}>"


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(nested_trees())
def test_nested_controls_with_post_conditions_run_as_in_btcpp(tree: str):
    body = f'<Sequence><Script code="a := 0; b := 1"/>{tree}</Sequence>'
    ours_log, theirs_log = [], []
    ours = run_ours(body, counting_leaves(ours_log), ticks=5, log=ours_log)
    assert ours == run_btcpp(body, counting_leaves(theirs_log), ticks=5, log=theirs_log)


CASES = [
    # a control whose children all skip keeps the RUNNING it set; the parent's reset halts it
    '<Sequence><Sequence _onHalted="a += 1"><L0 _skipIf="true"/></Sequence><L1/><L2/></Sequence>',
    '<Fallback><Fallback _onHalted="a += 1"><L0 _skipIf="true"/></Fallback><L1/><L2/></Fallback>',
    '<ReactiveSequence><Inverter _onHalted="a += 1"><L0 _skipIf="true"/></Inverter><L1/></ReactiveSequence>',
    '<Sequence><L2/><Sequence _onHalted="a += 1"><L0 _skipIf="true"/></Sequence><L1/></Sequence>',
    # _onSuccess / _onFailure, then _post; scripts that do not commute show the order
    '<Sequence _onFailure="a += 1" _post="a := a * 2"><L0/><L1/></Sequence>',
    '<Fallback _onSuccess="a := a * 2" _post="a += 1"><L0/><L1/></Fallback>',
    '<ReactiveFallback _onFailure="a += 1" _post="a := a * 2"><L0/><L1/></ReactiveFallback>',
    '<SequenceWithMemory _onFailure="a := a * 2" _post="a += 1"><L0/><L1/></SequenceWithMemory>',
]


@pytest.mark.parametrize("tree", CASES)
def test_case_runs_as_in_btcpp(tree: str):
    body = f'<Sequence><Script code="a := 1; b := 1"/><Repeat num_cycles="6">{tree}</Repeat></Sequence>'
    ours_log, theirs_log = [], []
    ours = run_ours(body, counting_leaves(ours_log), ticks=8, log=ours_log)
    assert ours == run_btcpp(body, counting_leaves(theirs_log), ticks=8, log=theirs_log)


def test_a_sequence_with_post_conditions_is_one_node_and_not_memoryless():
    body = '<Sequence _onFailure="n += 1" _post="k := 1"><L0/></Sequence>'
    tree = runtime.load(parse_tree(xml(body), palette=PALETTE), {"L0": lambda: Status.FAILURE})
    assert [type(n).__name__ for n in tree._nodes] == ["_Sequence", "_SyncLeaf"]
    tree.blackboard["n"] = 0
    assert tree.tick_once() is Status.FAILURE and (tree.blackboard["n"], tree.blackboard["k"]) == (1, 1)
    assert not tree.memoryless  # a tick writes the board: the world's loop must not fast-forward it
