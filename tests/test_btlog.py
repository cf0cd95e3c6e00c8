"""The ``.btlog`` and the tree XML BT.CPP writes (FileLogger2, ``WriteTreeToXML``), byte for byte: random
trees ticked by the real BT.CPP (``behaviortreepy``) and by ``abte_dsl.behaviortree`` write the same file,
timestamps aside; ports listed in the order of BT.CPP's maps; the built-in models as BT.CPP has them."""

from __future__ import annotations

import itertools
import random
import struct
import time

import behaviortreepy
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lxml import etree
from conftest import free_ports, groot2_client
from test_differential import SCRIPT, _document, shapes

from abte_dsl import behaviortree
from abte_dsl.bt.nodes import BUILTINS, NodeModel
from abte_dsl.bt.tree import Node
from abte_dsl.bt.unordered import UnorderedMap, hash_string
from abte_dsl.bt.xml import to_xml
from abte_dsl.runtime.btlog import builtin_models, read_btlog

CODES = {"S": "SUCCESS", "F": "FAILURE", "R": "RUNNING"}
SCRIPTS = ("_skipIf", "false"), ("_successIf", "n == 3"), ("_failureIf", "false"), ("_while", "true"), \
    ("_onSuccess", "n := 1"), ("_onFailure", "n := 2"), ("_post", "m := 2"), ("_onHalted", "n := 3")


def run(bt, text: str, scripts: list[str], kinds: list[str], path) -> bytes:
    """The ``.btlog`` of ``text`` run by ``bt``: ticks, a halt, more ticks. Leaf ``Lk`` follows
    ``scripts[k]``, registered as a condition ("C"), a simple action ("A") or a stateful action ("R")."""
    factory = bt.BehaviorTreeFactory()
    for k, (script, kind) in enumerate(zip(scripts, kinds)):
        steps = itertools.cycle(script if kind == "R" else script.replace("R", "S"))
        step = lambda node, steps=steps: getattr(bt.NodeStatus, CODES[next(steps)])  # noqa: E731
        if kind == "C":
            factory.register_simple_condition(f"L{k}", step)
        elif kind == "A":
            factory.register_simple_action(f"L{k}", step)
        else:
            factory.register_simple_stateful_action(f"L{k}", step, step, lambda node: None)
    tree = factory.create_tree_from_text(text)
    logger = bt.FileLogger(tree, str(path))
    try:
        for step in ["tick"] * 5 + ["halt", "tick", "tick"]:
            tree.tick_once() if step == "tick" else tree.halt_tree()
    except RuntimeError:
        pass  # a tree BT.CPP throws on: both throw at the same point
    time.sleep(0.03)
    logger.flush()
    del logger  # BT.CPP's writer thread writes the rest as the logger goes
    return path.read_bytes()


def without_times(data: bytes) -> tuple[str, list[tuple[int, int]]]:
    replay = read_btlog(data)
    return replay.xml, [(t.uid, t.status) for t in replay.transitions]


@st.composite
def annotated(draw, node: Node) -> Node:
    """``node`` with some nodes given condition scripts."""
    kids = tuple(draw(annotated(c)) for c in node.children)
    attrs = dict(node.attrs)
    if node.tag != "SubTree" and draw(st.integers(0, 3)) == 0:
        attrs.update(draw(st.lists(st.sampled_from(SCRIPTS), max_size=2)))
    return Node(node.tag, attrs, kids)


@settings(max_examples=150, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture])
@given(shapes(), st.data())
def test_the_same_btlog_as_btcpp(tmp_path, shape, data):
    doc, count = _document(data.draw(annotated(shape), label="tree"))
    scripts = data.draw(st.lists(SCRIPT, min_size=count, max_size=count), label="scripts")
    kinds = data.draw(st.lists(st.sampled_from("CAR"), min_size=count, max_size=count), label="kinds")
    palette = BUILTINS | [NodeModel(f"L{k}", "Action") for k in range(count)]
    text = to_xml(doc, palette)
    ours = without_times(run(behaviortree, text, scripts, kinds, tmp_path / "ours.btlog"))
    theirs = without_times(run(behaviortreepy, text, scripts, kinds, tmp_path / "theirs.btlog"))
    assert ours[0] == theirs[0], text
    assert ours[1] == theirs[1], text


PORTED = [("Switch6", {"variable": "{v}", **{f"case_{i}": str(i) for i in range(1, 7)}}, 7),
          ("Switch3", {"variable": "x", "case_2": "b", "case_3": "c"}, 4),
          ("SetBlackboard", {"value": "3", "output_key": "k"}, 0),
          ("Parallel", {"failure_count": "2"}, 2), ("Parallel", {}, 2),
          ("Precondition", {"if": "true", "else": "SUCCESS"}, 1),
          ("LoopInt", {"queue": "1;2", "value": "{x}", "if_empty": "FAILURE"}, 1),
          ("SubTree", {"ID": "Sub", "a": "1", "b": "{x}", "c": "{=}", "d": "{@y}", "_autoremap": "false"}, 0)]


@pytest.mark.parametrize("tag, attrs, kids", PORTED, ids=[p[0] for p in PORTED])
def test_ports_are_listed_as_btcpp_lists_them_whatever_order_the_file_wrote(tmp_path, tag, attrs, kids):
    for seed in range(6):
        order = list(attrs.items())
        random.Random(seed).shuffle(order)
        written = " ".join(f'{k}="{v}"' for k, v in order)
        children = "<AlwaysSuccess/>" * kids
        text = (f'<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main"><Sequence>'
                f"<{tag} {written}>{children}</{tag}></Sequence></BehaviorTree>"
                '<BehaviorTree ID="Sub"><AlwaysSuccess/></BehaviorTree></root>')
        logs = [without_times(run(bt, text, [], [], tmp_path / f"{bt.__name__}.btlog"))[0]
                for bt in (behaviortree, behaviortreepy)]
        assert logs[0] == logs[1], text


def test_the_builtin_models_are_btcpps(tmp_path):
    factory = behaviortreepy.BehaviorTreeFactory()
    tree = factory.create_tree_from_text('<root BTCPP_format="4"><BehaviorTree ID="M"><AlwaysSuccess/>'
                                         "</BehaviorTree></root>")
    logger = behaviortreepy.FileLogger(tree, str(tmp_path / "m.btlog"))
    del logger
    xml = read_btlog((tmp_path / "m.btlog").read_bytes()).xml
    found = {e.get("ID"): shape(e) for e in etree.fromstring(xml).find("TreeNodesModel")}
    assert found == {key: shape(e) for key, e in builtin_models().items()}


def shape(elem) -> tuple:
    """An element's tag, attributes in order, text and children, blanks between elements aside."""
    return elem.tag, list(elem.attrib.items()), (elem.text or "").strip(), [shape(c) for c in elem]


def test_libstdcxx_hashes_and_orders_as_measured():
    # BT.CPP's Switch6 lists its ports so (inserted variable, case_1 ... case_6 into a default map)
    assert list(UnorderedMap(["variable", *(f"case_{i}" for i in range(1, 7))])) == \
        ["case_5", "case_4", "case_6", "case_3", "case_2", "case_1", "variable"]
    assert list(UnorderedMap.from_list(["success_count", "failure_count"])) == ["failure_count", "success_count"]
    assert hash_string("") == 6142509188972423790  # std::hash<std::string>{}("") of libstdc++
    many = UnorderedMap(f"k{i}" for i in range(40))
    assert sorted(many) == sorted(f"k{i}" for i in range(40)) and many.buckets == 59


def test_a_btlog_is_read_back():
    data = (b"BTCPP4-FileLogger2\x01" + struct.pack("<i", 3) + b"<a>" + struct.pack("<q", 5)
            + (7).to_bytes(6, "little") + struct.pack("<HB", 2, 1))
    replay = read_btlog(data)
    assert (replay.xml, replay.start_usec, [(t.usec, t.uid, t.status) for t in replay.transitions]) == \
        ("<a>", 5, [(7, 2, 1)])
    with pytest.raises(Exception, match="cut short"):
        read_btlog(data[:-1])


# ---------------------------------------------------------------------------------------------- Groot2

GROOT_TREE = """<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main"><Sequence>
  <Script code="a:=1; b:='text'; c:=2.5; d:=-7; e:=300; big:=5000000000; neg:=-200"/>
  <SetBlackboard value="{a}" output_key="k"/><SubTree ID="S" x="{a}" name="sub"/><Go/></Sequence></BehaviorTree>
  <BehaviorTree ID="S"><Sequence><Script code="y:=x"/><Go/></Sequence></BehaviorTree></root>"""
HOOK = b'{"uid": 4, "position": 0, "mode": 1, "once": false, "enabled": true, "desired_status": "FAILURE"}'


def groot2_session(bt) -> list:
    """Groot2's requests to a publisher of ``GROOT_TREE`` by ``bt``, and what happened in between."""
    factory = bt.BehaviorTreeFactory()
    factory.register_simple_action("Go", lambda node: bt.NodeStatus.SUCCESS)
    tree = factory.create_tree_from_text(GROOT_TREE)
    port = free_ports(2)
    publisher = bt.Groot2Publisher(tree, port)
    with groot2_client(port) as (ask, _):
        replies = [ask("T"), ask("S"), len(ask("r", b"start"))]
        replies += [str(tree.tick_once()), ask("S")]
        moves = ask("t")[1]
        replies += [[(moves[i + 6:i + 8], moves[i + 8]) for i in range(0, len(moves), 9)], ask("B", b"Main;sub;nope"),
                    ask("D"), ask("Z"), ask("I", HOOK), ask("D"), str(tree.tick_once()),
                    ask("R", b'{"uid": 4, "position": 0}'), ask("R", b'{"uid": 4, "position": 0}'), str(tree.tick_once())]
    del publisher
    return replies


def test_groot2_gets_from_us_what_it_gets_from_btcpp():
    assert groot2_session(behaviortree) == groot2_session(behaviortreepy)


# ---------------------------------------------------------------------------------------------- runs

def test_a_run_in_our_runtime_logs_what_btcpp_logs_for_the_same_trees(root, palette):
    from abte_dsl.bt.xml import read_tree
    from abte_dsl.world.options import SimulationOptions
    from abte_dsl.world.scenario import read_scenario
    from abte_dsl.world.simulate import simulate

    scenario = read_scenario(root / "scenarios" / "disaster_rescue.xml")
    fixed = read_tree(root / "trees" / "examples" / "fixed_execution.xml", palette)
    logs = {}
    for runtime in ("ours", "btcpp"):
        result = simulate(scenario, {r.id: fixed for r in scenario.robots}, palette=palette,
                          options=SimulationOptions(runtime, btlog=True))
        logs[runtime] = {rid: without_times(data) for rid, data in result.btlogs}
    assert logs["ours"] == logs["btcpp"] and len(logs["ours"]) == len(scenario.robots)
    assert all(len(moves) > 100 for _, moves in logs["ours"].values())


def register_palette(factory, palette) -> None:
    """Every custom node of ``palette`` in BT.CPP, as a simple condition or action that succeeds."""
    for model in palette.custom():
        register = factory.register_simple_condition if model.kind == "Condition" else factory.register_simple_action
        register(model.id, lambda node: behaviortreepy.NodeStatus.SUCCESS)


def test_a_groot2_project_in_gives_the_teams_project_out_and_both_load_in_btcpp(root, tmp_path, monkeypatch):
    from click.testing import CliRunner

    from abte_dsl.bt.palettes import read_palette
    from abte_dsl.cli import main

    models = etree.tostring(etree.parse(str(root / "trees" / "nodes.xml")).getroot().find("TreeNodesModel"),
                            encoding="unicode")
    (tmp_path / "trees").mkdir()
    for name in ("command.xml", "greedy.xml"):
        (tmp_path / "trees" / name).write_text((root / "trees" / name).read_text())
    project = tmp_path / "trees" / "rescue.btproj"
    project.write_text(f'<root BTCPP_format="4" project_name="Rescue"><include path="command.xml"/>{models}</root>')
    palette = read_palette(project)
    assert "ExecutionBehaviors" in palette.trees and "MoveToTask" in palette
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["run", str(root / "scenarios" / "tiny.xml"), "--palette", str(project),
                                       "--command", str(tmp_path / "trees" / "command.xml"), "--no-images",
                                       "--out", str(out)])
    assert result.exit_code == 0, result.output
    robots = [p.stem for p in (out / "robots").glob("*.xml") if not p.stem.endswith(".team")]
    assert sorted(p.stem for p in (out / "robots").glob("*.btlog")) == sorted(robots)
    for folder, text in ((tmp_path / "trees", project.read_text()), (out, (out / "robots.btproj").read_text())):
        monkeypatch.chdir(folder)  # BT.CPP resolves a text's includes from the working folder
        factory = behaviortreepy.BehaviorTreeFactory()
        register_palette(factory, palette)
        factory.register_behavior_tree_from_text(text)
        names = factory.registered_behavior_trees()
        tree = factory.create_tree(names[0] if folder != out else f"{robots[0]}_ExecutionBehaviors")
        assert tree.tick_while_running() in (behaviortreepy.NodeStatus.SUCCESS, behaviortreepy.NodeStatus.FAILURE)
    assert sorted(names) == sorted([*robots, *(f"{r}_ExecutionBehaviors" for r in robots)])


def test_no_btlog_writes_none(root, tmp_path):
    from click.testing import CliRunner

    from abte_dsl.cli import main

    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["run", str(root / "scenarios" / "tiny.xml"), "--no-images", "--no-btlog",
                                       "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert not list((out / "robots").glob("*.btlog")) and (out / "robots.btproj").is_file()


def test_a_tree_given_alone_logs_as_btcpp_logs_it(root, palette):
    from abte_dsl.bt.xml import read_tree
    from abte_dsl.world.options import SimulationOptions
    from abte_dsl.world.scenario import read_scenario
    from abte_dsl.world.simulate import simulate

    scenario = read_scenario(root / "scenarios" / "tiny.xml")
    alone = read_tree(root / "trees" / "examples" / "fixed_execution.xml", palette).main_tree  # a Node, as a run gives
    logs = [{rid: without_times(data) for rid, data in simulate(scenario, {r.id: alone for r in scenario.robots},
            palette=palette, options=SimulationOptions(runtime, btlog=True)).btlogs} for runtime in ("ours", "btcpp")]
    assert logs[0] == logs[1]
    assert '<BehaviorTree ID="MainTree" _fullpath="">' in next(iter(logs[0].values()))[0]
