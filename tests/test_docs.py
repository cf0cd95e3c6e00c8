"""Examples in docs/ are real: each snippet matches a file the project ships, and that file loads."""

from __future__ import annotations

import re
from pathlib import Path

from abte_dsl.bt import xml as btxml

ROOT = Path(__file__).resolve().parent.parent


def snippets(doc: str, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", (ROOT / "docs" / doc).read_text(), re.S)


def test_formats_excerpts_stand_in_their_files():
    grammar, = snippets("formats.md", "bnf")
    scenario = snippets("formats.md", "xml")[0]
    assert grammar in (ROOT / "grammars" / "abte_template.bnf").read_text()
    assert scenario in (ROOT / "scenarios" / "tiny.xml").read_text()


def test_formats_tree_example_is_the_shipped_file(palette):
    snippet = snippets("formats.md", "xml")[1]
    shown = btxml.parse_tree(snippet, palette=palette)
    shipped = btxml.read_tree(ROOT / "trees" / "examples" / "fixed_execution.xml", palette)
    assert shown.trees == shipped.trees and shown.main == shipped.main


def test_interop_python_example_runs(monkeypatch):
    (example,) = snippets("interop.md", "python")
    monkeypatch.chdir(ROOT)
    exec(compile(example, "docs/interop.md", "exec"), {})
