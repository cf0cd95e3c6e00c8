"""``abte check`` and ``abte fmt`` report every error of a file, in the file's order, as a compiler does.

Trees (BT.CPP XML) and grammars (BNF) go on reading past each error; what stops a read is named in
``docs/limits.md``: XML that is not well-formed (lxml stops at its first syntax error) and an include that
cannot be read. An error is not reported again where what it broke is used.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from abte_dsl.cli import main

ROOT = Path(__file__).resolve().parent.parent
PALETTE = str(ROOT / "trees" / "nodes.xml")

THREE_ERRORS = """<?xml version="1.0" encoding="UTF-8"?>
<root BTCPP_format="4" main_tree_to_execute="MainTree">
  <BehaviorTree ID="MainTree">
    <Sequence>
      <MoveTo/>
      <Fallback>
        <AlwaysFailure/>
        <AlwaysSuccess/>
        <Repeat num_cycles="many">
          <AlwaysSuccess/>
        </Repeat>
        <Action/>
      </Fallback>
    </Sequence>
  </BehaviorTree>
</root>
"""


def abte(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(main, list(args))
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    return result.exit_code, result.stdout, result.stderr


def lines(path: Path, *errors: str) -> str:
    return "".join(f"{path}:{e}\n" for e in errors)


# ---------------------------------------------------------------------------------------------- trees

@pytest.mark.parametrize("command", ["check", "fmt"])
def test_a_tree_file_reports_all_three_errors_in_file_order(tmp_path, command):
    tree = tmp_path / "t.xml"
    tree.write_text(THREE_ERRORS)
    status, out, err = abte(command, str(tree), "--palette", PALETTE)
    assert (status, out) == (2, "")
    assert err == lines(tree,
                        "5:7: unknown node <MoveTo> (did you mean <MoveToTask>?)",
                        '9:17: <Repeat> num_cycles="many" is not a valid int (BT.CPP refuses it at load: '
                        "can't convert string [many] to integer)",
                        '12:9: <Action> without ID (write <Action ID="NodeName"/> or <NodeName/>)')


BROKEN_DEFINITIONS = """<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <SubTree ID="Empty"/>
      <SubTree ID="Modelled"/>
      <Unknown>
        <Inverter/>
      </Unknown>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Empty">
  </BehaviorTree>
  <BehaviorTree ID="Modelled"><AlwaysSuccess/></BehaviorTree>
  <TreeNodesModel>
    <SubTree ID="Modelled"><input_port/></SubTree>
  </TreeNodesModel>
</root>
"""


def test_what_a_broken_definition_breaks_is_not_reported_again(tmp_path):
    # The empty tree and the bad model are reported once, not at each use; the unknown node's child is
    # still checked (a decorator with no child).
    tree = tmp_path / "t.xml"
    tree.write_text(BROKEN_DEFINITIONS)
    status, _, err = abte("check", str(tree))
    assert status == 2
    assert err == lines(tree,
                        "6:7: unknown node <Unknown> (declare it in a <TreeNodesModel>, pass --palette FILE, or load "
                        "the plugin that defines it)",
                        "7:9: <Inverter> has 0 children, needs exactly 1 child (a decorator wraps exactly one node)",
                        '11:3: <BehaviorTree ID="Empty"> has 0 children (a BehaviorTree has exactly one child; '
                        "wrap several in a <Sequence>)",
                        "15:28: <input_port> has no name")


def test_an_included_files_errors_follow_the_including_files(tmp_path):
    (tmp_path / "lib.xml").write_text('<root BTCPP_format="4">\n  <BehaviorTree ID="Lib">\n'
                                      '    <Nope/>\n  </BehaviorTree>\n</root>\n')
    main_tree = tmp_path / "main.xml"
    main_tree.write_text('<root BTCPP_format="4" main_tree_to_execute="Main">\n  <include path="lib.xml"/>\n'
                         '  <BehaviorTree ID="Main">\n    <SubTree ID="Lib" typo="1" _autoremap="x"/>\n'
                         '  </BehaviorTree>\n  <Extra/>\n</root>\n')
    status, _, err = abte("check", str(main_tree))
    assert status == 2
    assert err == (lines(main_tree, "6:3: <Extra> cannot stand directly under <root> "
                                    "(use <BehaviorTree>, <TreeNodesModel> or <include>; BT.CPP ignores it)")
                   + lines(tmp_path / "lib.xml", "3:5: unknown node <Nope> (declare it in a <TreeNodesModel>, pass "
                                                 "--palette FILE, or load the plugin that defines it)"))


def test_xml_that_is_not_well_formed_reports_its_first_syntax_error_only(tmp_path):
    tree = tmp_path / "t.xml"
    tree.write_text('<root BTCPP_format="4">\n  <BehaviorTree ID="A">\n    <Foo>\n  </BehaviorTree>\n'
                    '  <Bar>\n</root>\n')
    status, _, err = abte("check", str(tree))
    assert status == 2
    assert err == lines(tree, "4:18: malformed XML: Opening and ending tag mismatch: Foo line 3 and BehaviorTree")


def test_a_tree_without_errors_still_passes(tmp_path):
    assert abte("check", str(ROOT / "trees" / "command.xml"))[0] == 0


# ---------------------------------------------------------------------------------------------- grammars

SYNTAX_ERRORS = """# three syntax errors
<root> ::= "<Sequence>" <a> "</Sequence>"
<a> ::= "<CheckState/>" | "<GetTasks/>
<b> ::= "x" | "y
   | "<AlwaysSuccess/>
<c> ::= <b>
"""


def test_a_grammar_reports_every_syntax_error(tmp_path):
    grammar = tmp_path / "g.bnf"
    grammar.write_text(SYNTAX_ERRORS)
    hint = '(close it with " on the same line)'
    for command in (("check",), ("grammar", "check")):
        status, out, err = abte(*command, str(grammar))
        assert (status, out) == (2, "")
        assert err == lines(grammar, f"3:27: unterminated string {hint}", f"4:15: unterminated string {hint}",
                            f"5:6: unterminated string {hint}")


def test_text_before_the_first_rule_is_one_error_and_later_errors_still_count(tmp_path):
    grammar = tmp_path / "g.bnf"
    grammar.write_text('root ::= "x" more words\n<a> ::= "<AlwaysSuccess/>" | "oops\n')
    status, _, err = abte("check", str(grammar))
    assert status == 2
    assert err == lines(grammar, "1:1: expected a rule definition, found 'root' (a rule reads <name> ::= alternatives)",
                        '2:30: unterminated string (close it with " on the same line)')
