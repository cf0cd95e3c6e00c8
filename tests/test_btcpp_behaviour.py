"""BT.CPP's behaviour, case by case, run unchanged on the real ``behaviortreepy`` (BT.CPP 4.8.2) and on
``abte_dsl.behaviortree``: SubTree models, the ports a node really has, scripts over several lines, what a
tree does when it goes, BT.CPP's error texts and when it raises them, the loggers and the Groot2
publisher, and the files Groot2 writes (projects, palettes with models BT.CPP does not read)."""

from __future__ import annotations

import importlib
import struct
import time

import pytest
from conftest import free_ports, groot2_client

API = ["behaviortreepy", "abte_dsl.behaviortree"]


@pytest.fixture(params=API)
def bt(request):
    return importlib.import_module(request.param)


def xml(body: str, extra: str = "", root: str = 'BTCPP_format="4" main_tree_to_execute="Main"') -> str:
    return f'<root {root}><BehaviorTree ID="Main">{body}</BehaviorTree>{extra}</root>'


def board(tree) -> dict[str, str]:
    b = tree.root_blackboard()
    return {key: b.get_string(key) for key in sorted(b.get_keys())}


# ---------------------------------------------------------------------------------------------- SubTree models

SUBTREE_MODEL = """<root BTCPP_format="4">
  <TreeNodesModel>
    <SubTree ID="MySub">
      <input_port name="sub_in_value" default="42"/>
      <input_port name="sub_in_name"/>
      <output_port name="sub_out_result" default="{out_result}"/>
      <output_port name="sub_out_state"/>
    </SubTree>
  </TreeNodesModel>
  <BehaviorTree ID="MySub">
    <Sequence>
      <ScriptCondition code="sub_in_value==42 &amp;&amp; sub_in_name=='john'"/>
      <Script code="sub_out_result:=69; sub_out_state:='ACTIVE'"/>
    </Sequence>
  </BehaviorTree>
</root>"""


def main_tree(attributes: str) -> str:
    return f"""<root BTCPP_format="4"><BehaviorTree ID="MainTree"><Sequence>
      <Script code="in_name:= 'john' "/>
      <SubTree ID="MySub" {attributes}/>
    </Sequence></BehaviorTree></root>"""


def modelled(bt, attributes: str):
    """A factory with the model's file and a main tree calling ``MySub`` with ``attributes``."""
    factory = bt.BehaviorTreeFactory()
    factory.register_behavior_tree_from_text(SUBTREE_MODEL)
    factory.register_behavior_tree_from_text(main_tree(attributes))
    return factory


@pytest.mark.parametrize("attributes, expected", [
    ('sub_in_name="{in_name}" sub_out_state="{out_state}"', {"in_name": "john", "out_result": "69", "out_state": "ACTIVE"}),
    # _autoremap: no default is taken from the model
    ('_autoremap="true" sub_in_value="42" sub_in_name="john"', {"in_name": "john", "sub_out_result": "69",
                                                               "sub_out_state": "ACTIVE"}),
])
def test_a_subtree_model_gives_the_defaults_of_the_ports_left_out(bt, attributes, expected):
    factory = modelled(bt, attributes)
    tree = factory.create_tree("MainTree")
    assert tree.tick_while_running() == bt.NodeStatus.SUCCESS
    assert board(tree) == expected


def test_a_subtree_models_mandatory_port_must_be_remapped(bt):
    factory = modelled(bt, 'sub_out_state="{out_state}"')
    with pytest.raises(RuntimeError) as err:
        factory.create_tree("MainTree")
    assert str(err.value).startswith('In the <TreeNodesModel> the <Subtree ID="MySub"> is defining a mandatory port '
                                     "called [sub_in_name], but you are not remapping it")


def test_a_file_read_alone_has_its_own_subtree_models_only(bt):
    text = SUBTREE_MODEL.replace('<BehaviorTree ID="MySub">', '<BehaviorTree ID="Main"><SubTree ID="MySub" '
                                 'sub_in_name="john" sub_out_state="{state}"/></BehaviorTree><BehaviorTree ID="MySub">')
    text = text.replace('<root BTCPP_format="4">', '<root BTCPP_format="4" main_tree_to_execute="Main">')
    factory = bt.BehaviorTreeFactory()  # a tree may not outlive its factory in BT.CPP
    tree = factory.create_tree_from_text(text)
    assert tree.tick_once() == bt.NodeStatus.SUCCESS and board(tree) == {"out_result": "69", "state": "ACTIVE"}


# ---------------------------------------------------------------------------------------------- ports, scripts

def test_a_port_declared_only_in_the_files_model_is_not_a_port(bt):
    factory = bt.BehaviorTreeFactory()
    factory.register_simple_action("Open", lambda node: bt.NodeStatus.SUCCESS)
    model = '<TreeNodesModel><Action ID="Open"><input_port name="speed"/></Action></TreeNodesModel>'
    with pytest.raises(RuntimeError) as err:
        factory.create_tree_from_text(xml('\n<Open speed="2"/>', model))
    assert str(err.value).startswith("a port with name [speed] is found in the XML (<Open>, line 2) but not in the "
                                     "providedPorts() of its registered node type.")


def test_a_node_declared_only_in_the_files_model_is_not_a_node(bt):
    model = '<TreeNodesModel><Action ID="Open"/></TreeNodesModel>'
    with pytest.raises(RuntimeError) as err:
        bt.BehaviorTreeFactory().create_tree_from_text(xml("<Sequence><Open/></Sequence>", model))
    assert str(err.value).startswith("Error at line 4: -> Node not recognized: Open")


@pytest.mark.parametrize("code, expected", [
    ("A:=5;\nB:=6", {"A": "5", "B": "6"}),
    ("\n\nA:=5;\r\n\nB:=A \n+ 1\n", {"A": "5", "B": "6.000000"}),
    ("A:=\n5\n;B:=6", {"A": "5", "B": "6"}),
])
def test_a_newline_in_a_script_is_a_blank(bt, code, expected):
    code = code.replace("\n", "&#10;").replace("\r", "&#13;")
    factory = bt.BehaviorTreeFactory()
    tree = factory.create_tree_from_text(xml(f'<Script code="{code}"/>'))
    assert tree.tick_once() == bt.NodeStatus.SUCCESS and board(tree) == expected


@pytest.mark.parametrize("code", ["A:=5\nB:=6", "A:=5;\n"])
def test_statements_on_two_lines_still_need_their_semicolon(bt, code):
    with pytest.raises(RuntimeError):
        bt.BehaviorTreeFactory().create_tree_from_text(xml(f'<Script code="{code.replace(chr(10), "&#10;")}"/>'))


# ---------------------------------------------------------------------------------------------- trees, boards

def test_a_tree_that_goes_halts_its_running_nodes(bt):
    halted = []
    factory = bt.BehaviorTreeFactory()
    factory.register_simple_stateful_action("Work", lambda node: bt.NodeStatus.RUNNING,
                                            lambda node: bt.NodeStatus.RUNNING, lambda node: halted.append(node.name()))
    tree = factory.create_tree_from_text(xml('<Sequence><Work name="w1"/></Sequence>'))
    assert tree.tick_once() == bt.NodeStatus.RUNNING
    del tree
    assert halted == ["w1"]


@pytest.mark.parametrize("set_value, expected", [
    (lambda b: b.set_double("k", -1.0), "Value is negative and can't be converted to unsigned"),
    (lambda b: b.set_int("k", -1), "Value is negative and can't be converted to unsigned"),
    (lambda b: b.set_int("k", 2), "Implicit casting to bool is not allowed"),
    (lambda b: b.set_string("k", "true"), "[Any::convert]: no known safe conversion between [std::string] and [bool]"),
    (lambda b: b.set_double("k", 0.5), True),
    (lambda b: b.set_double("k", 2.0), True),
    (lambda b: b.set_int("k", 0), False),
])
def test_get_bool_casts_as_any_cast(bt, set_value, expected):
    b = bt.Blackboard.create()
    set_value(b)
    if isinstance(expected, bool):
        assert b.get_bool("k") is expected
    else:
        with pytest.raises(RuntimeError, match=expected.replace("[", r"\[").replace("]", r"\]")):
            b.get_bool("k")


def test_registered_trees_are_those_registered_in_order_of_their_ids(bt):
    factory = bt.BehaviorTreeFactory()
    factory.create_tree_from_text(xml("<AlwaysSuccess/>"))
    assert factory.registered_behavior_trees() == []
    factory.register_behavior_tree_from_text('<root BTCPP_format="4"><BehaviorTree ID="Zed"><AlwaysSuccess/>'
                                             '</BehaviorTree><BehaviorTree ID="Abc"><AlwaysSuccess/></BehaviorTree></root>')
    assert factory.registered_behavior_trees() == ["Abc", "Zed"]
    with pytest.raises(RuntimeError, match="Can't find a tree with name: Abc"):
        factory.create_tree_from_text(xml('<SubTree ID="Abc"/>'))  # a text is read on its own


def test_nodes_have_their_uid_status_type_and_full_path(bt):
    seen = []

    def go(node):
        seen.append((node.name(), node.uid(), node.full_path(), node.status(), node.type()))
        return bt.NodeStatus.SUCCESS

    factory = bt.BehaviorTreeFactory()
    factory.register_simple_action("Go", go)
    tree = factory.create_tree_from_text(xml(
        '<Sequence><Script code="a:=1"/><SubTree ID="S"/><SubTree ID="S" name="second"/><Go name="top"/></Sequence>',
        '<BehaviorTree ID="S"><Sequence><Go/><Go name="named"/></Sequence></BehaviorTree>'))
    root = tree.root_node()
    assert (root.name(), root.uid(), root.full_path(), root.status(), root.type()) == (
        "Sequence", 1, "Sequence::1", bt.NodeStatus.IDLE, bt.NodeType.CONTROL)
    assert tree.tick_once() == bt.NodeStatus.SUCCESS
    running, action = bt.NodeStatus.RUNNING, bt.NodeType.ACTION
    assert seen == [("Go", 5, "S::3/Go::5", running, action), ("named", 6, "S::3/named", running, action),
                    ("Go", 9, "second/Go::9", running, action), ("named", 10, "second/named", running, action),
                    ("top", 11, "top", running, action)]


# ---------------------------------------------------------------------------------------------- error texts

@pytest.mark.parametrize("body, extra, expected", [
    ("<Unknown/>", "", "Error at line 3: -> Node not recognized: Unknown"),
    ("<Sequence>\n<Inverter/></Sequence>", "", "Error at line 4: -> The node 'Inverter' must have exactly 1 child"),
    ("<Sequence/>", "", "Error at line 3: -> The node 'Sequence' must have 1 or more children"),
    ("<AlwaysSuccess><AlwaysSuccess/></AlwaysSuccess>", "", "Error at line 3: -> The node 'AlwaysSuccess' must not "
                                                            "have any child"),
    ('<AlwaysSuccess speed="2"/>', "", "a port with name [speed] is found in the XML (<AlwaysSuccess>, line 1) but not "
                                       "in the providedPorts() of its registered node type."),
    ('<Repeat num_cycles="lots"><AlwaysSuccess/></Repeat>', "", 'The port with name "num_cycles" and value "lots" can '
                                                                "not be converted to int"),
    ('<Timeout msec="-1"><AlwaysSuccess/></Timeout>', "", 'The port with name "msec" and value "-1" can not be '
                                                          "converted to unsigned int"),
    ('<SubTree ID="Nope"/>', "", "Can't find a tree with name: Nope"),
    ("<Script/>", "", "Missing port [code] in Script"),
    ('<Script code="{x}"/>', "", "Missing port [code] in Script"),
    ("<Precondition><AlwaysSuccess/></Precondition>", "", "Missing parameter [if] in Precondition"),
    ("<Action/>", "", "Error at line 3: -> The tag <Action> must have the attribute [ID]"),
    ("<AlwaysSuccess/>", '<BehaviorTree ID="S"><AlwaysSuccess/><AlwaysSuccess/></BehaviorTree>',
     "Error at line 5: -> The tag <BehaviorTree> with ID 'S' must have exactly 1 child"),
    ("<AlwaysSuccess/>", '<BehaviorTree ID="Sequence"><AlwaysSuccess/></BehaviorTree>',
     "Error at line 5: -> The attribute [ID] of tag <BehaviorTree> must not use the name of a registered Node"),
    ("<AlwaysSuccess/>", "<TreeNodesModel/><TreeNodesModel/>",
     "Error at line 6: ->  Only a single node <TreeNodesModel> is supported"),
])
def test_what_btcpp_refuses_at_load_is_refused_with_its_text(bt, body, extra, expected):
    with pytest.raises(RuntimeError) as err:
        bt.BehaviorTreeFactory().create_tree_from_text(xml(body, extra))
    assert str(err.value).startswith(expected)


@pytest.mark.parametrize("body, expected", [
    ("<IfThenElse><AlwaysSuccess/></IfThenElse>", "IfThenElseNode must have either 2 or 3 children"),
    ("<WhileDoElse><AlwaysSuccess/></WhileDoElse>", "WhileDoElseNode must have either 2 or 3 children"),
    ('<Switch2 variable="1" case_1="1" case_2="2"><AlwaysSuccess/></Switch2>',
     "Wrong number of children in SwitchNode; must be (num_cases + default)"),
    ('<Parallel success_count="3"><AlwaysSuccess/><AlwaysSuccess/></Parallel>',
     "Number of children is less than threshold. Can never succeed."),
    ('<Parallel failure_count="3"><AlwaysSuccess/><AlwaysSuccess/></Parallel>',
     "Number of children is less than threshold. Can never fail."),
    ("<Repeat><AlwaysSuccess/></Repeat>", "Missing parameter [num_cycles] in RepeatNode"),
    ("<RetryUntilSuccessful><AlwaysSuccess/></RetryUntilSuccessful>", "Missing parameter [num_attempts] in RetryNode"),
    ("<Timeout><AlwaysSuccess/></Timeout>", "Missing parameter [msec] in TimeoutNode"),
    ("<Delay><AlwaysSuccess/></Delay>", "Missing parameter [delay_msec] in DelayNode"),
    ("<Sleep/>", "Missing parameter [msec] in SleepNode"),
    ('<Repeat num_cycles="{n}"><AlwaysSuccess/></Repeat>', "Missing parameter [num_cycles] in RepeatNode"),
    ('<Script code="x = 1"/>', "Error in script [x = 1]"),
    ('<ScriptCondition code="-1"/>', "Value is negative and can't be converted to unsigned"),
])
def test_what_btcpp_refuses_at_the_first_tick_loads_and_fails_then(bt, body, expected):
    factory = bt.BehaviorTreeFactory()
    tree = factory.create_tree_from_text(xml(f'<Sequence><Script code="before:=1"/>{body}</Sequence>'))
    with pytest.raises(RuntimeError) as err:
        tree.tick_once()
    assert str(err.value).startswith(expected)
    assert tree.root_blackboard().get_string("before") == "1"  # the nodes before it ran


# ---------------------------------------------------------------------------------------------- loggers

LOGGED = xml('<Sequence><Go/><SubTree ID="S" name="sub"/><Inverter><Ok/></Inverter></Sequence>',
             '<BehaviorTree ID="S"><Script code="a:=1"/></BehaviorTree>')


def logged_factory(bt):
    factory = bt.BehaviorTreeFactory()
    factory.register_simple_action("Go", lambda node: bt.NodeStatus.SUCCESS)
    factory.register_simple_condition("Ok", lambda node: bt.NodeStatus.SUCCESS)
    return factory


def test_the_console_logger_prints_every_status_change(bt, capfd):
    factory = logged_factory(bt)
    tree = factory.create_tree_from_text(LOGGED)
    logger = bt.StdCoutLogger(tree)
    assert tree.tick_once() == bt.NodeStatus.FAILURE
    logger.flush()
    lines = [line.split("]: ", 1)[1] for line in capfd.readouterr().out.splitlines()]
    plain = [line.replace("\x1b[36m", "").replace("\x1b[33m", "").replace("\x1b[32m", "").replace("\x1b[31m", "")
             .replace("\x1b[0m", "").split() for line in lines]
    assert plain[:4] == [["Sequence", "IDLE", "->", "RUNNING"], ["Go", "IDLE", "->", "RUNNING"],
                         ["Go", "RUNNING", "->", "SUCCESS"], ["sub", "IDLE", "->", "RUNNING"]]
    assert plain[-2:] == [["Sequence", "RUNNING", "->", "FAILURE"], ["Sequence", "FAILURE", "->", "IDLE"]]
    assert lines[1].startswith("Go                        \x1b[36mIDLE\x1b[0m -> \x1b[33mRUNNING\x1b[0m")
    logger.set_enabled(False)
    tree.tick_once()
    assert capfd.readouterr().out == ""


def test_the_file_logger_writes_a_btlog(bt, tmp_path):
    factory = logged_factory(bt)
    tree = factory.create_tree_from_text(LOGGED)
    with pytest.raises(RuntimeError, match=r"FileLogger2: the file extension must be \[.btlog\]"):
        bt.FileLogger(tree, str(tmp_path / "log.txt"))
    logger = bt.FileLogger(tree, str(tmp_path / "run.btlog"))
    tree.tick_once()
    time.sleep(0.05)  # BT.CPP writes from a thread of its own
    logger.flush()
    data = (tmp_path / "run.btlog").read_bytes()
    assert data.startswith(b"BTCPP4-FileLogger2\x01")
    (size,) = struct.unpack_from("<i", data, 19)
    text = data[23:23 + size].decode()
    assert text.startswith('<root BTCPP_format="4">\n    <BehaviorTree ID="Main" _fullpath="">\n')
    assert '<SubTree ID="S" _fullpath="sub" _uid="3"/>' in text and '<Action ID="Go"/>' in text
    records = data[23 + size + 8:]
    transitions = [(int.from_bytes(records[i + 6:i + 8], "little"), records[i + 8]) for i in range(0, len(records), 9)]
    assert transitions[:3] == [(1, 1), (2, 1), (2, 2)]


def test_the_groot2_publisher_answers_as_groot2_expects(bt):
    factory = logged_factory(bt)
    tree = factory.create_tree_from_text(LOGGED)
    port = free_ports(2)
    publisher = bt.Groot2Publisher(tree, port)
    with groot2_client(port) as (ask, _):
        head, body = ask("T")
        assert head[:6] == struct.pack("<BBI", 2, ord("T"), 7) and len(head) == 22
        assert body.decode().startswith('<root BTCPP_format="4">\n    <BehaviorTree ID="Main" _fullpath="">')
        tree.tick_once()
        head, statuses = ask("S")
        by_uid = {struct.unpack_from("<H", statuses, i)[0]: statuses[i + 2] for i in range(0, len(statuses), 3)}
        assert by_uid == {1: 13, 2: 12, 3: 12, 4: 12, 5: 13, 6: 12}  # IDLE after FAILURE (10 + 3), SUCCESS
    del publisher


# ---------------------------------------------------------------------------------------------- Groot2's files

def test_a_groot2_project_loads_as_btcpp_loads_it(bt, tmp_path, monkeypatch):
    (tmp_path / "main.xml").write_text(xml('<SubTree ID="Sub"/>').replace("<root ", '<root project_name="x" '))
    (tmp_path / "sub.xml").write_text('<root BTCPP_format="4"><BehaviorTree ID="Sub"><Script code="s:=2"/>'
                                      "</BehaviorTree></root>")
    project = ('<root BTCPP_format="4" project_name="Rescue"><include path="main.xml"/><include path="sub.xml"/>'
               '<TreeNodesModel><Control ID="Custom"><bidirectional_port name="a"/><input_port/></Control>'
               '<Action ID="Bad?"/><Foo/></TreeNodesModel></root>')
    (tmp_path / "project.btproj").write_text(project)
    monkeypatch.chdir(tmp_path)  # BT.CPP resolves a text's includes from the working folder
    factory = bt.BehaviorTreeFactory()
    factory.register_behavior_tree_from_text(project)
    assert factory.registered_behavior_trees() == ["Main", "Sub"]
    tree = factory.create_tree("Main")
    assert tree.tick_once() == bt.NodeStatus.SUCCESS and board(tree) == {}
    tree = factory.create_tree("Sub")
    assert tree.tick_once() == bt.NodeStatus.SUCCESS and board(tree) == {"s": "2"}

