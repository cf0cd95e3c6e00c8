"""The BNF format, the grammar checks, the shipped grammars and the recogniser."""

from __future__ import annotations

import random
from pathlib import Path

import pytest
from click.testing import CliRunner

from abte_dsl.bt import xml as btxml
from abte_dsl.cli import main
from abte_dsl.errors import AbteError
from abte_dsl.ge.grammar import NOT_XML, check_file, check_grammar, parse_grammar, read_grammar
from abte_dsl.ge.mapping import Mapper
from abte_dsl.ge.recogniser import recogniser

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = sorted((ROOT / "grammars").glob("*.bnf"))
PONYGE = sorted((ROOT / "tests" / "grammars").glob("*.bnf"))
BAD = sorted((ROOT / "tests" / "bad").glob("grammar_*.bnf"))

# (BNF text, the alternatives of its first rule as lists of symbol texts; rules in <>)
PARSED = [
    ('<a> ::= "x" | <b>\n<b> ::= "y"', [["x"], ["<b>"]]),
    ('<a> ::= "<Sequence>" <b> "</Sequence>"\n<b> ::= "y"', [["<Sequence>", "<b>", "</Sequence>"]]),
    (r'<a> ::= "q\"uote" | "back\\slash" | "tab\t" | ' + "'single \"x\"'", [['q"uote'], ["back\\slash"], ["tab\t"], ['single "x"']]),
    ("<a> ::= <a> + <a> | x", [["<a>", " ", "+", " ", "<a>"], ["x"]]),
    ("<a> ::= <a>+<a> | x", [["<a>", "+", "<a>"], ["x"]]),
    ("<a> ::= if <a>:{:<a>:} | x", [["if", " ", "<a>", ":{:", "<a>", ":}"], ["x"]]),
    ('<a> ::= <a> <a> | x "y"', [["<a>", " ", "<a>"], ["x", " ", "y"]]),
    ('<a> ::= <a> <a> | "x"  "y"', [["<a>", "<a>"], ["x", "y"]]),
    ("# head comment\n<a> ::= \"x\"   # trailing comment\n     | \"y\"\n", [["x"], ["y"]]),
    ("<a> ::= GE_RANGE:3", [["0"], ["1"], ["2"]]),
    ('<a> ::= "" | "z"', [[""], ["z"]]),
    ("<a> ::= x<=y | x<y", [["x<=y"], ["x<y"]]),
]

# (BNF text, expected "line:col: message")
ERRORS = [
    ('<a> ::= "open', "1:9: unterminated string"),
    ("a ::= x", "1:1: expected a rule definition, found 'a'"),
    ('<a> = "x"', "1:1: expected '::=' after <a>"),
    ("# nothing\n", "1:1: grammar has no rules"),
    ('<a> ::= "x" |', "1:13: rule <a> has an empty alternative"),
    ('<a> ::= <bb>\n<b> ::= "x"', "1:9: rule <bb> is used but never defined (did you mean <b>?)"),
    ('<a> ::= "x"\n<a> ::= "y"', "2:1: rule <a> is defined twice (first defined at line 1"),
    ("<a> ::= <a> x | x <a>", "1:1: rule <a> never stops expanding"),
    ('<s> ::= <a> | <b> <a>\n<a> ::= <b>\n<b> ::= "x" <a>', "1:1: rule <s> has no finite derivation"),
]


@pytest.mark.parametrize("text, first", PARSED)
def test_parse_table(text: str, first):
    rule = parse_grammar(text).rules[0]
    shown = [[f"<{s.text}>" if s.rule else s.text for s in alt] for alt in rule.alternatives]
    assert shown == first


@pytest.mark.parametrize("text, message", ERRORS)
def test_error_table(text: str, message: str):
    with pytest.raises(AbteError) as err:
        parse_grammar(text, "g.bnf")
    assert str(err.value).startswith(f"g.bnf:{message}")


def test_positions_are_on_every_rule_and_symbol():
    g = parse_grammar('<a> ::= "x" <b>\n<b> ::=\n   "y"', "p.bnf")
    (x, b), = g.rule("a").alternatives
    assert (g.rule("a").pos.line, x.pos.col, b.pos.col) == (1, 10, 13)  # a quoted terminal: at its text
    assert (g.rule("b").pos.line, g.rule("b").alternatives[0][0].pos.line) == (2, 3)


@pytest.mark.parametrize("path", BAD, ids=lambda p: p.name)
def test_bad_grammars_fail_check_file_with_their_message(path: Path, palette):
    expected = path.read_text().splitlines()[0].removeprefix("# expect: ")
    with pytest.raises(AbteError) as err:
        check_file(path, palette)
    assert str(err.value).startswith(f"{path}:{expected}")


def test_depth_limits_are_checked_against_the_run():
    g = read_grammar(ROOT / "grammars" / "disaster_rescue.bnf")
    check_grammar(g, max_derivation_depth=5, max_tree_depth=2)
    with pytest.raises(AbteError, match="derivation depth 5, more than the max derivation depth 4"):
        check_grammar(g, max_derivation_depth=4)
    with pytest.raises(AbteError, match="has depth 2, more than the max tree depth 1"):
        check_grammar(g, max_tree_depth=1)


def test_unreachable_rules_are_a_warning_not_an_error(palette):
    g = parse_grammar('<a> ::= "<CheckState/>"\n<lost> ::= "<GetTasks/>"', "w.bnf")
    assert check_grammar(g, palette) == ["w.bnf:2:1: warning: rule <lost> is never used (unreachable from <a>)"]


def test_a_repeated_alternative_is_a_weight_and_a_warning(palette, tmp_path: Path):
    g = parse_grammar('<a> ::= "<GetTasks/>" | "<GetTasks/>" | "<CheckState/>" | "<GetTasks/>"', "r.bnf")
    assert [Mapper(g).phenotype([k]) for k in range(4)] == ["<GetTasks/>", "<GetTasks/>", "<CheckState/>", "<GetTasks/>"]
    assert recogniser(g).genome("<CheckState/>") == [2] and recogniser(g).genome("<GetTasks/>") == [0]
    assert check_grammar(g, palette) == [
        "r.bnf:1:26: warning: rule <a> has the alternative '<GetTasks/>' 3 times, so it is chosen 3 times as "
        "often as one written once (remove the copies unless that weight is meant)"]
    path = tmp_path / "r.bnf"
    path.write_text('<root> ::= "<AlwaysSuccess/>" | "<AlwaysSuccess/>"\n')  # a Lark traceback once
    result = CliRunner().invoke(main, ["grammar", "check", str(path), "--samples", "3"])
    assert result.exit_code == 0 and "3 samples parse back" in result.stdout, result.output
    assert f"{path}:1:34: warning: rule <root> has the alternative '<AlwaysSuccess/>' 2 times" in result.stderr


def test_unknown_nodes_are_checked_only_against_a_palette():
    g = parse_grammar('<a> ::= "<Sequence><Moveto/></Sequence>"', "n.bnf")
    check_grammar(g)
    with pytest.raises(AbteError, match=r"n.bnf:1:20: unknown node <Moveto> \(did you mean <MoveToTask>\?\)"):
        from abte_dsl.bt.palettes import read_palette
        check_grammar(g, read_palette(ROOT / "trees" / "nodes.xml"))


def test_minimum_depths_of_the_paper_grammar():
    g = read_grammar(ROOT / "grammars" / "disaster_rescue.bnf")
    assert g.min_depth == {"root": 5, "sequence": 4, "selector": 4, "control": 5, "executions": 3,
                           "actions": 2, "conditions": 2, "condition": 1, "action": 1}
    assert g.min_tree_depth["root"] == 2 and g.is_tree


def test_the_paper_grammar_is_eq_5_to_13_with_fallback():
    g = read_grammar(ROOT / "grammars" / "disaster_rescue.bnf")
    assert [r.name for r in g.rules] == ["root", "sequence", "selector", "control", "executions", "actions",
                                         "conditions", "condition", "action"]
    assert all(alt[0].text == "<Fallback>" for alt in g.rule("selector").alternatives)
    leaves = {s.text.strip("</>") for r in ("condition", "action") for alt in g.rule(r).alternatives for s in alt}
    assert leaves == {"IsBlocked", "ReachLocation", "IsExcavation", "IsCommunication", "IsTransportation",
                      "IsSearch", "CheckState", "GetTasks", "MoveToTask", "AvoidObstacle", "ExecuteExcavation",
                      "ExecuteCommunication", "ExecuteTransportation", "ExecuteSearch"}


# The plugins a shipped grammar's leaves come from (dynamic_rescue.bnf: Scan, and the example's charging)
NEEDS = {"dynamic_rescue.bnf": ("abte_dsl.dynamic", "abte_charging")}


def with_plugins(path: Path, monkeypatch) -> list[str]:
    """``--plugin`` for each plugin the grammar's leaves come from, the example's on the path."""
    monkeypatch.syspath_prepend(str(ROOT / "examples" / "charging"))
    return [arg for module in NEEDS.get(path.name, ()) for arg in ("--plugin", module)]


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_grammars_pass_grammar_check(path: Path, monkeypatch):
    result = CliRunner().invoke(main, [*with_plugins(path, monkeypatch), "grammar", "check", str(path),
                                       "--samples", "50"])
    assert result.exit_code == 0, result.output
    assert f"{path}: ok" in result.stdout and "50 samples parse back" in result.stdout


@pytest.mark.parametrize("path", SHIPPED + PONYGE, ids=lambda p: p.name)
def test_every_grammar_passes_abte_check(path: Path, monkeypatch):
    result = CliRunner().invoke(main, [*with_plugins(path, monkeypatch), "check", str(path)])
    assert result.exit_code == 0 and result.stdout == f"{path}: ok\n", result.output


def test_a_grammar_of_plugin_leaves_needs_its_plugins():
    path = ROOT / "grammars" / "dynamic_rescue.bnf"
    result = CliRunner().invoke(main, ["check", str(path)])
    assert result.exit_code == 2 and "unknown node <BatteryLow>" in result.output


REFERENCE = ("<Sequence><CheckState/><GetTasks/><Fallback><MoveToTask/><Sequence><IsBlocked/><AvoidObstacle/>"
             "</Sequence></Fallback><ReachLocation/><Fallback>"
             "<Sequence><IsExcavation/><ExecuteExcavation/></Sequence>"
             "<Sequence><IsCommunication/><ExecuteCommunication/></Sequence>"
             "<Sequence><IsTransportation/><ExecuteTransportation/></Sequence>"
             "<Sequence><IsSearch/><ExecuteSearch/></Sequence></Fallback></Sequence>")


def test_template_grammar_expresses_the_reference_tree(palette):
    g = read_grammar(ROOT / "grammars" / "abte_template.bnf")
    genome = recogniser(g).genome(REFERENCE)
    assert genome is not None
    assert Mapper(g).phenotype(genome) == REFERENCE
    tree = btxml.parse_fragment(REFERENCE, palette)
    assert [c.tag for c in tree.children] == ["CheckState", "GetTasks", "Fallback", "ReachLocation", "Fallback"]
    assert tree.depth() == 4


def test_recogniser_rejects_non_sentences():
    g = read_grammar(ROOT / "grammars" / "disaster_rescue.bnf")
    r = recogniser(g)
    assert r.accepts("<Sequence><GetTasks/></Sequence>")
    for text in ("<Sequence></Sequence>", "<GetTasks/>", "<Fallback><GetTasks/></Fallback>",
                 "<Sequence><GetTasks/><IsBlocked/></Sequence>", "<Sequence><GetTasks/></Sequence> "):
        assert not r.accepts(text), text


@pytest.mark.parametrize("path", PONYGE, ids=lambda p: p.name)
def test_ponyge2_grammars_load_and_map(path: Path):
    g = read_grammar(path)
    mapper, recog = Mapper(g), recogniser(g)
    rng = random.Random(7)
    found = {mapper.phenotype([rng.randrange(1000) for _ in range(60)]) for _ in range(60)} - {None}
    assert found and all(recog.accepts(p) for p in found)


def test_ponyge2_whitespace_is_kept():
    g = read_grammar(ROOT / "tests" / "grammars" / "python_code.bnf")
    text = "if a < b + 1:{:a = a:}"
    assert recogniser(g).genome(text) == [0, 1, 0, 0, 1, 1, 1, 0, 0, 0, 0, 0]
    assert Mapper(g).phenotype([0, 1, 0, 0, 1, 1, 1, 0, 0, 0, 0, 0]) == text


def test_grammar_sample_prints_one_fragment_per_line(palette):
    path = ROOT / "grammars" / "disaster_rescue.bnf"
    result = CliRunner().invoke(main, ["grammar", "sample", str(path), "-n", "7", "--seed", "3"])
    lines = result.stdout.splitlines()
    assert result.exit_code == 0 and len(lines) == 7
    assert all(btxml.parse_fragment(line, palette).depth() <= 7 for line in lines)
    again = CliRunner().invoke(main, ["grammar", "sample", str(path), "-n", "7", "--seed", "3"])
    assert again.stdout == result.stdout


def test_grammar_check_fails_with_exit_2_on_a_bad_grammar():
    result = CliRunner().invoke(main, ["grammar", "check", str(ROOT / "tests" / "bad" / "grammar_unknown_node.bnf")])
    assert result.exit_code == 2 and "unknown node <MoveTo>" in result.stderr and "Traceback" not in result.output


def test_grammar_check_fails_when_samples_break_the_palette(tmp_path: Path):
    bad = tmp_path / "decorator.bnf"
    bad.write_text('<a> ::= "<Inverter>" <b> "</Inverter>"\n<b> ::= "<AlwaysSuccess/>" | <b> <b>\n')
    result = CliRunner().invoke(main, ["grammar", "check", str(bad), "--samples", "30"])
    assert result.exit_code == 2 and "fails: not a valid tree" in result.stderr


def doc_snippets(lang: str) -> list[str]:
    import re

    return re.findall(rf"```{lang}\n(.*?)```", (ROOT / "docs" / "grammars.md").read_text(), re.S)


def rule_texts(g):
    return [(r.name, [[(s.rule, s.text) for s in alt] for alt in r.alternatives]) for r in g.rules]


def test_docs_bnf_examples_are_the_shipped_files():
    paper, ponyge = doc_snippets("bnf")
    assert rule_texts(parse_grammar(paper)) == rule_texts(read_grammar(ROOT / "grammars" / "disaster_rescue.bnf"))
    assert rule_texts(parse_grammar(ponyge)) == rule_texts(read_grammar(ROOT / "tests" / "grammars" / "symbolic_regression.bnf"))


def test_docs_python_example_runs_and_prints_what_it_says(monkeypatch, capsys):
    (example,) = doc_snippets("python")
    monkeypatch.chdir(ROOT)
    exec(compile(example, "docs/grammars.md", "exec"), {})
    shown = example.rsplit("# ", 1)[1].strip()
    assert capsys.readouterr().out.strip() == shown


def test_not_xml_is_every_character_outside_xml_text():
    """XML 1.0's Char is #x9 | #xA | #xD | [#x20-#xD7FF] | [#xE000-#xFFFD] | [#x10000-#x10FFFF]; NOT_XML
    finds exactly the code points outside it."""
    char = [(0x9, 0x9), (0xA, 0xA), (0xD, 0xD), (0x20, 0xD7FF), (0xE000, 0xFFFD), (0x10000, 0x10FFFF)]
    outside = set(range(0x110000)).difference(*(range(low, high + 1) for low, high in char))
    every = "".join(map(chr, range(0x110000)))
    assert {ord(m) for m in NOT_XML.findall(every)} == outside
