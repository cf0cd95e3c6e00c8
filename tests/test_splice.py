"""Splicing keeps every command node, fills the one slot, and yields a file the real BT.CPP runs."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from test_btxml import load_in_btcpp, nodes

from abte_dsl.bt import xml as btxml
from abte_dsl.bt.splice import find_slot, splice
from abte_dsl.bt.tree import Node
from abte_dsl.cli import main
from abte_dsl.errors import AbteError

ROOT = Path(__file__).resolve().parent.parent
COMMAND = ROOT / "trees" / "command.xml"
FIXED = ROOT / "trees" / "examples" / "fixed_execution.xml"


@pytest.fixture(scope="module")
def command(palette):
    return btxml.read_tree(COMMAND, palette)


def test_command_tree_has_one_empty_slot(command):
    assert find_slot(command).get("ID") == "ExecutionBehaviors"
    assert command.tree("ExecutionBehaviors") == Node("AlwaysSuccess", {"name": "EmptySlot"})


@settings(max_examples=40)
@given(nodes([]))
def test_splice_keeps_every_command_node_and_fills_the_slot(palette, command, subtree):
    final = splice(command, subtree, palette)
    assert final.tree("Command") == command.tree("Command")
    assert final.tree("ExecutionBehaviors") == subtree
    load_in_btcpp(btxml.to_xml(final, palette), palette)


@pytest.mark.parametrize("xml, message", [
    ('<root BTCPP_format="4"><BehaviorTree ID="C"><GetTasks/></BehaviorTree></root>', "has no <SubTree"),
    ('<root BTCPP_format="4" main_tree_to_execute="C"><BehaviorTree ID="C"><Sequence><SubTree ID="ExecutionBehaviors"/>'
     '<SubTree ID="ExecutionBehaviors"/></Sequence></BehaviorTree><BehaviorTree ID="ExecutionBehaviors">'
     '<AlwaysSuccess/></BehaviorTree></root>', "appears 2 times"),
])
def test_bad_command_trees(palette, xml, message):
    with pytest.raises(AbteError, match=message):
        splice(btxml.parse_tree(xml, palette=palette), Node("GetTasks"), palette)


def test_subtree_must_use_palette_nodes(palette, command):
    with pytest.raises(AbteError, match="unknown node <Teleport>"):
        splice(command, Node("Sequence", (), [Node("Teleport")]), palette)
    with pytest.raises(AbteError, match="needs exactly 1 child"):
        splice(command, Node("Inverter"), palette)


def test_splice_command_with_fragment_and_document(tmp_path, palette):
    fragment = tmp_path / "evolved.xml"
    fragment.write_text("<Sequence><GetTasks/><MoveToTask/></Sequence>")
    expected = {fragment: btxml.parse_fragment(fragment.read_text(), palette),
                FIXED: btxml.read_tree(FIXED, palette).main_tree}
    for subtree, tree in expected.items():
        out = tmp_path / f"final_{subtree.stem}.xml"
        result = CliRunner().invoke(main, ["splice", str(COMMAND), str(subtree), "-o", str(out)])
        assert result.exit_code == 0, result.stderr
        assert btxml.read_tree(out, palette).tree("ExecutionBehaviors") == tree
        load_in_btcpp(out.read_text(), palette)
