"""The error classes a program catches (abte_dsl/errors.py): one subclass of AbteError for each kind of input,
each with the path, line and column of the mistake; a file's several errors are one error of its kind."""

from __future__ import annotations

import pickle
from pathlib import Path

import pytest

import abte_dsl as abte
from abte_dsl.bt import script
from abte_dsl.command.protocol import TaskSpec
from abte_dsl.errors import AbteError, AbteErrors, Position, ScenarioErrors, ScriptErrors, TreeErrors, raises, together
from abte_dsl.world.scenario import check_file

ROOT = Path(__file__).resolve().parent.parent
BAD = ROOT / "tests" / "bad"
PALETTE = ROOT / "trees" / "nodes.xml"
TWO_SCRIPTS = """<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Sequence>
      <Script code="x := := 3"/>
      <Script code="y := 1 +"/>{more}
    </Sequence>
  </BehaviorTree>
</root>
"""


def palette():
    return abte.BUILTINS | abte.read_palette(PALETTE)


def tiny(tmp_path: Path, *edits: tuple[str, str]) -> Path:
    text = (ROOT / "scenarios" / "tiny.xml").read_text().replace("../grammars/", f"{ROOT}/grammars/")
    for old, new in edits:
        assert old in text
        text = text.replace(old, new, 1)
    (tmp_path / "s.xml").write_text(text)
    return tmp_path / "s.xml"


# One bad input of each kind: how it is read, the class raised, and where it says the mistake is.
KINDS = [
    ("grammar", lambda: abte.read_grammar(BAD / "grammar_undefined_rule.bnf"),
     abte.GrammarError, (str(BAD / "grammar_undefined_rule.bnf"), 3, 36)),
    ("tree", lambda: abte.read_tree(BAD / "tree_unknown_node.xml", palette()),
     abte.TreeError, (str(BAD / "tree_unknown_node.xml"), 6, 7)),
    ("palette", lambda: abte.read_palette(BAD / "tree_subtree_model_port.xml"),
     abte.TreeError, (str(BAD / "tree_subtree_model_port.xml"), 8, 7)),
    ("scenario", lambda: abte.read_scenario(BAD / "scenario_task_outside_map.xml"),
     abte.ScenarioError, (str(BAD / "scenario_task_outside_map.xml"), 18, 5)),
    ("script in a tree", lambda: abte.read_tree(BAD / "tree_bad_script.xml"),
     abte.ScriptError, (str(BAD / "tree_bad_script.xml"), 4, 13)),
    ("script alone", lambda: script.parse("a := 1 +"), abte.ScriptError, ("<script>", 1, 9)),
    ("packet", lambda: TaskSpec("T1", "Search", float("nan"), 0), abte.PacketError, ("<string>", 0, 0)),
]


@pytest.mark.parametrize("read, kind, where", [row[1:] for row in KINDS], ids=[row[0] for row in KINDS])
def test_each_kind_of_input_raises_its_class_with_its_place(read, kind, where):
    with pytest.raises(kind) as info:
        read()
    err = info.value
    assert (err.path, err.line, err.col) == where and isinstance(err, AbteError)
    assert str(err).startswith(f"{err.pos}: {err.message}") and where[0] in str(err)
    others = {abte.GrammarError, abte.TreeError, abte.ScenarioError, abte.PacketError} - set(type(err).__mro__)
    assert not any(isinstance(err, other) for other in others)


def test_the_classes_are_public_and_scripts_are_part_of_trees():
    assert {"AbteError", "AbteErrors", "GrammarError", "TreeError", "ScenarioError", "ScriptError",
            "PacketError"} <= set(abte.__all__)
    assert issubclass(abte.ScriptError, abte.TreeError) and not issubclass(abte.ScriptError, ValueError)


def test_a_scenario_with_three_errors_is_one_scenario_error(tmp_path):
    path = tiny(tmp_path, ('speed="10" energy="500"', 'speed="-1" energy="500"'), ('x="16" y="3"', 'x="16" y="99"'),
                ('type="Search"         x', 'type="Serch" x'))
    with pytest.raises(abte.ScenarioError) as info:
        abte.read_scenario(path)
    err = info.value
    assert isinstance(err, ScenarioErrors) and isinstance(err, AbteErrors) and len(err.errors) == 3
    assert all(type(e) is abte.ScenarioError for e in err.errors)
    assert (err.path, err.line, err.col) == (err.errors[0].path, err.errors[0].line, err.errors[0].col)
    assert err.path == str(path) and len(str(err).splitlines()) == 3


@pytest.mark.parametrize("more, collection, lines", [("", ScriptErrors, [4, 5]),
                                                     ("\n      <MoveTo/>", TreeErrors, [4, 5, 6])],
                         ids=["scripts only", "scripts and a node"])
def test_a_tree_with_script_errors_is_a_tree_error(tmp_path, more, collection, lines):
    path = tmp_path / "t.xml"
    path.write_text(TWO_SCRIPTS.format(more=more))
    with pytest.raises(abte.TreeError) as info:
        abte.read_tree(path, palette())
    assert type(info.value) is collection and [e.line for e in info.value.errors] == lines
    assert isinstance(info.value, abte.ScriptError) == (collection is ScriptErrors)


@pytest.mark.parametrize("read, kind", [
    (lambda p: abte.read_scenario(p / "missing.xml"), abte.ScenarioError),
    (lambda p: abte.read_grammar(p / "missing.bnf"), abte.GrammarError),
    (lambda p: abte.read_tree(p / "missing.xml"), abte.TreeError),
    (lambda p: abte.read_palette(p / "missing.xml"), abte.TreeError),
    (lambda p: abte.parse_tree("<root><BehaviorTree>", "t.xml"), abte.TreeError),
    (lambda p: abte.parse_fragment("<Sequence>"), abte.TreeError),
], ids=["scenario", "grammar", "tree", "palette", "malformed tree", "malformed fragment"])
def test_a_shared_step_fails_as_the_kind_of_file_read(tmp_path, read, kind):
    """Reading the file and parsing its XML are the same for every format, and raise as the format's reader."""
    with pytest.raises(kind) as info:
        read(tmp_path)
    assert "cannot read file" in info.value.message or "malformed XML" in info.value.message


def test_a_grammar_error_found_checking_a_scenario_stays_a_grammar_error(tmp_path):
    (tmp_path / "g.bnf").write_text('<root> ::= "<Sequence>" <a> "</Sequence>"\n<a> ::= "<MoveTo/>"\n')
    path = tiny(tmp_path, (f"{ROOT}/grammars/abte_template.bnf", str(tmp_path / "g.bnf")))
    with pytest.raises(abte.GrammarError) as info:
        check_file(path, palette())
    assert not isinstance(info.value, abte.ScenarioError)
    assert (info.value.path, info.value.line, info.value.col) == (str(tmp_path / "g.bnf"), 2, 10)
    assert info.value.message == "unknown node <MoveTo>"


def test_together_takes_the_narrowest_kind_all_share():
    at = Position("f", 1, 1)
    assert type(together([abte.ScriptError("a", at), abte.ScriptError("b", at)])) is ScriptErrors
    assert type(together([abte.ScriptError("a", at), abte.TreeError("b", at)])) is TreeErrors
    assert type(together([abte.TreeError("a", at), abte.ScenarioError("b", at)])) is AbteErrors
    assert type(together([abte.TreeError("a", at), AbteError("b", at)])) is AbteErrors
    one = abte.GrammarError("a", at)
    assert together([one]) is one


def test_raises_gives_a_kind_only_to_an_error_without_one():
    with pytest.raises(abte.ScenarioError) as info, raises(abte.ScenarioError):
        raise AbteError("bad", Position("s.xml", 2, 3), "fix it")
    assert (str(info.value), type(info.value)) == ("s.xml:2:3: bad (fix it)", abte.ScenarioError)
    grammar = abte.GrammarError("bad", Position("g.bnf", 1, 1))
    with pytest.raises(abte.GrammarError) as info, raises(abte.ScenarioError):
        raise grammar
    assert info.value is grammar


def test_errors_cross_process_boundaries_whole(tmp_path):
    """A worker process's error is pickled back to the parent: kind, place, hint and every error survive."""
    path = tiny(tmp_path, ('speed="10" energy="500"', 'speed="-1" energy="500"'), ('x="16" y="3"', 'x="16" y="99"'))
    with pytest.raises(abte.ScenarioError) as info:
        abte.read_scenario(path)
    back = pickle.loads(pickle.dumps(info.value))
    assert type(back) is ScenarioErrors and str(back) == str(info.value) and len(back.errors) == 2
    single = pickle.loads(pickle.dumps(info.value.errors[0]))
    assert type(single) is abte.ScenarioError and str(single) == str(info.value.errors[0])
