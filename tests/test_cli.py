"""``abte check`` and ``abte fmt`` through click's runner and a real process."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner
from test_btxml import load_in_btcpp

from abte_dsl.bt import xml as btxml
from abte_dsl.cli import main

ROOT = Path(__file__).resolve().parent.parent
SHIPPED_TREES = sorted((ROOT / "trees").rglob("*.xml"))


def run(*args: str):
    return CliRunner().invoke(main, list(args))


def test_check_reports_ok_per_file():
    result = run("check", *map(str, SHIPPED_TREES))
    assert result.exit_code == 0, result.stderr
    assert result.stdout.splitlines() == [f"{p}: ok" for p in SHIPPED_TREES]


def test_check_goes_on_after_a_bad_file():
    bad = ROOT / "tests" / "bad" / "tree_unknown_node.xml"
    result = run("check", str(bad), str(SHIPPED_TREES[0]))
    assert result.exit_code == 2 and result.stdout == f"{SHIPPED_TREES[0]}: ok\n"
    assert "unknown node <MoveTo>" in result.stderr


@pytest.mark.parametrize("path", SHIPPED_TREES, ids=lambda p: p.name)
def test_shipped_trees_are_canonical_and_load_in_btcpp(path, palette):
    result = run("fmt", str(path))
    assert result.exit_code == 0, result.stderr
    assert result.stdout == path.read_text(), "run `abte fmt FILE -o FILE` on it"
    own = btxml.parse_tree(result.stdout, palette=palette).palette(palette)  # a tree's own models too (expert.xml)
    load_in_btcpp(result.stdout, own) if "BehaviorTree" in result.stdout else None


def test_fmt_writes_atomically_and_output_loads_in_btcpp(tmp_path, palette):
    src = tmp_path / "explicit.xml"
    src.write_text('<root BTCPP_format="4"><BehaviorTree ID="M"><Control ID="Sequence">'
                   '<Action ID="GetTasks"/><Condition ID="IsBlocked"/></Control></BehaviorTree></root>')
    out = tmp_path / "out.xml"
    result = run("fmt", str(src), "-o", str(out), "--palette", str(ROOT / "trees" / "nodes.xml"))
    assert result.exit_code == 0 and result.stdout == ""
    text = out.read_text()
    assert "<GetTasks/>" in text and '<Condition ID="IsBlocked"' in text
    load_in_btcpp(text, palette)


def test_missing_file_is_a_clean_error(tmp_path):
    result = run("check", str(tmp_path / "nope.xml"))
    assert result.exit_code == 2 and "cannot read file" in result.stderr and "Traceback" not in result.stderr


def test_console_script_runs():
    proc = subprocess.run([sys.executable, "-m", "abte_dsl", "check", str(SHIPPED_TREES[0])],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.strip().endswith(": ok")


# ------------------------------------------------------------------------------- outside a checkout

def test_the_shipped_trees_are_the_projects():
    from abte_dsl.cli.project import SHIPPED

    for name in ("nodes.xml", "command.xml", "greedy.xml"):
        assert (SHIPPED / "trees" / name).read_bytes() == (ROOT / "trees" / name).read_bytes(), name


def test_a_scenario_outside_the_checkout_checks_and_runs(tmp_path):
    """No trees/ above the scenario: the package's palette and command tree are used, from any folder."""
    shutil.copy(ROOT / "grammars" / "abte_template.bnf", tmp_path / "g.bnf")
    text = (ROOT / "scenarios" / "tiny.xml").read_text().replace("../grammars/abte_template.bnf", "g.bnf")
    (tmp_path / "mine.xml").write_text(text)
    (tmp_path / "t.xml").write_text('<root BTCPP_format="4"><BehaviorTree ID="M"><Sequence><MoveToTask/>'
                                    '<ExecuteSearch/></Sequence></BehaviorTree></root>')
    abte = [sys.executable, "-m", "abte_dsl"]
    for args in (["check", "mine.xml", "t.xml"], ["run", "mine.xml", "--out", "o", "--no-images"],
                 ["run", "mine.xml", "--out", "g", "--no-images", "--method", "greedy"]):
        proc = subprocess.run([*abte, *args], cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, (args, proc.stderr)
    assert (tmp_path / "o" / "report.html").is_file() and (tmp_path / "g" / "metrics.json").is_file()


def test_experiment_outside_a_checkout_names_the_option(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name, folder in (("coverage-vs-tasks", "scenarios/paper_tasks.xml"), ("dynamic", "scenarios folder")):
        result = CliRunner().invoke(main, ["experiment", name])
        assert result.exit_code == 2
        assert result.stderr.startswith(f"--scenario: no {folder} in this folder or above it (pass --scenario FILE")
        assert "<string>" not in result.stderr


# ----------------------------------------------------------------------------------------------- words

def test_the_readmes_command_table_lists_every_command():
    from abte_dsl.cli import COMMANDS

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    listed = set(re.findall(r"^\| `abte ([a-z-]+)", readme, re.M))
    assert listed == set(COMMANDS)


def test_a_robot_type_given_for_a_robot_is_named_with_its_robots():
    result = CliRunner().invoke(main, ["evolve", str(ROOT / "scenarios" / "tiny.xml"), "--robot", "R1"])
    assert result.exit_code == 2
    assert result.stderr.endswith("tiny.xml: 'R1' is a robot type, not a robot (its robots: R1-1; name a robot)\n")


@pytest.mark.parametrize("command", ["run", "auction", "evolve", "experiment"])
def test_the_order_choices_never_break_mid_word_at_80_columns(command):
    result = CliRunner().invoke(main, [command, "--help"], terminal_width=80, env={"COLUMNS": "80"})
    assert result.exit_code == 0
    text = re.sub(r"[│\s]+", " ", result.output)
    assert "Auction order: priority, listed, global, insertion (default: the scenario's)." in text
    assert "insert ion" not in text and "inserti on" not in text


def test_run_evolves_on_every_core_by_default(tmp_path, monkeypatch):
    """The default --workers is the cores this process may use, at most one a robot (the results are the
    same with any number: test_pipeline)."""
    from abte_dsl import pipeline

    seen = []
    real = pipeline.run
    monkeypatch.setattr(pipeline, "run", lambda scenario, project, options, progress=None:
                        seen.append(options.workers) or real(scenario, project, options, progress))
    result = CliRunner().invoke(main, ["run", str(ROOT / "scenarios" / "tiny.xml"), "--out", str(tmp_path / "o"),
                                       "--no-images", "--no-btlog"])
    assert result.exit_code == 0, result.output
    assert seen == [min(len(os.sched_getaffinity(0)), 2)]
