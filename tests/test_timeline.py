"""The report's timeline (``abte_dsl.pages.timeline``): its spans are the trace's events, worked out by
hand from ``scenarios/tiny.xml``'s round numbers, and the chart draws each span where it is, one row per
robot in team order, for ABTE, a baseline beside it, and a run with a fault."""

from __future__ import annotations

import csv
import re
import shutil
import xml.etree.ElementTree as ET

import pytest
from click.testing import CliRunner

from abte_dsl.cli import main
from abte_dsl.pages.folder import read_folder
from abte_dsl.pages.timeline import Span, timeline
from abte_dsl.world.events import Kind

SVG, XLINK = "{http://www.w3.org/2000/svg}", "{http://www.w3.org/1999/xlink}"


def run(tmp_path_factory, *options):
    out = tmp_path_factory.mktemp("run") / "out"
    result = CliRunner().invoke(main, ["run", "scenarios/tiny.xml", "--out", str(out), "--no-images", *options])
    assert result.exit_code == 0, result.output
    return out


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    """``abte run scenarios/tiny.xml --compare greedy``."""
    return run(tmp_path_factory, "--compare", "greedy")


@pytest.fixture(scope="module")
def faulty(tmp_path_factory):
    """The same run with R1-1 failing when its clock reaches 3."""
    return run(tmp_path_factory, "--fail", "R1-1@3")


def spans(line, robot):
    return [(s.activity, s.task, s.type, round(s.start, 6), round(s.end, 6)) for s in line.spans[robot]]


# Speed 10 steps per time unit; executing takes workload 10 / capability (R1: Excavation 10, the rest 5;
# R4: Search 10, the rest 5). R1-1 is blocked by the obstacle after 5 steps and detours 17 to T1.
R1_1 = [("travel", "T1", "", 0.0, 0.5), ("detour", "T1", "", 0.5, 2.2), ("work", "T1", "Excavation", 2.2, 3.2),
        ("travel", "T3", "", 3.2, 4.1), ("work", "T3", "Communication", 4.1, 6.1),
        ("travel", "T2", "", 6.1, 7.4), ("work", "T2", "Search", 7.4, 9.4)]
R4_1 = [("travel", "T4", "", 0.0, 0.7), ("work", "T4", "Transportation", 0.7, 2.7), ("idle", "", "", 2.7, 9.4)]


def test_each_span_is_what_an_event_took(compared):
    line = timeline(read_folder(compared))
    assert line.team == ("R1-1", "R4-1") and line.end == pytest.approx(9.4)
    assert spans(line, "R1-1") == R1_1 and spans(line, "R4-1") == R4_1
    assert [(m.kind, m.time, m.cause) for m in line.marks["R4-1"]] == [(Kind.STOP, 2.7, "done")]
    assert line.limits == {"Excavation": 30.0, "Communication": 30.0, "Transportation": 30.0}


def test_a_robots_busy_time_is_its_clock(compared):
    """The clock moves only while a robot walks or works, so its bars other than idle add up to it."""
    for folder in (read_folder(compared), read_folder(compared / "compare" / "greedy")):
        line = timeline(folder)
        for outcome in folder.metrics["robots"]:
            busy = sum(s.end - s.start for s in line.spans[outcome["id"]] if s.activity != "idle")
            assert busy == pytest.approx(outcome["clock"]), (folder.method, outcome["id"])


def test_a_failed_robots_bar_ends_at_its_failure(faulty):
    line = timeline(read_folder(faulty))
    assert spans(line, "R1-1") == R1_1[:3]  # no idle after the fault
    assert [(m.kind, m.time, m.cause) for m in line.marks["R1-1"]] == [(Kind.STOP, 3.2, "failed")]
    takeover = [(m.kind, m.task, m.cause) for m in line.marks["R4-1"] if m.kind is Kind.TAKE_OVER]
    assert takeover == [(Kind.TAKE_OVER, "T3", "R1-1"), (Kind.TAKE_OVER, "T2", "R1-1")]
    assert spans(line, "R4-1")[2:] == [("travel", "T3", "", 2.7, 4.1), ("work", "T3", "Communication", 4.1, 6.1),
                                       ("travel", "T2", "", 6.1, 7.4), ("work", "T2", "Search", 7.4, 8.4)]


# ---------------------------------------------------------------------------------------------- the chart

def section(page: str) -> str:
    return page[page.index("<h2 id='timeline'>Timeline</h2>"):page.index("<h2", page.index("<h2 id='timeline'>") + 1)]


def charts(page: str) -> list[ET.Element]:
    return [ET.fromstring(svg) for svg in re.findall(r"<svg.*?</svg>", section(page), re.S)]


def rectangles(group: ET.Element) -> list[tuple[float, float, float]]:
    """Each bar of a chart's group as (left, right, middle height) in the SVG's points (a lone bar is a
    ``<use>`` of a path in ``<defs>``, moved by its x and y)."""
    moved = {u.get(f"{XLINK}href")[1:]: (float(u.get("x", 0)), float(u.get("y", 0))) for u in group.iter(f"{SVG}use")}
    found = []
    for path in group.iter(f"{SVG}path"):
        dx, dy = moved.get(path.get("id"), (0.0, 0.0))
        numbers = [float(n) for n in re.findall(r"-?\d+(?:\.\d+)?", path.get("d"))]
        xs, ys = numbers[0::2], numbers[1::2]
        found.append((min(xs) + dx, max(xs) + dx, (min(ys) + max(ys)) / 2 + dy))
    return sorted(found)


def bars(chart: ET.Element, method: str) -> dict[str, list[tuple[float, float, float]]]:
    return {g.get("id").removeprefix(f"gantt-{method}-"): rectangles(g) for g in chart.iter(f"{SVG}g")
            if g.get("id", "").startswith(f"gantt-{method}-")}


def group(span: Span) -> str:
    return "-".join(filter(None, (span.robot, span.activity, "late" if span.late else "", span.type)))


def test_the_section_follows_the_results_with_a_caption_and_units(compared):
    page = (compared / "report.html").read_text()
    assert page.index("<h2 id='results'>") < page.index("<h2 id='timeline'>") < page.index("<h2 id='world'>")
    text = section(page)
    assert "simulated seconds" in text and "time limits τ" in text
    assert "<h3>abte</h3>" in text and "<h3>greedy</h3>" in text  # each method its own chart
    for chart in charts(page):
        words = [t.text for t in chart.iter(f"{SVG}text")]
        assert "simulated time (s)" in words and "τ = 30 s: Excavation, Communication, Transportation" in words


def test_the_chart_draws_every_span_where_it_is(compared):
    """Each span is one bar of its robot's group, at its times (one scale for the chart), in its own
    robot's row, the rows top to bottom in team order."""
    page = (compared / "report.html").read_text()
    for chart, folder in zip(charts(page), (compared, compared / "compare" / "greedy")):
        line = timeline(read_folder(folder))
        drawn = bars(chart, line.method)
        wanted: dict[str, list[Span]] = {}
        for s in (s for rid in line.team for s in line.spans[rid]):
            wanted.setdefault(group(s), []).append(s)
        assert sorted(drawn) == sorted(wanted)
        assert {k: len(v) for k, v in drawn.items()} == {k: len(v) for k, v in wanted.items()}
        first = drawn[group(line.spans["R1-1"][0])][0]
        scale = (first[1] - first[0]) / (line.spans["R1-1"][0].end - line.spans["R1-1"][0].start)
        rows = {}
        for key, spans_ in wanted.items():
            for span, (left, right, middle) in zip(sorted(spans_, key=lambda s: s.start), drawn[key]):
                assert left == pytest.approx(first[0] + scale * span.start, abs=0.01)
                assert right == pytest.approx(first[0] + scale * span.end, abs=0.01)
                rows.setdefault(span.robot, set()).add(round(middle, 2))
        assert all(len(y) == 1 for y in rows.values())  # a robot's bars share its row
        middles = [rows[r].pop() for r in line.team]
        assert middles == sorted(middles) and len(set(middles)) == len(line.team)  # top to bottom in team order


def test_one_row_per_robot_labelled_in_team_order(compared):
    for chart in charts((compared / "report.html").read_text()):
        labels = [t.text for t in chart.iter(f"{SVG}text") if t.text and t.text.startswith(("R1-1", "R4-1"))]
        assert labels == ["R1-1", "R4-1"]


def test_a_task_type_keeps_its_colour_across_the_charts(compared):
    page = (compared / "report.html").read_text()
    fills = {}
    for chart, method in zip(charts(page), ("abte", "greedy")):
        for g in chart.iter(f"{SVG}g"):
            if "-work-" in g.get("id", ""):
                kind = g.get("id").rsplit("-", 1)[1]
                fills.setdefault(kind, set()).update(re.findall(r"fill: (#\w+)", ET.tostring(g, encoding="unicode")))
    assert len(fills) == 4 and all(len(f) == 1 for f in fills.values())
    assert len({f.pop() for f in fills.values()}) == 4


def test_a_failed_robot_is_flagged_and_its_bar_ends(faulty):
    (chart,) = charts((faulty / "report.html").read_text())
    drawn = bars(chart, "abte")
    assert "R1-1-idle" not in drawn and "R4-1-idle" not in drawn
    assert max(right for key, v in drawn.items() if key.startswith("R1-1-") for _, right, _ in v) < max(
        right for key, v in drawn.items() if key.startswith("R4-1-") for _, right, _ in v)
    words = [t.text for t in chart.iter(f"{SVG}text")]
    assert "R1-1 (fell short)" in words and "failed" in words and "took over a failed robot's tasks" in words


def test_a_trace_without_typed_events_gets_no_timeline(compared, tmp_path):
    folder = tmp_path / "old"
    shutil.copytree(compared, folder, ignore=shutil.ignore_patterns("compare"))
    with (compared / "trace.csv").open(newline="") as f:
        rows = [row[:5] for row in csv.reader(f)]  # time, robot, node, status, event: the words only
    with (folder / "trace.csv").open("w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows(rows)
    result = CliRunner().invoke(main, ["report", str(folder)])
    assert result.exit_code == 0, result.output
    page = (folder / "report.html").read_text()
    assert "No timeline: this folder's trace is from before the events' typed columns" in page
    assert "gantt-" not in page and "<h2 id='world'>World</h2>" in page
