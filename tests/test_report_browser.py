"""The report opened in a real browser (headless Chromium): no console errors, every image and SVG drawn
at a non-zero size, and a screenshot kept in the test's folder; the sections in their order on the screen,
and the tooltip under the mouse over a timeline bar and a task on the map."""

from __future__ import annotations

import re

import pytest
from click.testing import CliRunner

from abte_dsl.cli import main

from browser import hovers, open_page  # tests/browser.py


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


@pytest.mark.requires("chromium")
def test_the_page_leads_with_results_and_its_bars_and_tasks_say_what_they_are(tmp_path):
    pytest.importorskip("playwright", reason="needs the playwright package (pip install -e '.[test]')")
    out = tmp_path / "run"
    result = CliRunner().invoke(main, ["run", "scenarios/tiny.xml", "--out", str(out), "--no-images",
                                       "--compare", "greedy"])
    assert result.exit_code == 0, result.output
    headings, (bar, task) = hovers(out / "report.html", ["#gantt-abte-R1-1-work-Excavation path",
                                                         "div.map g.task"])
    names = [name for name, _ in headings]
    assert names[:3] == ["Results", "Timeline", "World"] and names[-1] == "Settings"
    assert [top for _, top in headings] == sorted(top for _, top in headings)
    assert re.fullmatch(r"task T1 \(Excavation\): work from \d+\.\d\d s to \d+\.\d\d s, energy \d+\.\d", bar), bar
    assert re.fullmatch(r"task T\d \(\w+\) at \(\d+, \d+\): (R\d-\d worked on it .*, energy \d+\.\d|not worked on)",
                        task), task
