"""``abte check`` and ``abte fmt`` through click's runner and a real process."""

from __future__ import annotations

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
