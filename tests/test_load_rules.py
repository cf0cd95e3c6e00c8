"""BT.CPP's load rules, file for file: what the real BT.CPP (``behaviortreepy``) loads, the reader accepts;
what it refuses at load, the reader refuses with a position. Each case is run through both."""

from __future__ import annotations

import behaviortreepy as btpy
import pytest

from abte_dsl.bt.xml import parse_tree, to_xml
from abte_dsl.errors import AbteError


def root(body: str, attrs: str = 'BTCPP_format="4"') -> str:
    return f"<root {attrs}>{body}</root>"


def tree(body: str, extra: str = "") -> str:
    return root(f'<BehaviorTree ID="Main">{body}</BehaviorTree>{extra}')


CASES = [
    root("<BehaviorTree><AlwaysSuccess/></BehaviorTree>"),
    root("<BehaviorTree><AlwaysSuccess/></BehaviorTree><TreeNodesModel/>"),
    root('<BehaviorTree ID="A"><AlwaysSuccess/></BehaviorTree><BehaviorTree ID="B"><AlwaysFailure/></BehaviorTree>'),
    root('<BehaviorTree ID="A"><SubTree ID="B" x="{y}"/></BehaviorTree><BehaviorTree ID="B"><AlwaysFailure/>'
         '</BehaviorTree><TreeNodesModel><SubTree ID="B"><input_port name="x"/></SubTree></TreeNodesModel>'),
    root('<BehaviorTree ID="A"><AlwaysSuccess/></BehaviorTree>', attrs=""),
    root('<BehaviorTree ID="A"><AlwaysSuccess/></BehaviorTree>', attrs='BTCPP_format="3"'),
    tree("<AlwaysSuccess/>", "<TreeNodesModel/><TreeNodesModel/>"),
    *(tree(f'<Repeat num_cycles="{v}"><AlwaysSuccess/></Repeat>')
      for v in ("lots", "1.5", " 3", "+2", "2abc", "-1", "", "3000000000", "{n}", " {n}")),
    *(tree(f'<RetryUntilSuccessful num_attempts="{v}"><AlwaysSuccess/></RetryUntilSuccessful>')
      for v in ("nan", "4")),
    *(tree(f'<Parallel success_count="{v}"><AlwaysSuccess/></Parallel>') for v in ("x", "1", "-1")),
    *(tree(f'<RunOnce then_skip="{v}"><AlwaysSuccess/></RunOnce>')
      for v in ("maybe", "True", "TRUE", "tRUE", "1", "0", "yes")),
    *(tree(f'<Sleep msec="{v}"/>') for v in ("abc", "-1", "0", "00", "5000000000", "10ms")),
    *(tree(f'<Timeout msec="{v}"><AlwaysSuccess/></Timeout>') for v in ("soon", "100")),
    *(tree(f'<Delay delay_msec="{v}"><AlwaysSuccess/></Delay>') for v in ("x", "5")),
]


def btcpp_loads(text: str) -> bool:
    """Registered, and every tree of the file created (where BT.CPP converts the port literals)."""
    factory = btpy.BehaviorTreeFactory()
    try:
        factory.register_behavior_tree_from_text(text)
        for tree_id in factory.registered_behavior_trees():
            factory.create_tree(tree_id)
    except RuntimeError:
        return False
    return True


def ours_loads(text: str) -> bool:
    try:
        doc = parse_tree(text)
    except AbteError as err:
        assert err.pos.line >= 1, f"refused without a position: {err}"
        return False
    assert btcpp_loads(to_xml(doc)), "what we write must load too"
    return True


@pytest.mark.parametrize("text", CASES)
def test_loads_exactly_what_btcpp_loads(text: str):
    assert ours_loads(text) == btcpp_loads(text)


def test_a_lone_tree_without_id_gets_btcpp_name():
    doc = parse_tree(root("<BehaviorTree><AlwaysSuccess/></BehaviorTree>"))
    assert doc.main == "BehaviorTree_0" and doc.main_tree.tag == "AlwaysSuccess"


def test_a_library_of_trees_has_no_main_and_says_so_when_asked():
    doc = parse_tree(CASES[2])
    assert doc.main == "" and set(doc.all_trees()) == {"A", "B"}
    assert doc.tree("B").tag == "AlwaysFailure"
    with pytest.raises(AbteError, match="library of trees with no main_tree_to_execute"):
        doc.main_tree


def test_missing_format_is_a_warning():
    doc = parse_tree(CASES[4])
    assert len(doc.warnings) == 1 and "warning: <root> has no BTCPP_format" in doc.warnings[0]


def test_subtree_models_stay_models_not_nodes():
    doc = parse_tree(CASES[3])
    assert "B" not in doc.palette() and '<SubTree ID="B">' in to_xml(doc)
