"""The report opened in a real browser (headless Chromium): no console errors, every image and SVG drawn
at a non-zero size, and a screenshot kept in the test's folder."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from abte_dsl.cli import main

from browser import open_page  # tests/browser.py


@pytest.mark.requires("chromium")
@pytest.mark.requires("dot")
def test_the_report_renders_in_chromium(tmp_path):
    pytest.importorskip("playwright", reason="needs the playwright package (pip install -e '.[test]')")
    out = tmp_path / "run"
    result = CliRunner().invoke(main, ["run", "scenarios/tiny.xml", "--out", str(out), "--compare", "greedy"])
    assert result.exit_code == 0, result.output
    errors, sizes = open_page(out / "report.html", tmp_path / "report.png")
    assert errors == []
    assert len(sizes) >= 8  # map, two timelines (abte, greedy), command layer, two GE curves, two subtrees
    assert all(width > 0 and height > 0 for _, width, height in sizes), sizes
    assert (tmp_path / "report.png").stat().st_size > 10_000
