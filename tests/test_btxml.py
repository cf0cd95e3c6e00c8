"""BT.CPP v4 XML: reading both syntaxes, canonical writing, round trips, and the real BT.CPP as oracle."""

from __future__ import annotations

import behaviortreepy as btpy
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from abte_dsl.bt import xml as btxml
from abte_dsl.bt.nodes import BUILTINS
from abte_dsl.bt.tree import Node
from abte_dsl.bt.xml import Document, parse_fragment, parse_tree, to_xml
from abte_dsl.errors import AbteError

COMPACT = """<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <CheckState/>
      <Fallback>
        <MoveToTask/>
        <Sequence>
          <IsBlocked/>
          <AvoidObstacle/>
        </Sequence>
      </Fallback>
      <SubTree ID="Work" _autoremap="true"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Work">
    <Repeat num_cycles="2">
      <ExecuteSearch/>
    </Repeat>
  </BehaviorTree>
</root>
"""

EXPLICIT = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Control ID="Sequence">
      <Action ID="CheckState"/>
      <Control ID="Fallback">
        <Action ID="MoveToTask"/>
        <Control ID="Sequence"><Condition ID="IsBlocked"/><Action ID="AvoidObstacle"/></Control>
      </Control>
      <SubTree ID="Work" _autoremap="true"/>
    </Control>
  </BehaviorTree>
  <BehaviorTree ID="Work"><Decorator ID="Repeat" num_cycles="2"><Action ID="ExecuteSearch"/></Decorator></BehaviorTree>
  <TreeNodesModel><Action ID="Unused"/></TreeNodesModel>
</root>"""


def load_in_btcpp(xml: str, palette):
    """Load ``xml`` in the real BT.CPP with every custom palette node registered (returns the factory too:
    it must outlive the tree)."""
    factory = btpy.BehaviorTreeFactory()
    for model in palette.custom():
        register = factory.register_simple_condition if model.kind == "Condition" else factory.register_simple_action
        register(model.id, lambda node: btpy.NodeStatus.SUCCESS)
    return factory, factory.create_tree_from_text(xml)


def test_explicit_and_compact_syntax_read_the_same(palette):
    compact, explicit = parse_tree(COMPACT, palette=palette), parse_tree(EXPLICIT, palette=palette)
    assert compact.trees == explicit.trees and compact.main == explicit.main == "Main"
    assert [m.id for m in explicit.models] == ["Unused"]


def test_canonical_output_is_compact_with_a_nodes_model(palette):
    out = to_xml(parse_tree(EXPLICIT, palette=palette), palette)
    assert "<Action ID=" not in out.split("<TreeNodesModel>")[0]
    model = out.split("<TreeNodesModel>")[1]
    for node in ("CheckState", "MoveToTask", "AvoidObstacle", "ExecuteSearch", "Unused"):
        assert f'<Action ID="{node}"' in model
    assert '<Condition ID="IsBlocked"' in model and out.count("<TreeNodesModel>") == 1
    assert out == to_xml(parse_tree(out, palette=palette), palette)


def test_file_declares_its_own_nodes():
    doc = parse_tree('<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence><Foo/><Bar/></Sequence>'
                     '</BehaviorTree><TreeNodesModel><Action ID="Foo"><input_port name="goal" type="int"/>'
                     '</Action><Condition ID="Bar"/></TreeNodesModel></root>')
    assert doc.palette()["Foo"].port("goal").type == "int" and doc.palette()["Bar"].kind == "Condition"
    with pytest.raises(AbteError, match="unknown node <Foo>"):
        parse_tree('<root BTCPP_format="4"><BehaviorTree ID="M"><Foo/></BehaviorTree></root>')


def test_includes_resolve_relative_to_the_including_file(tmp_path, palette):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "work.xml").write_text(
        '<root BTCPP_format="4"><BehaviorTree ID="Work"><ExecuteSearch/></BehaviorTree></root>')
    main = tmp_path / "main.xml"
    main.write_text('<root BTCPP_format="4" main_tree_to_execute="Main"><include path="sub/work.xml"/>'
                    '<BehaviorTree ID="Main"><SubTree ID="Work"/></BehaviorTree></root>')
    doc = btxml.read_tree(main, palette)
    assert set(doc.all_trees()) == {"Work", "Main"} and doc.includes[0][0] == "sub/work.xml"
    assert '<include path="sub/work.xml"/>' in to_xml(doc, palette)


def test_include_cycle_is_an_error(tmp_path, palette):
    (tmp_path / "a.xml").write_text('<root BTCPP_format="4"><include path="b.xml"/></root>')
    (tmp_path / "b.xml").write_text('<root BTCPP_format="4"><include path="a.xml"/></root>')
    with pytest.raises(AbteError, match="includes itself"):
        btxml.read_tree(tmp_path / "a.xml", palette)


def test_fragment_is_one_checked_node(palette):
    node = parse_fragment("<Sequence><GetTasks/><Inverter><IsBlocked/></Inverter></Sequence>", palette)
    assert node.size() == 4
    with pytest.raises(AbteError, match="needs exactly 1 child"):
        parse_fragment("<Inverter><IsBlocked/><IsSearch/></Inverter>", palette)


def test_attribute_values_are_escaped_and_read_back(palette):
    doc = btxml.document(Node("Script", {"code": "msg:='a<b & \"c\"'; x:=1\n"}))
    assert parse_tree(to_xml(doc)) == doc


def test_write_tree_is_atomic(tmp_path, palette):
    target = tmp_path / "out.xml"
    btxml.write_tree(parse_tree(COMPACT, palette=palette), target, palette)
    assert target.read_text().startswith("<?xml") and list(tmp_path.iterdir()) == [target]


# ---- built-in palette against the real BT.CPP -------------------------------------------------------

PORT_VALUES = {"int": "2", "bool": "true", "NodeStatus": "SUCCESS", "unsigned int": "10"}
SPECIAL = {"code": "x:=1", "if": "true", "variable": "{v}", "queue": "1;2;3", "value": "{out}",
           "entry": "{e}", "output_key": "k", "key": "k", "case_1": "a", "case_2": "b", "case_3": "c",
           "case_4": "d", "case_5": "e", "case_6": "f", "success_count": "1", "failure_count": "1"}


@pytest.mark.parametrize("model", [m for m in BUILTINS.values() if m.id != "SubTree"], ids=lambda m: m.id)
def test_every_builtin_and_its_ports_load_in_btcpp(model):
    attrs = {p.name: SPECIAL.get(p.name, PORT_VALUES.get(p.type or "", "x")) for p in model.ports}
    if model.id == "LoopBool":
        attrs["queue"] = "true;false"
    least, _ = model.children_range
    node = Node(model.id, attrs, [Node("AlwaysSuccess")] * least)
    load_in_btcpp(to_xml(btxml.document(node)), BUILTINS)


# ---- round trips on random documents ----------------------------------------------------------------

LEAVES = ["GetTasks", "MoveToTask", "IsBlocked", "AvoidObstacle", "AlwaysSuccess", "AlwaysFailure"]
CONTROLS = ["Sequence", "SequenceWithMemory", "ReactiveSequence", "Fallback", "ReactiveFallback", "ParallelAll"]
DECORATORS = {"Inverter": {}, "ForceSuccess": {}, "ForceFailure": {}, "KeepRunningUntilFailure": {},
              "Repeat": {"num_cycles": "3"}, "RetryUntilSuccessful": {"num_attempts": "2"},
              "RunOnce": {"then_skip": "false"}}
names = st.sampled_from(["", "a", "step one", "x-1"])


def nodes(subtrees: list[str]):
    leaf = st.builds(lambda tag, name: Node(tag, {"name": name} if name else {}), st.sampled_from(LEAVES), names)
    if subtrees:
        leaf = leaf | st.sampled_from(subtrees).map(lambda i: Node("SubTree", {"ID": i, "_autoremap": "true"}))

    def extend(children):
        control = st.builds(lambda tag, kids: Node(tag, {}, kids), st.sampled_from(CONTROLS),
                            st.lists(children, min_size=1, max_size=4))
        decorator = st.builds(lambda tag, kid: Node(tag, DECORATORS[tag], [kid]), st.sampled_from(sorted(DECORATORS)),
                              children)
        parallel = st.lists(children, min_size=1, max_size=4).flatmap(lambda kids: st.builds(
            lambda s, f: Node("Parallel", {"success_count": str(s), "failure_count": str(f)}, kids),
            st.integers(1, len(kids)), st.integers(1, len(kids))))
        return control | decorator | parallel

    return st.recursive(leaf, extend, max_leaves=12)


@st.composite
def documents(draw) -> Document:
    count = draw(st.integers(1, 3))
    ids = [f"Tree{i}" for i in range(count)]
    trees = tuple(Node("BehaviorTree", {"ID": tree_id}, [draw(nodes(ids[i + 1:]))]) for i, tree_id in enumerate(ids))
    return Document(trees, ids[0])


@settings(max_examples=150)
@given(documents())
def test_round_trip_and_fixed_point(palette, doc):
    text = to_xml(doc, palette)
    again = parse_tree(text, palette=palette)
    assert again.trees == doc.trees and again.main == doc.main
    assert to_xml(again, palette) == text


@settings(max_examples=60)
@given(documents())
def test_every_canonical_file_loads_in_btcpp(palette, doc):
    load_in_btcpp(to_xml(doc, palette), palette)


def test_fmt_keeps_comments_and_model_attributes_it_does_not_read():
    from pathlib import Path

    text = (Path(__file__).parent / "data" / "commented_tree.xml").read_text()
    out = to_xml(parse_tree(text))
    for kept in ("<!-- a file header -->", "<!-- the main tree -->", "<!-- first -->", "<!-- after the script -->",
                 "<!-- trailing in fallback -->", "<!-- models -->", "<!-- the end -->",
                 '<Action ID="Work" editable="true"/>'):
        assert kept in out
    assert out.index("<!-- before fallback -->") < out.index("<Fallback>") < out.index("<!-- trailing in fallback")
    assert to_xml(parse_tree(out)) == out
    btpy.BehaviorTreeFactory().create_tree_from_text(out)


# ---------------------------------------------------------------------------------------------- Groot2's files

BIG_PALETTE = """<root BTCPP_format="4">
  <TreeNodesModel>
    <Control ID="Pipeline"><bidirectional_port name="bus"/><input_port name="rate" default="2"/></Control>
    <Action ID="Drive"><input_port name="speed"/><input_port/></Action>
    <Action ID="Bad?"/>
    <Foo ID="Unknown"/>
    <Condition ID="Ready"/>
  </TreeNodesModel>
</root>
"""


def test_a_palette_with_models_btcpp_does_not_read_is_read_as_far_as_it_can_be(tmp_path):
    from abte_dsl.bt.palettes import read_palette

    (tmp_path / "big.xml").write_text(BIG_PALETTE)
    palette = read_palette(tmp_path / "big.xml")
    assert [p.name for p in palette["Pipeline"].ports] == ["rate"] and palette["Drive"].port("speed")
    assert "Ready" in palette and "Bad?" not in palette and "Unknown" not in palette
    doc = parse_tree('<root BTCPP_format="4"><BehaviorTree ID="M"><Pipeline rate="3"><Drive speed="1"/><Ready/>'
                     "</Pipeline></BehaviorTree></root>", palette=palette)
    kept = to_xml(doc, palette)
    assert '<bidirectional_port name="bus"/>' in kept and "<Drive speed=\"1\"/>" in kept


def test_a_files_own_odd_models_are_warnings_and_kept_by_fmt():
    text = BIG_PALETTE.replace("<root BTCPP_format=\"4\">", '<root BTCPP_format="4" project_name="P" editor="x">'
                               ).replace("  <TreeNodesModel>", '  <BehaviorTree ID="M"><Ready/></BehaviorTree>\n  <TreeNodesModel>')
    doc = parse_tree(text)
    assert [w.split(": warning: ")[1].split(" (")[0].split(";")[0] for w in doc.warnings] == [
        "unknown attribute 'editor' on <root>", "<bidirectional_port> is not a port in the model of <Pipeline>",
        "<input_port> has no name in the model of <Drive>", "node ID 'Bad?' contains forbidden character(s) ?",
        "<Foo> is not a node kind"]
    again = parse_tree(to_xml(doc))
    assert again.attributes == (("project_name", "P"), ("editor", "x")) and again.models == doc.models
    assert to_xml(again) == to_xml(doc)


def test_a_groot2_project_is_a_palette_with_its_files_trees(tmp_path):
    from abte_dsl.bt.palettes import read_palette

    (tmp_path / "sub.xml").write_text('<root BTCPP_format="4"><BehaviorTree ID="Sub"><Ready/></BehaviorTree></root>')
    (tmp_path / "p.btproj").write_text('<root BTCPP_format="4" project_name="P"><include path="sub.xml"/>'
                                       '<TreeNodesModel><Condition ID="Ready"/></TreeNodesModel></root>')
    palette = read_palette(tmp_path / "p.btproj")
    assert "Ready" in palette and list(palette.trees) == ["Sub"]
    doc = parse_tree('<root BTCPP_format="4"><BehaviorTree ID="M"><SubTree ID="Sub"/></BehaviorTree></root>',
                     palette=palette)
    from abte_dsl import runtime
    tree = runtime.load(doc, {"Ready": lambda: runtime.Status.SUCCESS}, palette)
    assert tree.tick_once() is runtime.Status.SUCCESS
    with pytest.raises(AbteError, match="names no tree"):
        parse_tree('<root BTCPP_format="4"><BehaviorTree ID="M"><SubTree ID="Sub"/></BehaviorTree></root>')


def test_abte_check_and_fmt_take_a_groot2_project(tmp_path):
    from click.testing import CliRunner

    from abte_dsl.cli import main

    (tmp_path / "sub.xml").write_text('<root BTCPP_format="4"><BehaviorTree ID="Sub"><Ready/></BehaviorTree>'
                                      '<TreeNodesModel><Condition ID="Ready"/></TreeNodesModel></root>')
    (tmp_path / "p.btproj").write_text('<root BTCPP_format="4" project_name="P"><include path="sub.xml"/></root>')
    result = CliRunner().invoke(main, ["check", str(tmp_path / "p.btproj")])
    assert result.exit_code == 0 and result.output.endswith("p.btproj: ok\n"), result.output
    result = CliRunner().invoke(main, ["fmt", str(tmp_path / "p.btproj")])
    assert result.output.startswith('<?xml version="1.0" encoding="UTF-8"?>\n<root BTCPP_format="4" project_name="P">\n'
                                    '  <include path="sub.xml"/>\n')
