"""Sleep, Timeout and Delay on the clock a tree is given: exact on a simulated clock, and as BT.CPP on
the wall clock (timings with wide margins, so a loaded machine does not change the outcome)."""

from __future__ import annotations

import time

import behaviortreepy as btpy
import pytest

from abte_dsl import runtime
from abte_dsl.bt.nodes import BUILTINS, NodeModel
from abte_dsl.bt.xml import parse_tree
from abte_dsl.runtime import StatefulLeaf, Status

PALETTE = BUILTINS | [NodeModel("Work", "Action")]


class Clock:
    """A clock that moves only when told, as the world's simulation clock does."""

    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def xml(body: str) -> str:
    return f'<root BTCPP_format="4"><BehaviorTree ID="Main">{body}</BehaviorTree></root>'


def work(log: list[str]) -> StatefulLeaf:
    """Always RUNNING; records starts and halts."""
    return StatefulLeaf(lambda: log.append("start") or Status.RUNNING, lambda: Status.RUNNING,
                        lambda: log.append("halted"))


def ticks(body: str, times: list[float], log: list[str] | None = None) -> list[str]:
    clock = Clock()
    tree = runtime.load(parse_tree(xml(body), palette=PALETTE), {"Work": work(log if log is not None else [])},
                        clock=clock)
    out = []
    for t in times:
        clock.now = t
        out.append(tree.tick_once().name)
    return out


def test_sleep_succeeds_when_its_time_has_come():
    assert ticks('<Sleep msec="100"/>', [0, 0.05, 0.0999, 0.1, 0.2]) == ["RUNNING"] * 3 + ["SUCCESS", "RUNNING"]
    assert ticks('<Sleep msec="0"/>', [0]) == ["SUCCESS"]


def test_timeout_halts_its_running_child_and_fails():
    log: list[str] = []
    assert ticks('<Timeout msec="100"><Work/></Timeout>', [0, 0.05, 0.1, 0.11], log) == \
        ["RUNNING", "RUNNING", "FAILURE", "RUNNING"]
    assert log == ["start", "halted", "start"]
    assert ticks('<Timeout msec="0"><Work/></Timeout>', [0, 100]) == ["RUNNING", "RUNNING"]


def test_delay_ticks_its_child_only_after_the_delay():
    body = '<Sequence><Delay delay_msec="100"><Script code="x := 1"/></Delay><Script code="y := 1"/></Sequence>'
    assert ticks(body, [0, 0.05, 0.1]) == ["RUNNING", "RUNNING", "SUCCESS"]


def test_a_deadline_that_passed_during_a_tick_ticks_again_at_once():
    """BT.CPP's 0 ms Delay fires its timer while the tick runs, so tickOnce ticks again: one call succeeds."""
    assert ticks('<Delay delay_msec="0"><Script code="x := 1"/></Delay>', [0]) == ["SUCCESS"]


def test_halt_cancels_the_deadlines():
    clock = Clock()
    tree = runtime.load(parse_tree(xml('<Sleep msec="100"/>')), {}, clock=clock)
    assert tree.tick_once() is Status.RUNNING
    tree.halt()
    clock.now = 0.5
    assert tree.tick_once() is Status.RUNNING  # started again at 0.5: its old deadline was cancelled


WALL = [
    ('<Sequence><Sleep msec="150"/><Script code="x := 1"/></Sequence>', [0.01, 0.4, 0]),
    ('<Timeout msec="150"><Sleep msec="5000"/></Timeout>', [0.01, 0.4, 0]),
    ('<Timeout msec="5000"><Sleep msec="150"/></Timeout>', [0.01, 0.4, 0]),
    ('<Delay delay_msec="150"><Script code="x := 1"/></Delay>', [0.01, 0.4, 0]),
    ('<ReactiveSequence><Script code="n := 1"/><Delay delay_msec="150"><Sleep msec="150"/></Delay></ReactiveSequence>',
     [0.01, 0.4, 0.01, 0.4, 0]),
]


@pytest.mark.parametrize("body, pauses", WALL)
def test_on_the_wall_clock_as_in_btcpp(body: str, pauses: list[float]):
    factory = btpy.BehaviorTreeFactory()
    theirs_tree = factory.create_tree_from_text(xml(body))
    ours_tree = runtime.load(parse_tree(xml(body)), {})
    ours, theirs = [], []
    for pause in pauses:
        theirs.append(theirs_tree.tick_once().name)
        ours.append(ours_tree.tick_once().name)
        time.sleep(pause)
    assert ours == theirs
