"""Every file in tests/bad/ is rejected by ``abte check`` with exit 2 and the message in its first comment.

The expected text (``LINE:COL: message (hint)``) is the file's first comment: ``<!-- expect: ... -->`` in
XML, ``# expect: ...`` elsewhere. This folder is both the table of error messages and its test.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from abte_dsl.cli import main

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


@pytest.mark.parametrize("name", HOSTILE)
def test_hostile_files_fail_fast_in_a_real_process(name: str):
    path = BAD / name
    proc = subprocess.run([sys.executable, "-m", "abte_dsl", "check", str(path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert f"{path}:{expected(path)}" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert "root:" not in proc.stderr  # nothing from /etc/passwd leaked into a message
