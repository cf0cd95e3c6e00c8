"""The run folder's page (``abte run``, ``abte report``) and what the terminal shows: help and tables
that fit 80 columns, progress bars, plain text under NO_COLOR or off a terminal."""

from __future__ import annotations

import io
import json
import re

import click
import pytest
from click.testing import CliRunner
from rich.console import Console

from abte_dsl.cli import main, terminal
from abte_dsl.experiment import Cell

ESCAPE = "\x1b["


def commands(group=main, path=()):
    """Every command's argument path, the group's own included."""
    yield path
    ctx = click.Context(group)
    for name in group.list_commands(ctx) if isinstance(group, click.Group) else ():
        yield from commands(group.get_command(ctx, name), (*path, name))


@pytest.mark.parametrize("path", list(commands()), ids=lambda p: " ".join(p) or "abte")
def test_every_help_fits_80_columns_without_truncation(path):
    result = CliRunner().invoke(main, [*path, "--help"], env={"COLUMNS": "80"}, prog_name="abte")
    assert result.exit_code == 0, result.output
    assert max(map(len, result.output.splitlines())) <= 80
    text = "\n".join(line for line in result.output.splitlines() if "Usage:" not in line)
    assert "..." not in text and "…" not in text  # only the usage line's ARGS... may end so


def test_the_summary_groups_every_command_as_a_user_thinks():
    text = CliRunner().invoke(main, ["--help"], prog_name="abte").output
    groups = [text.index(title) for title in ("Run and study", "Edit and check files", "Inspect one stage")]
    assert groups == sorted(groups)
    for name in main.list_commands(click.Context(main)):
        assert re.search(rf"│ {name} ", text), name
    assert text.index("│ run ") < text.index("Edit and check files")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """``abte run scenarios/tiny.xml --compare greedy`` (no drawings), with its stdout and stderr."""
    out = tmp_path_factory.mktemp("run") / "out"
    result = CliRunner().invoke(main, ["run", "scenarios/tiny.xml", "--out", str(out), "--no-images",
                                       "--compare", "greedy"], env={"COLUMNS": "80"})
    assert result.exit_code == 0, result.output
    return out, result


def test_the_summary_has_units_and_fits_80_columns(run_dir):
    _, result = run_dir
    assert max(map(len, result.stdout.splitlines())) <= 80
    assert re.search(r"High-priority coverage\s+│\s+[\d.]+ │ %", result.stdout)
    assert re.search(r"Distance travelled.*│ steps", result.stdout)


def test_off_a_terminal_the_bars_are_plain_text(run_dir):
    _, result = run_dir
    assert ESCAPE not in result.stderr and ESCAPE not in result.stdout
    assert re.search(r"evolving robots .* 2/2 0:00:\d\d", result.stderr)
    assert "comparing: greedy" in result.stderr


@pytest.mark.parametrize("env, tty, plain", [({}, True, False), ({"NO_COLOR": "1"}, True, True), ({}, False, True)])
def test_no_color_or_a_pipe_gives_plain_text(monkeypatch, env, tty, plain):
    monkeypatch.delenv("NO_COLOR", raising=False)
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    stream = io.StringIO()
    stream.isatty = lambda: tty
    monkeypatch.setattr("sys.stderr", stream)
    err = terminal.console(stderr=True)
    err.print("[red]red[/red]")
    assert (ESCAPE not in stream.getvalue()) is plain


def test_the_sweep_bar_shows_cells_time_left_and_the_last_result():
    out = io.StringIO()
    with terminal.sweep_progress(Console(file=out, width=80, color_system=None), 3) as hear:
        hear(Cell("abte", 12, 1, 1), 1, 2, {"coverage_pct": "100.000000"})
        hear(Cell("greedy", 120, 15, 2), 2, 2, {"coverage_pct": "24.400000"})
    text = out.getvalue()
    assert "3/3" in text and "greedy 120 tasks 15 groups seed 2: coverage 24 %" in text
    assert max(map(len, text.splitlines())) <= 80


def test_each_bar_counts_its_own_time():
    """The simulation's bar starts when the simulation does, not with the run."""
    clock = [0.0]
    out = io.StringIO()
    with terminal.run_progress(Console(file=out, width=80, color_system=None, get_time=lambda: clock[0]), 2) as hear:
        clock[0] = 50.0
        hear("evolved", "R1")
        clock[0] = 100.0
        hear("evolved", "R2")
        hear("simulation", "2 robots")
        clock[0] = 103.0
    text = out.getvalue()
    assert re.search(r"evolving robots .* 2/2 0:01:40", text) and re.search(r"simulating .* 1/1 +0:00:03", text)


# ---------------------------------------------------------------------------------------------- the page

def test_abte_report_rebuilds_the_page_abte_run_wrote(run_dir, tmp_path):
    out, _ = run_dir
    again = tmp_path / "again.html"
    result = CliRunner().invoke(main, ["report", str(out), "-o", str(again)])
    assert result.exit_code == 0, result.output
    assert again.read_text() == (out / "report.html").read_text()


def test_the_page_has_every_section(run_dir):
    out, _ = run_dir
    page = (out / "report.html").read_text()
    for heading in ("Run", "Grammatical evolution", "Versions", "Time per stage", "Results", "World", "Timeline",
                    "Robots"):
        assert heading in page
    assert "<th>abte</th><th>greedy</th>" in page  # the baseline side by side
    assert "High-priority coverage</td><td>%</td>" in page
    for f in out.rglob("*"):
        if f.is_file() and f.name != "report.html":
            assert f'href="{f.relative_to(out)}"' in page
    assert page.count("<svg") >= 5  # the map, two timelines and both robots' GE curves (no graphviz drawings asked)
    assert "<script" not in page and not re.search(r"""(src|href)=["']https?:""", page)  # nothing to fetch


def test_a_large_team_gets_a_row_each_instead_of_a_card(tmp_path):
    """More robots than the page has cards for: totals by type, then a row per robot that the links of the
    robots that fell short lead to; no robot's card, curve or tree drawing."""
    from pathlib import Path

    from abte_dsl.pages import CARDS

    tiny = Path(__file__).resolve().parents[1] / "scenarios" / "tiny.xml"
    out = tmp_path / "out"
    groups = CARDS // 2 + 1  # tiny.xml has two robot types
    result = CliRunner().invoke(main, ["run", str(tiny), "--groups", str(groups), "--out", str(out), "--no-images",
                                       "--no-btlog"])
    assert result.exit_code == 0, result.output
    page = (out / "report.html").read_text()
    assert f"{2 * groups} robots: more than {CARDS}, so one row each instead of a card" in page
    assert "class='robot'" not in page and "class='robot failed'" not in page
    rows = re.findall(r"<tr id='robot-([^']+)'", page)
    assert rows == [f"{t}-{g}" for g in range(1, groups + 1) for t in ("R1", "R4")]
    assert all(link in rows for link in re.findall(r"<a href='#robot-([^']+)'>", page))
    assert "<th>type</th><th>robots</th>" in page


def test_a_baseline_in_compare_is_the_same_run_as_alone(run_dir, tmp_path):
    out, _ = run_dir
    alone = tmp_path / "greedy"
    result = CliRunner().invoke(main, ["run", "scenarios/tiny.xml", "--out", str(alone), "--no-images",
                                       "--method", "greedy"])
    assert result.exit_code == 0, result.output
    for name in ("metrics.json", "allocation.json", "trace.csv"):
        assert (alone / name).read_text() == (out / "compare" / "greedy" / name).read_text()


def test_a_robot_that_fell_short_is_flagged_at_the_top(run_dir, tmp_path):
    out, _ = run_dir
    folder = tmp_path / "failed"
    import shutil
    shutil.copytree(out, folder)
    metrics = json.loads((folder / "metrics.json").read_text())
    metrics["robots"][0]["stop"] = "ticks"
    (folder / "metrics.json").write_text(json.dumps(metrics))
    result = CliRunner().invoke(main, ["report", str(folder)])
    assert result.exit_code == 0, result.output
    page = (folder / "report.html").read_text()
    robot = metrics["robots"][0]["id"]
    assert page.index("<h2 id='results'>") < page.index("fell short") < page.index("<h2 id='timeline'>")
    assert f"<a href='#robot-{robot}'>{robot}</a>" in page and "stopped: the root-tick limit" in page


def test_an_old_folder_without_run_json_still_gets_a_page(run_dir, tmp_path):
    out, _ = run_dir
    import shutil
    folder = tmp_path / "old"
    shutil.copytree(out, folder, ignore=shutil.ignore_patterns("run.json", "timings.json", "compare"))
    result = CliRunner().invoke(main, ["report", str(folder)])
    assert result.exit_code == 0, result.output
    assert "has no run.json" in (folder / "report.html").read_text()


def test_a_folder_that_is_not_a_run_is_refused(tmp_path):
    result = CliRunner().invoke(main, ["report", str(tmp_path)])
    assert result.exit_code == 2 and "not a run folder: no metrics.json" in result.output
    assert not (tmp_path / "report.html").exists()


def test_every_robot_has_its_own_colour():
    from abte_dsl.pages.plots import robot_colours

    for size in (2, 12, 20, 45):
        team = [f"R{i}" for i in range(size)]
        assert len(set(robot_colours(team).values())) == size
        assert robot_colours(team) == robot_colours(team)


def test_every_robots_colour_reads_on_white():
    """A contrast of at least 3:1 with the white page (WCAG's ratio for lines and marks) for every team size."""
    from abte_dsl.pages.plots import contrast, robot_colours

    for size in range(1, 46):
        for colour in robot_colours([f"R{i}" for i in range(size)]).values():
            assert contrast([int(colour[i:i + 2], 16) / 255 for i in (1, 3, 5)]) >= 3.0, (size, colour)


# ------------------------------------------------------------------------------------- the page's order

def test_the_page_leads_with_its_results_and_ends_with_its_settings_folded(run_dir):
    out, _ = run_dir
    page = (out / "report.html").read_text()
    order = [page.index(h) for h in ("<h2 id='results'>", "<h2 id='timeline'>", "<h2 id='world'>", "<h2>Robots",
                                     "<h2>Settings")]
    assert order == sorted(order)
    assert page.index("High-priority coverage") < page.index("<h2 id='timeline'>")
    assert page.index("<details id='settings'>") < page.index("<h3>Run</h3>") < page.index("<h3>Versions</h3>")


def test_hovers_name_the_task_its_type_start_end_and_energy(run_dir):
    out, _ = run_dir
    page = (out / "report.html").read_text()
    bar = re.search(r"<title>task T1 \(Excavation\): work from (\d+\.\d\d) s to (\d+\.\d\d) s, energy (\d+\.\d)</title>",
                    page)
    assert bar, "no hover on T1's work bar"
    task = re.search(r"<title>task T1 \(Excavation\) at \(14, 10\): R1-1 worked on it from "
                     r"(\d+\.\d\d) s to (\d+\.\d\d) s, energy (\d+\.\d)</title>", page)
    assert task and task.groups() == bar.groups()
    assert re.search(r"<title>task T\d \(\w+\): travel from", page)


def test_each_method_has_its_own_map_readable_at_1400_px(run_dir):
    from abte_dsl.pages.plots import MAP

    out, _ = run_dir
    page = (out / "report.html").read_text()
    assert page.count("<div class='map'>") == 2  # abte and the greedy baseline
    widths = [float(w) for w in re.findall(r"<div class='map'><svg[^>]*? width=\"([\d.]+)pt\"", page)]
    assert len(widths) == 2 and all(MAP <= w and w * 4 / 3 <= 1200 for w in widths), widths  # the page's 1200 px


def test_the_clock_is_in_seconds(run_dir):
    out, _ = run_dir
    page = (out / "report.html").read_text()
    assert re.search(r"clock</t[dh]><td[^>]*>\d+\.\d\d s<", page) and not re.search(r"\d time</td>", page)


def test_a_method_that_executes_nothing_says_why(tmp_path):
    """Robots with too little energy to afford a task: the page's sentence counts it from the run itself."""
    out = tmp_path / "run"
    result = CliRunner().invoke(main, ["run", "scenarios/tiny.xml", "--out", str(out), "--no-images", "--energy",
                                       "0.001", "--compare", "greedy"])
    assert result.exit_code == 0, result.output
    page = (out / "report.html").read_text()
    assert ("<p class='flag' id='nothing-abte'>abte executed no task: no robot moved; 4 of 4 tasks went to no "
            "robot (none could afford them); every robot stopped (nothing left to claim).</p>") in page
    assert "id='nothing-greedy'>greedy executed no task: no robot moved;" in page


def test_the_reason_counts_geeses_random_injections():
    from abte_dsl.pages import nothing_reason

    metrics = {"distance": 0.0, "robots": [{"stop": "ticks"}] * 12,
               "geese": {"genetic_steps": 228, "injections": 228}}
    assert nothing_reason("geese", metrics) == ("geese executed no task: no robot moved; all 228 genetic steps were "
                                                "random injections; every robot stopped (the root-tick limit).")


def test_the_ge_curves_draw_what_evolution_csv_holds(run_dir):
    out, _ = run_dir
    page = (out / "report.html").read_text()
    for words in ("best", "mean of the valid", "distinct trees", "mean tree size (nodes)", "cache hits"):
        assert f">{words}</text>" in page, words
    assert "invalid individuals" not in page  # none in this run: no axis for them
