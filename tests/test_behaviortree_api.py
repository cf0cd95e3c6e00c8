"""One test file, two implementations: every test runs on the real ``behaviortreepy`` and on
``abte_dsl.behaviortree``, so code written for the one runs on the other by changing the import."""

from __future__ import annotations

import importlib

import pytest

API = ["behaviortreepy", "abte_dsl.behaviortree"]


@pytest.fixture(params=API)
def bt(request):
    return importlib.import_module(request.param)


def xml(body: str, extra: str = "") -> str:
    return f'<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main">{body}</BehaviorTree>{extra}</root>'


def test_simple_actions_and_conditions_get_their_node(bt):
    factory, calls = bt.BehaviorTreeFactory(), []
    factory.register_simple_condition("Ready", lambda node: calls.append(node.name()) or bt.NodeStatus.SUCCESS)
    factory.register_simple_action("Go", lambda node: calls.append(node.name()) or bt.NodeStatus.FAILURE)
    tree = factory.create_tree_from_text(xml('<Fallback><Sequence><Ready/><Go name="first"/></Sequence><Go/></Fallback>'))
    assert tree.tick_once() == bt.NodeStatus.FAILURE
    assert calls == ["Ready", "first", "Go"]


def test_stateful_action_runs_until_done_and_is_halted(bt):
    factory, log, left = bt.BehaviorTreeFactory(), [], [2]

    def start(node):
        log.append("start")
        return bt.NodeStatus.RUNNING

    def running(node):
        left[0] -= 1
        log.append("running")
        return bt.NodeStatus.SUCCESS if left[0] == 0 else bt.NodeStatus.RUNNING

    factory.register_simple_stateful_action("Work", start, running, lambda node: log.append("halted"))
    tree = factory.create_tree_from_text(xml("<Work/>"))
    assert [tree.tick_once() for _ in range(3)] == [bt.NodeStatus.RUNNING, bt.NodeStatus.RUNNING,
                                                     bt.NodeStatus.SUCCESS]
    tree.tick_once()
    tree.halt_tree()
    assert log == ["start", "running", "running", "start", "halted"]


def test_simple_decorator_sees_its_childs_status(bt):
    factory, seen = bt.BehaviorTreeFactory(), []
    factory.register_simple_decorator("Flip", lambda status, node: seen.append(status) or (
        bt.NodeStatus.SUCCESS if status == bt.NodeStatus.FAILURE else bt.NodeStatus.FAILURE))
    tree = factory.create_tree_from_text(xml("<Flip><AlwaysFailure/></Flip>"))
    assert tree.tick_once() == bt.NodeStatus.SUCCESS and seen == [bt.NodeStatus.FAILURE]


def test_scripts_and_the_typed_blackboard(bt):
    board = bt.Blackboard.create()
    board.set_int("k", 3)
    board.set_string("s", "5")
    board.set_double("d", 2.0)
    board.set_bool("b", True)
    factory = bt.BehaviorTreeFactory()
    tree = factory.create_tree_from_text(xml('<Script code="j := k + 1; t := s .. \'!\'"/>'), board)
    assert tree.tick_once() == bt.NodeStatus.SUCCESS
    bb = tree.root_blackboard()
    assert (bb.get_string("j"), bb.get_double("j"), bb.get_int("j"), bb.get_string("t")) == ("4.000000", 4.0, 4, "5!")
    assert (bb.get_int("s"), bb.get_double("s"), bb.get_int("d"), bb.get_bool("d")) == (5, 5.0, 2, True)
    assert (bb.get_string("b"), bb.get_int("b")) == ("1", 1)
    assert sorted(bb.get_keys()) == ["b", "d", "j", "k", "s", "t"]
    for bad in (lambda: bb.get_int("nope"), lambda: bb.get_bool("s")):
        with pytest.raises(RuntimeError):
            bad()
    bb.unset("t")
    assert "t" not in bb.get_keys()


def test_registered_library_and_create_tree_by_name(bt, tmp_path):
    library = ('<root BTCPP_format="4"><BehaviorTree ID="A"><SubTree ID="B" _autoremap="true"/></BehaviorTree>'
               '<BehaviorTree ID="B"><Script code="x := 7"/></BehaviorTree></root>')
    path = tmp_path / "lib.xml"
    path.write_text(library)
    factory = bt.BehaviorTreeFactory()
    factory.register_behavior_tree_from_text(path.read_text())  # behaviortreepy 0.1.4 cannot take a file path here
    assert sorted(factory.registered_behavior_trees()) == ["A", "B"]
    tree = factory.create_tree("A")
    assert tree.tick_once() == bt.NodeStatus.SUCCESS and tree.root_blackboard().get_int("x") == 7
    with pytest.raises(RuntimeError):
        factory.create_tree_from_file(str(path))  # several trees, no main_tree_to_execute
    path.write_text(xml('<Script code="y := 2"/>'))
    assert factory.create_tree_from_file(str(path)).tick_once() == bt.NodeStatus.SUCCESS


def test_tick_while_running_waits_for_sleep(bt):
    factory = bt.BehaviorTreeFactory()
    tree = factory.create_tree_from_text(xml('<Sequence><Sleep msec="30"/><Script code="x := 1"/></Sequence>'))
    assert tree.tick_while_running() == bt.NodeStatus.SUCCESS
    assert tree.tick_exactly_once() == bt.NodeStatus.RUNNING


@pytest.mark.parametrize("body", ['<Repeat num_cycles="lots"><AlwaysSuccess/></Repeat>', "<Unknown/>",
                                  '<Script code="x := := 1"/>'])
def test_what_btcpp_refuses_raises_runtime_error(bt, body):
    with pytest.raises(RuntimeError):
        bt.BehaviorTreeFactory().create_tree_from_text(xml(body))


def test_a_failing_script_raises_runtime_error(bt):
    tree = bt.BehaviorTreeFactory().create_tree_from_text(xml('<Script code="x = 1"/>'))
    with pytest.raises(RuntimeError):
        tree.tick_once()


def test_the_runtime_doc_examples_run():
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "docs" / "runtime.md").read_text()
    examples = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(examples) == 4
    for example in examples:
        exec(compile(example, "docs/runtime.md", "exec"), {})


def test_errors_begin_with_btcpps_text_then_say_where_and_what_is_allowed():
    from abte_dsl import behaviortree as bt

    factory = bt.BehaviorTreeFactory()
    factory.register_simple_action("MoveToTask", lambda node: bt.NodeStatus.SUCCESS)
    with pytest.raises(RuntimeError) as err:
        factory.create_tree_from_text(xml("<Sequence>\n  <MoveTo/></Sequence>"))
    assert str(err.value).split("\n") == [
        "Error at line 4: -> Node not recognized: MoveTo",
        "<string>:2:3: unknown node <MoveTo> (did you mean <MoveToTask>?)"]
    tree = factory.create_tree_from_text(xml("<IfThenElse><MoveToTask/></IfThenElse>"))
    with pytest.raises(RuntimeError) as err:
        tree.tick_once()
    assert str(err.value).split("\n") == [
        "IfThenElseNode must have either 2 or 3 children",
        "<string>:1:76: <IfThenElse> has 1 child, needs 2 to 3 children (BT.CPP loads this file; it fails at the "
        "first tick)"]


def test_a_groot2_breakpoint_holds_the_tick_until_groot2_unlocks_it():
    """Ours only: behaviortreepy holds the GIL while BT.CPP ticks, so a breakpoint there holds every Python
    thread until the publisher's heartbeat gives up on Groot2 (5 s) and lets the tick go on."""
    import json
    import struct
    import threading
    import time

    from conftest import free_ports, groot2_client

    from abte_dsl import behaviortree as bt

    factory = bt.BehaviorTreeFactory()
    factory.register_simple_action("Go", lambda node: bt.NodeStatus.SUCCESS)
    tree = factory.create_tree_from_text(xml('<Sequence><Go/><Script code="after := 1"/></Sequence>'))
    port = free_ports(2)
    publisher = bt.Groot2Publisher(tree, port)
    result = []
    with groot2_client(port) as (ask, notices):
        hook = {"uid": 2, "position": 0, "mode": 0, "once": True, "enabled": True, "desired_status": "SKIPPED"}
        ask("I", json.dumps(hook).encode())
        time.sleep(0.2)  # the subscription reaches the publisher
        ticking = threading.Thread(target=lambda: result.append(tree.tick_once()))
        ticking.start()
        head, uid = notices.recv_multipart()
        assert head[1:2] == b"N" and uid == b"2" and struct.unpack("<B", head[:1]) == (2,)
        time.sleep(0.1)
        assert not result  # held at the breakpoint
        ask("U", json.dumps({"uid": 2, "position": 0, "desired_status": "FAILURE", "remove_when_done": True}).encode())
        ticking.join(5)
    assert result == [bt.NodeStatus.FAILURE] and "after" not in tree.root_blackboard().get_keys()
    assert tree.tick_once() == bt.NodeStatus.SUCCESS  # the hook went with the unlock
    del publisher
