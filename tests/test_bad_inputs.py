"""Every file in tests/bad/ is rejected by ``abte check`` with exit 2 and the message in its first comment,
and from Python with the error class of its format.

The expected text (``LINE:COL: message (hint)``) is the file's first comment: ``<!-- expect: ... -->`` in
XML, ``# expect: ...`` elsewhere. This folder is both the table of error messages and its test.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from abte_dsl.cli import check_file, load_palette, main
from abte_dsl.errors import AbteError, GrammarError, ScenarioError, ScriptError, TreeError

BAD = Path(__file__).parent / "bad"
EXPECT = re.compile(r"(?:<!--|#)\s*expect:\s*(.*?)\s*(?:-->)?$")
HOSTILE = ["tree_entity_bomb.xml", "tree_external_entity.xml", "tree_deep_nesting.xml", "tree_include_escape.xml"]


def expected(path: Path) -> str:
    with path.open(encoding="utf-8") as f:
        first = f.readline()
    match = EXPECT.match(first.strip())
    assert match, f"{path.name}: first line must be an 'expect:' comment"
    return match.group(1)


CASES = sorted(p for p in BAD.iterdir() if p.is_file())


def test_the_folder_covers_every_format():
    kinds = {p.name.split("_")[0] for p in CASES}
    assert kinds == {"tree", "scenario", "grammar"}


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.name)
def test_rejected_with_position_and_message(path: Path):
    result = CliRunner().invoke(main, ["check", str(path)])
    assert result.exit_code == 2, result.output
    assert f"{path}:{expected(path)}" in result.stderr
    assert re.match(rf"{re.escape(str(path))}:[1-9]\d*:\d+: ", result.stderr)
    assert "Traceback" not in result.stderr and result.stdout == ""


KINDS = {"tree": TreeError, "scenario": ScenarioError, "grammar": GrammarError}


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.name)
def test_each_error_is_of_its_files_kind_where_the_file_says(path: Path):
    """Read from Python, a file's error is its format's subclass (a script's is a ScriptError, which is a
    TreeError), even where the step that failed is shared (reading the file, its XML), and so is the
    expected one among them, at its line and column."""
    with pytest.raises(AbteError) as info:
        check_file(path, load_palette((), path))
    kind = KINDS[path.name.split("_")[0]]
    shown, = [e for e in getattr(info.value, "errors", (info.value,)) if str(e).startswith(f"{path}:{expected(path)}")]
    line, col = expected(path).split(":")[:2]
    assert isinstance(info.value, kind) and isinstance(shown, kind)
    assert isinstance(shown, ScriptError) == ("script error at column" in shown.message)
    assert (shown.path, shown.line, shown.col) == (str(path), int(line), int(col))


@pytest.mark.parametrize("name", HOSTILE)
def test_hostile_files_fail_fast_in_a_real_process(name: str):
    path = BAD / name
    proc = subprocess.run([sys.executable, "-m", "abte_dsl", "check", str(path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert f"{path}:{expected(path)}" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert "root:" not in proc.stderr  # nothing from /etc/passwd leaked into a message


# ---------------------------------------------------------------------------------------------- which format

ROOT = BAD.parent.parent


def check(*paths) -> tuple[int, str]:
    result = CliRunner().invoke(main, ["check", *map(str, paths)])
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    return result.exit_code, result.stderr


def test_the_extension_picks_the_format_before_the_content(tmp_path):
    (tmp_path / "g.bnf").write_text('<root> ::= "<AlwaysSuccess/>" | "<Inverter>" <root> "</Inverter>"\n')
    assert check(tmp_path / "g.bnf")[0] == 0  # a grammar starting with <root> is not XML
    (tmp_path / "g.txt").write_text('# a grammar\n<root> ::= "<AlwaysSuccess/>"\n')
    assert check(tmp_path / "g.txt")[0] == 0  # another name: judged by its content
    for name, text in (("README.md", "# Title\n\nSome prose.\n"), ("a.json", '{"a": 1}\n'), ("r.csv", "a,b\n1,2\n")):
        (tmp_path / name).write_text(text)
        status, err = check(tmp_path / name)
        assert status == 2 and err == (f"{tmp_path / name}: neither a tree, a scenario nor a grammar (abte check "
                                       "reads trees and scenarios (.xml) and grammars (.bnf))\n")


def test_every_error_of_a_file_is_reported(tmp_path):
    text = (ROOT / "scenarios" / "tiny.xml").read_text().replace("../grammars/", f"{ROOT}/grammars/")
    text = text.replace('speed="10" energy="500"', 'speed="-1" energy="500"', 1)
    text = text.replace('x="16" y="3"', 'x="16" y="99"').replace('type="Search"         x', 'type="Serch" x')
    (tmp_path / "s.xml").write_text(text)
    status, err = check(tmp_path / "s.xml")
    lines = err.splitlines()
    assert status == 2 and len(lines) == 3, err
    assert [line.split(": ", 1)[1] for line in lines] == [
        "robot type 'R1': speed must be positive, got -1",
        "unknown task type 'Serch' (did you mean 'Search'?)",
        "task 'T3' at (16, 99) lies outside the 20 x 20 map (coordinates run 0..20 and 0..20)"] or err
    (tmp_path / "g.bnf").write_text('<root> ::= <a> | <b>\n<a> ::= "<Nope/>"\n<a> ::= "x"\n<c> ::= <c>\n')
    status, err = check(tmp_path / "g.bnf")
    assert status == 2 and [line.split(": ", 1)[1] for line in err.splitlines()] == [
        "rule <b> is used but never defined (did you mean <a>?)",
        "rule <a> is defined twice (first defined at line 2; join the alternatives with |)"] or err


def test_a_compiler_caps_what_it_shows(tmp_path):
    rules = "".join(f'<r{i}> ::= <u{i}>\n' for i in range(30))
    (tmp_path / "g.bnf").write_text('<root> ::= "x"\n' + rules)
    status, err = check(tmp_path / "g.bnf")
    assert status == 2 and len(err.splitlines()) == 21 and err.endswith("10 more errors not shown\n")


# ---------------------------------------------------------------------------------------------- special files

COMMANDS = [["check"], ["fmt"], ["grammar", "check"], ["run", "--out", "never"],
            ["splice", str(ROOT / "trees" / "command.xml")]]


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: c[0] + (c[1] if c[0] == "grammar" else ""))
def test_special_files_are_refused_without_reading_them(tmp_path, command):
    fifo = tmp_path / "f.xml"
    os.mkfifo(fifo)
    for path, kind in (("/dev/zero", "a character device"), (str(fifo), "a FIFO"), (str(tmp_path), "a folder"),
                       ("/proc/self/environ", "a file of the system's /proc")):
        proc = subprocess.run([sys.executable, "-m", "abte_dsl", *command, path], capture_output=True, text=True,
                              timeout=60, cwd=tmp_path)
        assert proc.returncode == 2, proc.stderr
        assert f"{path}: not a regular file ({kind})" in proc.stderr or "is a directory" in proc.stderr, proc.stderr
        assert "Traceback" not in proc.stderr


def test_an_error_quotes_a_short_printable_excerpt_of_a_file(tmp_path):
    """A scenario's grammar may name any file: its error shows the first characters of it, escaped."""
    secret = "TOKEN=" + "s3cr3t" * 20
    (tmp_path / "notes.txt").write_text(secret + "\x1b[2J\nMORE=" + "x" * 100 + "\n")
    scenario = (ROOT / "scenarios" / "tiny.xml").read_text()
    (tmp_path / "s.xml").write_text(re.sub(r'grammar="[^"]*"', 'grammar="notes.txt"', scenario))
    for args in (["check", str(tmp_path / "s.xml")], ["grammar", "check", str(tmp_path / "notes.txt")]):
        result = CliRunner().invoke(main, args)
        assert result.exit_code == 2
        assert "found 'TOKEN=s3cr3ts3cr3ts3cr3ts3cr3ts…' (130 characters)" in result.stderr, result.stderr
        assert secret not in result.stderr and "MORE" not in result.stderr and "\x1b" not in result.stderr


def test_reading_stops_at_the_size_limit(tmp_path):
    from abte_dsl.bt.xmlsafe import MAX_BYTES
    from abte_dsl.ge.grammar import MAX_GRAMMAR_BYTES

    (tmp_path / "big.xml").write_bytes(b"<root>" + b" " * MAX_BYTES + b"</root>")
    (tmp_path / "big.bnf").write_bytes(b'<root> ::= "x"' + b" " * MAX_GRAMMAR_BYTES)
    for name, limit in (("big.xml", MAX_BYTES), ("big.bnf", MAX_GRAMMAR_BYTES)):
        status, err = check(tmp_path / name)
        assert status == 2 and f"over the {limit}-byte limit" in err


# ---------------------------------------------------------------------------------------------- limits

def test_includes_are_parsed_once_and_their_expansion_is_bounded(tmp_path, monkeypatch):
    from abte_dsl.bt import xml as btxml

    for k in range(7):
        includes = "".join(f'<include path="f{k + 1}.xml"/>' for _ in range(10)) if k < 6 else ""
        (tmp_path / f"f{k}.xml").write_text(f'<root BTCPP_format="4">{includes}'
                                            f'<BehaviorTree ID="T{k}"><AlwaysSuccess/></BehaviorTree></root>')
    parsed = []
    real = btxml.read_xml
    monkeypatch.setattr(btxml, "read_xml", lambda path, tolerant=False: parsed.append(path) or real(path, tolerant))
    status, err = check(tmp_path / "f0.xml")
    assert status == 2 and "includes expand to more than 1000 documents" in err
    assert len(parsed) == len(set(parsed))  # no file parsed twice
    for k in range(20):
        (tmp_path / f"d{k}.xml").write_text(f'<root BTCPP_format="4"><include path="d{k + 1}.xml"/></root>')
    (tmp_path / "d20.xml").write_text('<root BTCPP_format="4"/>')
    status, err = check(tmp_path / "d0.xml")
    assert status == 2 and "includes nested deeper than 16 files" in err


def test_a_huge_map_is_refused_before_it_is_built(tmp_path):
    text = (ROOT / "scenarios" / "disaster_rescue.xml").read_text().replace("../grammars/", f"{ROOT}/grammars/")
    text = text.replace('width="100" height="100"', 'width="10000" height="10000"')
    (tmp_path / "s.xml").write_text(text)
    status, err = check(tmp_path / "s.xml")
    assert status == 2 and "the 10000 x 10000 map has 100,020,001 points, over the limit of 1,000,000" in err


def test_grammar_size_is_bounded(tmp_path):
    from abte_dsl.ge.grammar import MAX_RULES

    (tmp_path / "g.bnf").write_text('<root> ::= "x"\n' + "".join(f'<r{i}> ::= "x"\n' for i in range(MAX_RULES)))
    status, err = check(tmp_path / "g.bnf")
    assert status == 2 and f"rules, over the limit of {MAX_RULES}" in err


def test_grammar_analysis_is_linear_in_the_rules():
    """A chain of rules, written start first, settled in one sweep: the measure runs a few times per
    alternative, where repeated passes over every rule ran it rules-squared times (29 s for 1,200)."""
    from abte_dsl.ge import grammar as ge

    for n in (300, 1200):
        text = "".join(f'<r{i}> ::= <r{i + 1}> | "a" <r{i + 1}>\n' for i in range(n)) + f'<r{n}> ::= "x"\n'
        g = ge.parse_grammar(text)
        calls = []
        table = ge._fixpoint(g, lambda *args: calls.append(1) or ge._depth_of_alternative(*args))
        assert table["r0"] == n + 1 and len(calls) <= 3 * 2 * (n + 1)
        assert g.cyclic == frozenset()


def test_grammar_check_refuses_what_run_cannot_use():
    name = "grammar_empty_phenotype.bnf"
    result = CliRunner().invoke(main, ["grammar", "check", str(BAD / name), "--samples", "3"])
    assert result.exit_code == 2 and f"{BAD / name}:{expected(BAD / name)}" in result.stderr
    assert result.exception is None or isinstance(result.exception, SystemExit)


# ---------------------------------------------------------------------------------------------- scenarios

def test_y_without_x_is_an_error(tmp_path):
    text = (ROOT / "scenarios" / "tiny.xml").read_text().replace("../grammars/", f"{ROOT}/grammars/")
    (tmp_path / "s.xml").write_text(text.replace('<robot id="R4-1" type="R4"/>', '<robot id="R4-1" type="R4" y="3"/>'))
    status, err = check(tmp_path / "s.xml")
    assert status == 2 and "robot 'R4-1' has y but no x (give both coordinates" in err


def test_a_scenario_shows_its_grammars_warnings(tmp_path):
    grammar = (ROOT / "grammars" / "abte_template.bnf").read_text() + '<spare> ::= "<GetTasks/>"\n'
    (tmp_path / "g.bnf").write_text(grammar)
    text = (ROOT / "scenarios" / "tiny.xml").read_text().replace("../grammars/abte_template.bnf", "g.bnf")
    (tmp_path / "s.xml").write_text(text)
    (tmp_path / "trees").symlink_to(ROOT / "trees")
    status, err = check(tmp_path / "s.xml")
    line = grammar.count("\n")
    assert status == 0 and f"g.bnf:{line}:1: warning: rule <spare> is never used" in err, err


@pytest.mark.parametrize("command", [["run", "--out", "o"], ["evolve", "--robot", "R1-1"], ["auction"],
                                     ["experiment", "coverage-vs-tasks", "--out", "o", "--tasks-range", "4", "--scenario"]],
                         ids=lambda c: c[0])
def test_a_scenario_whose_grammar_makes_no_tree_is_refused_before_any_work(tmp_path, command):
    """A grammar for another problem is a valid grammar, but a scenario cannot evolve trees with it: every
    command that runs the scenario says so, as ``abte check`` does, before it starts."""
    (tmp_path / "g.bnf").write_text("<root> ::= x | y <root>\n")
    text = (ROOT / "scenarios" / "tiny.xml").read_text().replace("../grammars/abte_template.bnf", "g.bnf")
    (tmp_path / "s.xml").write_text(text)
    (tmp_path / "trees").symlink_to(ROOT / "trees")
    assert CliRunner().invoke(main, ["grammar", "check", str(tmp_path / "g.bnf")]).exit_code == 0
    proc = subprocess.run([sys.executable, "-m", "abte_dsl", *command, str(tmp_path / "s.xml")], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert f"{tmp_path / 'g.bnf'}: the grammar derives no behavior tree" in proc.stderr, proc.stderr
    assert "evolving" not in proc.stderr and "malformed XML" not in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("encoding, declared", [("utf-16", True), ("utf-16-be", False), ("utf-32", True),
                                               ("utf-8-sig", False)])
def test_a_scenario_in_another_encoding_is_read_as_a_scenario(tmp_path, encoding, declared):
    """The parser reads a UTF-16 or UTF-32 file by its byte-order mark (or its first '<'): ``abte check``
    judges its kind from the same decoded text, not from raw bytes that no longer spell <scenario>."""
    text = (ROOT / "scenarios" / "tiny.xml").read_text().replace("../grammars/", f"{ROOT}/grammars/")
    label = encoding.upper().removesuffix("-SIG").removesuffix("-BE")
    text = text.replace("UTF-8", label) if declared else text.split("\n", 1)[1]
    (tmp_path / "s.xml").write_bytes(text.encode(encoding))
    (tmp_path / "trees").symlink_to(ROOT / "trees")
    status, err = check(tmp_path / "s.xml")
    assert status == 0 and "BT.CPP document" not in err, err
    (tmp_path / "s.xml").write_bytes(text.replace('x="14"', 'x="99"').encode(encoding))
    status, err = check(tmp_path / "s.xml")
    line = 27 if declared else 26
    assert status == 2 and f"s.xml:{line}:5: task 'T1' at (99, 10) lies outside the 20 x 20 map" in err, err
    doctype = '<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY a "aaaa">]>\n<root BTCPP_format="4"/>\n'
    (tmp_path / "t.xml").write_bytes(doctype.encode(encoding))
    status, err = check(tmp_path / "t.xml")
    assert status == 2 and "t.xml:2:1: document type declarations are not allowed" in err, err


def test_a_model_holding_an_element_named_beyond_the_bmp_is_kept_as_written(tmp_path):
    (tmp_path / "t.xml").write_text('<root BTCPP_format="4"><BehaviorTree ID="M"><Lamp/></BehaviorTree>'
                                    '<TreeNodesModel><Action ID="Lamp"><🚧>x</🚧></Action></TreeNodesModel></root>',
                                    encoding="utf-8")
    status, err = check(tmp_path / "t.xml")
    assert status == 0 and "<🚧> is not a port in the model of <Lamp>" in err, err
    result = CliRunner().invoke(main, ["fmt", str(tmp_path / "t.xml")])
    assert result.exit_code == 0 and "<🚧>x</🚧>" in result.stdout, result.output


def test_a_walled_in_task_is_a_warning(tmp_path):
    text = (ROOT / "scenarios" / "tiny.xml").read_text().replace("../grammars/", f"{ROOT}/grammars/")
    walls = "".join(f'<obstacle x_min="{a}" x_max="{b}" y_min="{c}" y_max="{d}"/>'
                    for a, b, c, d in ((15, 17, 15, 15), (15, 17, 17, 17), (15, 15, 16, 16), (17, 17, 16, 16)))
    (tmp_path / "s.xml").write_text(text.replace("</world>", walls + "</world>"))
    (tmp_path / "trees").symlink_to(ROOT / "trees")  # the project's palette, which the grammar is checked against
    status, err = check(tmp_path / "s.xml")
    assert status == 0 and err.count("walled in") == 1, err
    assert "s.xml:28:5: warning: task 'T2' at (16, 16) is walled in by obstacles: no robot can reach it" in err


@pytest.mark.parametrize("args, message", [
    (["--tasks", "-5"], "Invalid value for '--tasks': -5 is not in the range 1<=x<=20000"),
    (["--tasks", "0"], "Invalid value for '--tasks': 0 is not in the range 1<=x<=20000"),
    (["--tasks", "9"], "tiny.xml: --tasks 9 asks for more than the 4 tasks listed (give at most 4"),
    (["--groups", "20000"], "Invalid value for '--groups': 20000 is not in the range 1<=x<=1000"),
    (["--energy", "nan"], "Invalid value for '--energy': 'nan' is not a finite number"),
    (["--tick-delay", "nan"], "Invalid value for '--tick-delay': 'nan' is not a finite number"),
    (["--tick-delay", "inf"], "Invalid value for '--tick-delay': inf is not in the range"),
    (["--fail", "R1-1@nan"], "Invalid value for '--fail': 'nan' in 'R1-1@nan' must be a finite time >= 0 "
                             "(write ROBOT@TIME, e.g. R1-1@20)"),
    (["--fail", "R1-1@-inf"], "must be a finite time >= 0"),
    (["--fail", "R1-1"], "Invalid value for '--fail': 'R1-1' has no time (write ROBOT@TIME, e.g. R1-1@20)"),
    (["--fail", "R1-2@3"], "--fail: no robot 'R1-2' in"),
])
def test_options_are_checked_and_blamed_on_the_option(tmp_path, args, message):
    result = CliRunner().invoke(main, ["run", str(ROOT / "scenarios" / "tiny.xml"), "--out", str(tmp_path / "o"), *args])
    assert result.exit_code == 2 and message in result.stderr, result.stderr
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert not re.search(r"tiny\.xml:\d", result.stderr) and not (tmp_path / "o").exists()  # no line blamed


DIGITS = {"arabic-indic": "١٢", "fullwidth": "１２", "devanagari": "१२"}  # int() and float() read each as 12


@pytest.mark.parametrize("script", DIGITS)
@pytest.mark.parametrize("command, option", [
    (["run", "SCENARIO", "--out", "o"], "--energy"), (["run", "SCENARIO", "--out", "o"], "--tasks"),
    (["run", "SCENARIO", "--out", "o"], "--seed"), (["run", "SCENARIO", "--out", "o"], "--workers"),
    (["evolve", "SCENARIO", "--robot", "R1-1"], "--seed"), (["auction", "SCENARIO"], "--groups"),
    (["experiment", "coverage-vs-tasks", "--scenario", "SCENARIO"], "--seeds"),
    (["experiment", "coverage-vs-tasks", "--scenario", "SCENARIO"], "--tasks-range"),
    (["experiment", "coverage-vs-tasks", "--scenario", "SCENARIO"], "--time-limit"),
    (["grammar", "sample", "GRAMMAR"], "-n"), (["bound", "SCENARIO"], "--time-limit"),
])
def test_only_ascii_digits_are_numbers_in_options(tmp_path, monkeypatch, script, command, option):
    monkeypatch.chdir(tmp_path)  # what a command given 12 would write lands here
    paths = {"SCENARIO": str(ROOT / "scenarios" / "tiny.xml"), "GRAMMAR": str(ROOT / "grammars" / "abte_template.bnf")}
    args = [paths.get(a, a) for a in command] + [option, DIGITS[script]]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2, result.output
    assert f"Invalid value for '{option}': '{DIGITS[script]}' is not a" in result.stderr, result.stderr


@pytest.mark.parametrize("script", DIGITS)
def test_only_ascii_digits_are_numbers_in_files(tmp_path, script):
    """In a scenario (the schema's integers), a tree's ports, a --fail time and a results.csv row."""
    digits = DIGITS[script]
    text = (ROOT / "scenarios" / "tiny.xml").read_text().replace("../grammars/", f"{ROOT}/grammars/")
    (tmp_path / "s.xml").write_text(text.replace('x="14"', f'x="{digits}"'))
    status, err = check(tmp_path / "s.xml")
    assert status == 2 and f"<task> x: '{digits}' is not an integer" in err, err
    (tmp_path / "t.xml").write_text(f'<root BTCPP_format="4"><BehaviorTree ID="M"><Repeat num_cycles="{digits}">'
                                    '<AlwaysSuccess/></Repeat></BehaviorTree></root>')
    status, err = check(tmp_path / "t.xml")
    assert status == 2 and f'num_cycles="{digits}" is not a valid int' in err, err
    result = CliRunner().invoke(main, ["run", str(ROOT / "scenarios" / "tiny.xml"), "--fail", f"R1-1@{digits}"])
    assert result.exit_code == 2 and f"'{digits}' in 'R1-1@{digits}' is not a time" in result.stderr
    from abte_dsl.experiment import COLUMNS, read_results

    row = ["abte", digits, "3", "1", *["1.0"] * (len(COLUMNS) - 4)]
    (tmp_path / "results.csv").write_text(",".join(COLUMNS) + "\n" + ",".join(row) + "\n")
    with pytest.raises(AbteError, match=f"tasks is '{digits}', not a whole number >= 1"):
        read_results(tmp_path / "results.csv", ("abte",))


def test_the_limits_page_shows_what_abte_says(root, monkeypatch):
    """Each ``$ abte …`` line of docs/limits.md's ``sh`` blocks, run from the project root, prints the line after it."""
    import shlex

    monkeypatch.chdir(root)
    blocks = re.findall(r"```sh\n(.*?)```", (root / "docs" / "limits.md").read_text(), re.S)
    examples = re.findall(r"^\$ (abte .*)\n(.*)$", "".join(blocks), re.M)
    assert len(examples) == 2
    for command, shown in examples:
        result = CliRunner().invoke(main, shlex.split(command)[1:])
        assert result.exit_code == 2 and shown in result.stderr.splitlines(), (command, result.stderr)
