from __future__ import annotations

import pytest

from abte_dsl.bt.tree import Node

LEAF = Node("GetTasks")
TREE = Node("Sequence", {"name": "root"}, [
    Node("CheckState"),
    Node("Fallback", (), [Node("MoveToTask"), Node("Sequence", (), [Node("IsBlocked"), Node("AvoidObstacle")])]),
    Node("ReachLocation"),
])


def test_attributes_are_kept_in_canonical_order():
    node = Node("SubTree", {"_uid": "7", "goal": "{g}", "name": "n", "ID": "Sub", "_autoremap": "true"})
    assert [k for k, _ in node.attrs] == ["ID", "name", "goal", "_autoremap", "_uid"]
    assert node.ports == {"goal": "{g}"}
    assert node.get("ID") == "Sub" and node.get("missing", "x") == "x"


@pytest.mark.parametrize("tree, depth, width, size", [
    (LEAF, 1, 1, 1),
    (TREE, 4, 3, 8),
    (Node("Inverter", (), [Node("Inverter", (), [LEAF])]), 3, 1, 3),
])
def test_shape_measures(tree, depth, width, size):
    assert (tree.depth(), tree.width(), tree.size()) == (depth, width, size)


def test_walk_is_depth_first_preorder_with_paths():
    assert [n.tag for n in TREE.walk()] == [
        "Sequence", "CheckState", "Fallback", "MoveToTask", "Sequence", "IsBlocked", "AvoidObstacle", "ReachLocation"]
    assert dict((n.tag, p) for p, n in TREE.walk_paths())["AvoidObstacle"] == (1, 1, 1)


def test_find_and_replace_leave_the_original_alone():
    path, found = TREE.find_paths("IsBlocked")[0]
    assert found == TREE.at(path) and TREE.find(lambda n: n.tag.startswith("Avoid")).tag == "AvoidObstacle"
    changed = TREE.replace(path, Node("IsSearch"))
    assert changed.at(path).tag == "IsSearch" and TREE.at(path).tag == "IsBlocked"
    assert TREE.find("Nope") is None and len(TREE.find_all("Sequence")) == 2


def test_equality_ignores_source_position():
    from abte_dsl.errors import Position
    assert Node("A", pos=Position("a.xml", 3, 4)) == Node("A") and hash(Node("A", pos=Position("x", 1, 1))) == hash(Node("A"))


def test_networkx_view():
    graph = TREE.to_graph()
    assert graph.number_of_nodes() == TREE.size() and graph.number_of_edges() == TREE.size() - 1
    assert graph.nodes["0.1.1.1"]["tag"] == "AvoidObstacle"
    assert sorted(graph.successors("0")) == ["0.0", "0.1", "0.2"]
