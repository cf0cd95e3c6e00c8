"""The page's charts written as SVG directly (``abte_dsl.pages.svg``, ``plots``): round ticks, every
generation and every task drawn where it is, bad values left out instead of breaking the chart; the
page built without matplotlib; and the tree drawings, one ``dot`` process for many, each as if alone."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest
from click.testing import CliRunner

from abte_dsl.cli import main
from abte_dsl.pages import plots, read_folder, svg
from abte_dsl.pages.trace import robot_tasks

SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "out"
    result = CliRunner().invoke(main, ["run", "scenarios/tiny.xml", "--out", str(out), "--no-images"])
    assert result.exit_code == 0, result.output
    return out


@pytest.mark.parametrize("low, high, integer", [(0, 100, True), (0.3, 0.9, False), (-2, 102, True), (0, 1, True),
                                                 (1234.5, 98765.4, False), (0, 7, True)])
def test_linear_ticks_are_few_round_and_inside(low, high, integer):
    ticks = svg.linear_ticks(low, high, integer)
    assert 2 <= len(ticks) <= 7 and all(low - 1e-9 <= t <= high + 1e-9 for t in ticks)
    steps = {round(b - a, 9) for a, b in zip(ticks, ticks[1:])}
    assert len(steps) == 1 and (not integer or all(t == int(t) for t in ticks))
    mantissa = steps.pop() / 10 ** math.floor(math.log10(ticks[1] - ticks[0]))
    assert round(mantissa, 6) in (1, 2, 2.5, 5)


@pytest.mark.parametrize("low, high, wanted", [(800, 60000, [1000, 2000, 5000, 10000, 20000, 50000]),
                                               (3, 7, [5]), (1e-3, 1e9, [10.0 ** d for d in range(-3, 10)])])
def test_log_ticks_are_one_two_five_of_each_decade(low, high, wanted):
    assert svg.log_ticks(low, high) == pytest.approx(wanted)


def test_a_scale_maps_its_ends_and_a_log_scale_its_decades_evenly():
    y = svg.Scale(10, 1000, 200, 0, log=True)
    assert (y(10), y(100), y(1000)) == (200, 100, 0)
    assert svg.Scale(5, 5, 0, 50)(5) == 0  # one value: no division by zero


def generations(best, mean, invalids):
    return [{"generation": str(g), "best": str(b), "mean": str(m), "invalids": str(i)}
            for g, (b, m, i) in enumerate(zip(best, mean, invalids))]


def lines(chart: str) -> list[list[tuple[float, float]]]:
    root = ET.fromstring(chart)
    return [[tuple(map(float, p.split(","))) for p in line.get("points").split()]
            for line in root.iter(f"{SVG}polyline")]


def test_a_curve_has_a_point_per_generation_best_below_mean():
    chart = plots.fitness_curve(generations([900, 500, 100], [5000, 4000, 3000], [3, 1, 0]), "#1f77b4")
    mean, best = lines(chart)
    assert len(best) == len(mean) == 3
    assert [x for x, _ in best] == sorted(x for x, _ in best)
    assert all(b[1] > m[1] for b, m in zip(best, mean))  # lower fitness is drawn lower
    words = [t.text for t in ET.fromstring(chart).iter(f"{SVG}text")]
    for word in ("generation", "fitness (lower is better)", "best", "mean of the valid"):
        assert word in words
    assert "1000" in words  # a log axis: the decades are labelled


def test_the_population_curve_draws_what_evolution_csv_holds_and_no_empty_axis():
    rows = generations([900, 500, 100], [5000, 4000, 3000], [3, 1, 0])
    for g, row in enumerate(rows):
        row |= {"unique": str(20 - g), "size": str(11.5 + g), "cache_hits": "0"}
    words = [t.text for t in ET.fromstring(plots.population_curve(rows, "#000")).iter(f"{SVG}text")]
    assert {"distinct trees", "mean tree size (nodes)", "invalid individuals"} <= set(words)
    assert "cache hits" not in words  # always 0 here
    for row in rows:
        row["invalids"] = "0"
    words = [t.text for t in ET.fromstring(plots.population_curve(rows, "#000")).iter(f"{SVG}text")]
    assert "invalid individuals" not in words and "distinct trees" in words


def test_a_curve_leaves_out_what_it_cannot_draw():
    """A generation with no valid individual has mean 0 (and an infinite best if the whole population is
    invalid): those points are left out of the log axis, and one generation alone still draws."""
    mean, best = lines(plots.fitness_curve(generations([math.inf, 200, 100], [0, 3000, 2000], [100, 4, 0]), "#000"))
    assert len(best) == 2 and len(mean) == 2
    assert lines(plots.fitness_curve(generations([0.0], [0.0], [0]), "#000")) == []  # one point: no line
    ET.fromstring(plots.fitness_curve(generations([-5, 3], [1, 2], [0, 0]), "#000"))  # negative: a linear axis


def test_the_map_draws_every_task_once_filled_when_done_in_time(run_dir):
    folder = read_folder(run_dir)
    chart = ET.fromstring(plots.world_map(folder, plots.robot_colours(folder.team)))
    legend = {t.text for t in chart.iter(f"{SVG}text")}
    markers = [m for m in chart.iter() if m.tag in (f"{SVG}circle", f"{SVG}polygon")]  # tasks in their hover groups
    tasks, done = folder.scenario["tasks"], sum(len(t.in_time) for t in robot_tasks(folder).values())
    shapes = len([e for e in legend if "done in time)" in e or "not done in time)" in e])
    assert len(markers) == len(tasks) + 1 + shapes + 1  # each task, the start, the legend's keys
    assert sum(m.get("fill") == "black" for m in markers) - sum("(done in time)" in e for e in legend) == done
    assert {"obstacle", "start", *folder.team} <= legend


def test_the_page_needs_no_matplotlib(run_dir):
    code = (f"import sys; from abte_dsl import pages; pages.report_html({str(run_dir)!r}); "
            "sys.exit('matplotlib' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


@pytest.mark.requires("dot")
def test_one_dot_process_draws_each_tree_as_if_alone(tmp_path, palette):
    from abte_dsl.bt import render
    from abte_dsl.bt.tree import Node
    from abte_dsl.bt.xml import document
    from abte_dsl.pages import trees

    docs = {f"R{k}": document(Node("Sequence", {}, tuple(Node("AlwaysSuccess") for _ in range(k + 1))))
            for k in range(3)}
    docs["same"] = docs["R1"]
    drawn = trees.draw({name: render.to_dot(doc, palette).source for name, doc in docs.items()})
    for name, doc in docs.items():
        alone = render.to_dot(doc, palette).pipe(format="svg").decode()
        assert drawn[name] == alone[alone.index("<svg"):]
    assert not re.search(r'id="page', "".join(drawn.values()))


@pytest.mark.requires("dot")
def test_robots_with_the_same_tree_get_the_same_files_from_one_drawing(tmp_path, palette, monkeypatch):
    from abte_dsl import report
    from abte_dsl.bt.tree import Node
    from abte_dsl.bt.xml import document

    calls, original = [], report.draw
    monkeypatch.setattr(report, "draw", lambda source, outputs: calls.append(outputs) or original(source, outputs))
    one, other = document(Node("AlwaysSuccess")), document(Node("AlwaysFailure"))
    report.draw_all({"A": one, "B": other, "C": one}, tmp_path, palette)
    assert len(calls) == 2
    for suffix in (".svg", ".png"):
        assert (tmp_path / f"A{suffix}").read_bytes() == (tmp_path / f"C{suffix}").read_bytes()
        assert (tmp_path / f"A{suffix}").read_bytes() != (tmp_path / f"B{suffix}").read_bytes()
