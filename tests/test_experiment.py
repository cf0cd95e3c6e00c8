"""Sweeps: same CSV from local processes and a real Dask cluster, resumption after a SIGKILL, plots,
ranges, and the commands docs/experiments.md shows."""

from __future__ import annotations

import csv
import json
import io
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from statistics import stdev
from xml.etree import ElementTree

import pytest
from click.testing import CliRunner

from abte_dsl import experiment
from abte_dsl.cli import main
from abte_dsl.errors import AbteError
from abte_dsl.ge.evolution import EvolutionConfig
from abte_dsl.experiment import EXPERIMENTS, METRICS, SUITES, Cell, parse_range, read_results, run_sweep, series

ROOT = Path(__file__).resolve().parent.parent
# These tests are about the sweep (cells, workers, resumption), not the grammar: they evolve from the
# template grammar, whose GE converges on copies and so costs a fraction of the paper grammar's.
TEMPLATE = ["--grammar", "grammars/abte_template.bnf"]
SMALL = ["coverage-vs-tasks", "--tasks-range", "12,16", "--seeds", "2", "--methods", "abte,greedy", *TEMPLATE]


def fake_metrics(cell: Cell) -> dict:
    """Metrics that depend only on the cell, for tests of the sweep machinery without simulations."""
    value = float(cell.tasks * 10 + cell.groups + cell.seed / 10)
    return {k: (cell.tasks if k.startswith("tasks_") else value) for k in METRICS}


def failing_at_16(cell: Cell) -> dict:
    if cell.tasks == 16:
        raise ValueError("cell 16 broke")
    return fake_metrics(cell)


def killing_once(marks: Path, cell: Cell) -> dict:
    """Metrics, but the worker running cell 16 SIGKILLs itself the first time (a mark says it did)."""
    mark = marks / f"{cell.tasks}-{cell.seed}"
    if cell.tasks == 16 and not mark.exists():
        mark.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return fake_metrics(cell)


def killing_always(cell: Cell) -> dict:
    if cell.tasks == 16:
        os.kill(os.getpid(), signal.SIGKILL)
    return fake_metrics(cell)


def without_wall(text: str) -> list[list[str]]:
    rows = list(csv.reader(io.StringIO(text)))
    wall = rows[0].index("wall_s")
    return [r[:wall] + r[wall + 1:] for r in rows]


def experiment_cli(*args: str) -> str:
    result = CliRunner().invoke(main, ["experiment", *args], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return result.stdout


# ------------------------------------------------------------------------------------- executors agree

def test_local_processes_and_dask_cluster_give_the_same_csv(tmp_path, monkeypatch):
    from dask.distributed import LocalCluster

    monkeypatch.chdir(ROOT)
    experiment_cli(*SMALL, "--workers", "2", "--out", str(tmp_path / "local"))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        experiment_cli(*SMALL, "--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "dask"))
    local = (tmp_path / "local" / "results.csv").read_text()
    dask = (tmp_path / "dask" / "results.csv").read_text()
    assert len(local.splitlines()) == 1 + 2 * 2 * 2
    assert without_wall(local) == without_wall(dask)


def test_inline_and_process_pool_agree_on_the_tiny_world(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    args = ["energy-vs-tasks", "--scenario", "scenarios/tiny.xml", "--tasks-range", "1:4", "--seeds", "2"]
    experiment_cli(*args, "--out", str(tmp_path / "one"))
    experiment_cli(*args, "--workers", "2", "--out", str(tmp_path / "two"))
    one, two = ((tmp_path / d / "results.csv").read_text() for d in ("one", "two"))
    assert without_wall(one) == without_wall(two)


# ------------------------------------------------------------------------------------------ resumption

def parsed(path: Path) -> list[dict]:
    """The rows of a results.csv, checking it is whole: the full header and every field of every row."""
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    assert tuple(reader.fieldnames) == experiment.COLUMNS
    assert all(None not in r and all(v not in (None, "") for v in r.values()) for r in rows)
    return rows


def kill_after_first_rows(args: list[str], results: Path, rows: int = 1, timeout: float = 60) -> None:
    """Start the sweep as a real process and SIGKILL its whole group once ``rows`` rows have landed,
    parsing the file every time it is seen."""
    proc = subprocess.Popen([sys.executable, "-m", "abte_dsl", "experiment", *args], cwd=ROOT,
                            start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if results.exists() and len(parsed(results)) >= rows:
                break
            time.sleep(0.01)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def test_a_killed_sweep_resumes_keeping_finished_rows(tmp_path, monkeypatch):
    out = tmp_path / "sweep"
    args = ["coverage-vs-tasks", "--tasks-range", "12:24:4", "--methods", "abte,greedy", *TEMPLATE,
            "--out", str(out)]
    kill_after_first_rows(args, out / "results.csv")
    before = (out / "results.csv").read_text().splitlines()
    cells = EXPERIMENTS["coverage-vs-tasks"].cells(("abte", "greedy"), (1,))
    assert 2 <= len(before) < 1 + len([c for c in cells if c.tasks <= 24]), "the kill came too late to test"

    monkeypatch.chdir(ROOT)
    experiment_cli(*args)
    after = (out / "results.csv").read_text().splitlines()
    assert set(before) <= set(after)
    assert [(r["method"], int(r["tasks"])) for r in parsed(out / "results.csv")] == \
        [(m, t) for m in ("abte", "greedy") for t in (12, 16, 20, 24)]


def test_a_failing_cell_keeps_the_rows_finished_before_it(tmp_path):
    cells = [Cell("abte", t, 3, 1) for t in (12, 16)]
    with pytest.raises(ValueError, match="cell 16 broke"):
        run_sweep(cells, failing_at_16, tmp_path / "results.csv")
    assert list(read_results(tmp_path / "results.csv")) == [cells[0]]


def test_a_killed_worker_costs_its_cells_one_more_try(tmp_path):
    from functools import partial

    cells = [Cell("abte", t, 3, s) for t in (12, 16, 20) for s in (1, 2)]
    rows = run_sweep(cells, partial(killing_once, tmp_path), tmp_path / "results.csv", workers=2)
    assert sorted(rows) == cells and sorted(read_results(tmp_path / "results.csv")) == cells


def test_a_cell_that_kills_its_worker_twice_is_named_and_the_others_are_kept(tmp_path):
    cells = [Cell("abte", t, 3, 1) for t in (12, 16, 20)]
    with pytest.raises(AbteError) as err:
        run_sweep(cells, killing_always, tmp_path / "results.csv", workers=2)
    assert str(err.value) == ("--workers: 1 cell not run: the worker process running it died, on every try "
                              "(abte-16-3-1) (a worker killed by a signal or for lack of memory; the finished "
                              "cells are in results.csv, and the same command runs the others again)")
    assert sorted(read_results(tmp_path / "results.csv")) == [cells[0], cells[2]]


def test_a_sweep_goes_on_after_a_worker_is_killed(tmp_path):
    """``abte experiment --workers 2`` as a real process, one of its workers SIGKILLed from outside."""
    out = tmp_path / "sweep"
    args = [sys.executable, "-m", "abte_dsl", "experiment", "coverage-vs-tasks", "--tasks-range", "12:28:4",
            "--methods", "abte", *TEMPLATE, "--workers", "2", "--out", str(out)]
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
    deadline, killed = time.monotonic() + 60, None
    while killed is None and proc.poll() is None and time.monotonic() < deadline:
        workers = children.read_text().split() if children.exists() else []
        if workers:
            time.sleep(0.2)  # into a cell
            killed = int(workers[0])
            os.kill(killed, signal.SIGKILL)
        time.sleep(0.01)
    _, err = proc.communicate(timeout=300)
    assert killed is not None, "the sweep ended before a worker was seen"
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "BrokenProcessPool" not in err
    assert [int(r["tasks"]) for r in parsed(out / "results.csv")] == [12, 16, 20, 24, 28]


def test_rerun_skips_finished_cells(tmp_path):
    cells = [Cell(m, t, 3, s) for m in ("abte", "greedy") for t in (12, 16) for s in (1, 2)]
    run_sweep(cells[:3], fake_metrics, tmp_path / "results.csv", workers=2)
    first = (tmp_path / "results.csv").read_text().splitlines()
    seen = []
    run_sweep(cells, fake_metrics, tmp_path / "results.csv", progress=lambda c, done, total, row: seen.append(c))
    assert seen == cells[3:]
    assert set(first) <= set((tmp_path / "results.csv").read_text().splitlines())


def test_results_with_other_columns_are_refused(tmp_path):
    (tmp_path / "results.csv").write_text("method,tasks,groups,seed,coverage_pct\nabte,12,3,1,100\n")
    with pytest.raises(AbteError) as err:
        run_sweep([Cell("abte", 12, 3, 1)], fake_metrics, tmp_path / "results.csv")
    assert str(err.value) == (f"{tmp_path / 'results.csv'}:1:1: results.csv has other columns than this version "
                              "writes (choose another --out folder)")


def test_cli_refuses_to_resume_from_other_inputs(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    args = ["coverage-vs-tasks", "--scenario", "scenarios/tiny.xml", "--tasks-range", "2", "--out", str(tmp_path)]
    experiment_cli(*args)
    experiment_cli(*args, "--order", "priority")  # the scenario's own order: the same inputs
    result = CliRunner().invoke(main, ["experiment", *args, "--order", "listed"])
    assert result.exit_code == 2
    assert result.output.strip() == (f"{tmp_path / 'settings.json'}:1:1: the results here were made with other "
                                     "inputs (order changed) (choose another --out folder, or delete this one)")


def test_a_setting_left_to_its_default_is_an_input(tmp_path, monkeypatch):
    """settings.json digests each setting as read, defaults included: a file that spells out a default
    is the same evolution as one that leaves it out, another value is another one, and a folder whose
    evolution digest differs (made before a default changed) is refused."""
    monkeypatch.chdir(ROOT)
    text = (ROOT / "scenarios" / "tiny.xml").read_text().replace('grammar="../', f'grammar="{ROOT}/')
    settings = {}
    for name, value in (("default", None), ("spelled", EvolutionConfig().max_replace_depth), ("other", 12)):
        path = tmp_path / f"{name}.xml"
        spelled = f'<evolution max_replace_depth="{value}" '
        path.write_text(text if value is None else text.replace("<evolution ", spelled))
        settings[name] = experiment.CellJob(str(path), ("trees/nodes.xml",), "trees/command.xml").settings()
    assert settings["default"]["evolution"] == settings["spelled"]["evolution"] != settings["other"]["evolution"]
    assert settings["default"]["scenario"] != settings["spelled"]["scenario"]
    assert settings["default"]["fitness"] == settings["other"]["fitness"]
    args = ["coverage-vs-tasks", "--scenario", "scenarios/tiny.xml", "--tasks-range", "2",
            "--out", str(tmp_path / "out")]
    experiment_cli(*args)
    recorded = json.loads((tmp_path / "out" / "settings.json").read_text())
    (tmp_path / "out" / "settings.json").write_text(json.dumps({**recorded, "evolution": "0" * 16}))
    result = CliRunner().invoke(main, ["experiment", *args])
    assert result.exit_code == 2 and "(evolution changed)" in result.output


def test_another_grammar_is_another_input(tmp_path, monkeypatch):
    """``--grammar`` evolves every cell from that grammar: recorded in settings.json, so a folder made
    from the scenario's grammar refuses it."""
    monkeypatch.chdir(ROOT)
    args = ["coverage-vs-tasks", "--scenario", "scenarios/tiny.xml", "--tasks-range", "2", "--methods", "abte"]
    experiment_cli(*args, "--out", str(tmp_path / "own"))
    paper = str(ROOT / "grammars" / "disaster_rescue.bnf")  # tiny.xml's own is the template
    experiment_cli(*args, "--grammar", paper, "--out", str(tmp_path / "paper"))
    own, other = (json.loads((tmp_path / d / "settings.json").read_text()) for d in ("own", "paper"))
    assert own["grammar"] != other["grammar"] and own["scenario"] == other["scenario"]
    result = CliRunner().invoke(main, ["experiment", *args, "--grammar", paper, "--out", str(tmp_path / "own")])
    assert result.exit_code == 2 and "grammar changed" in result.output


def test_a_broken_grammar_is_refused_before_any_cell(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    bad = tmp_path / "bad.bnf"
    bad.write_text("<root> ::= <missing>\n")
    result = CliRunner().invoke(main, ["experiment", "coverage-vs-tasks", "--scenario", "scenarios/tiny.xml",
                                       "--tasks-range", "2", "--grammar", str(bad), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and f"{bad}:1:" in result.output and "missing" in result.output
    assert not (tmp_path / "o" / "results.csv").exists()


@pytest.mark.parametrize("args, message", [
    (["--methods", "abte,gredy"], "unknown method 'gredy' (did you mean greedy?)"),
    (["--tasks-range", "40:12"], "'40:12' is an empty range"),
    (["--scenario", "scenarios/tiny.xml", "--tasks-range", "9"], "--tasks 9 asks for more than the 4 tasks listed"),
])
def test_bad_experiment_options(args, message, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    result = CliRunner().invoke(main, ["experiment", "coverage-vs-tasks", "--out", str(tmp_path), *args])
    assert result.exit_code == 2 and message in result.output
    assert not (tmp_path / "results.csv").exists()


# ------------------------------------------------------------------------------------- ranges and series

@pytest.mark.parametrize("text, expected", [
    ("12:120:4", tuple(range(12, 121, 4))),
    ("1:15", tuple(range(1, 16))),
    ("12,40,60", (12, 40, 60)),
    ("60,12,12", (12, 60)),
    ("7", (7,)),
    ("12:24:5", (12, 17, 22)),
])
def test_parse_range(text, expected):
    assert parse_range(text) == expected


@pytest.mark.parametrize("text", ["", "a", "12:x", "40:12", "1:10:0", "1:10:-2", "1:2:3:4", "0,4", "-3", "4,,5"])
def test_parse_range_rejects(text):
    with pytest.raises(AbteError, match="range"):
        parse_range(text)


def test_series_means_and_sample_std_over_seeds():
    exp = EXPERIMENTS["coverage-vs-tasks"]
    values = {1: 100.0, 2: 80.0, 3: 90.0}
    rows = {Cell("abte", 12, 3, s): {"coverage_pct": str(v)} for s, v in values.items()}
    rows[Cell("abte", 16, 3, 1)] = {"coverage_pct": "50.0"}
    rows[Cell("greedy", 12, 3, 1)] = {"coverage_pct": "40.0"}
    rows[Cell("abte", 12, 5, 1)] = {"coverage_pct": "0.0"}  # another group count: not on this figure
    rows[Cell("abte", 13, 3, 1)] = {"coverage_pct": "0.0"}  # not one of its task counts
    out = series(rows, exp, "coverage_pct")
    assert list(out) == ["abte", "greedy"]
    assert out["abte"] == ([12, 16], [90.0, 50.0], [pytest.approx(stdev(values.values())), 0.0])
    assert out["greedy"] == ([12], [40.0], [0.0])


def test_series_on_groups_is_drawn_in_robots():
    exp = EXPERIMENTS["coverage-vs-groups"]
    rows = {Cell("greedy", 120, g, 1): {"coverage_pct": str(g * 10.0)} for g in (3, 1, 2)}
    rows[Cell("greedy", 60, 1, 1)] = {"coverage_pct": "99"}
    assert series(rows, exp, "coverage_pct") == {"greedy": ([4, 8, 12], [10.0, 20.0, 30.0], [0.0, 0.0, 0.0])}


def test_fig6_band_is_the_std_over_robots():
    exp = EXPERIMENTS["energy-vs-tasks"]
    rows = {Cell("abte", 12, 3, s): {"energy_mean_pct": str(m), "energy_std_pct": str(sd)}
            for s, m, sd in ((1, 10.0, 2.0), (2, 20.0, 4.0))}
    assert series(rows, exp, "energy_mean_pct") == {"abte": ([12], [15.0], [3.0])}


def fig8_rows(tasks, groups):
    return {Cell(m, t, groups, 1): {"coverage_pct": str(c)} for m, c in (("abte", 90.0), ("greedy", 40.0))
            for t in tasks}


def svg_of(tmp_path, rows, name, paper=True):
    from abte_dsl.experiment import plot

    exp = EXPERIMENTS[name]
    exp = replace(exp, tasks=tuple(sorted({c.tasks for c in rows})), groups=tuple(sorted({c.groups for c in rows})))
    plot(rows, exp, tmp_path, paper)
    return (tmp_path / f"{name}.svg").read_text()


def test_plots_label_from_the_data_and_title_with_the_figure(tmp_path):
    svg = svg_of(tmp_path, fig8_rows((12, 60), 3), "coverage-vs-tasks")
    assert "Fig. 8: High-priority coverage by the number of tasks" in svg and "tasks (12 robots)" in svg
    assert "abte, the paper's value" in svg
    svg = svg_of(tmp_path, fig8_rows((12, 60), 2), "coverage-vs-tasks")  # 8 robots: not the paper's setting
    assert "tasks (8 robots)" in svg and "paper" not in svg
    svg = svg_of(tmp_path, fig8_rows((12, 60), 3), "coverage-vs-tasks", paper=False)  # e.g. --energy 10000
    assert "paper" not in svg
    rows = {Cell("abte", 60, g, 1): {"coverage_pct": "50"} for g in (1, 15)}
    svg = svg_of(tmp_path, rows, "coverage-vs-groups")
    assert "Fig. 9" in svg and "robots (60 tasks)" in svg and "paper" not in svg


def test_abte_is_drawn_red(tmp_path):
    from matplotlib.colors import to_hex

    svg = svg_of(tmp_path, fig8_rows((12, 60), 3), "coverage-vs-tasks")
    assert to_hex("tab:red") in svg


# ---------------------------------------------------------------------------------------------- plots

def test_every_figure_plots_png_and_svg(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    output = experiment_cli("all", "--scenario", "scenarios/tiny.xml", "--tasks-range", "1:4",
                            "--groups-range", "1,2", "--seeds", "2", "--out", str(tmp_path))
    names = SUITES["all"]
    assert output.split() == [str(tmp_path / f"{n}{s}") for n in names for s in (".png", ".svg")]
    for name in names:
        assert (tmp_path / f"{name}.png").read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
        svg = ElementTree.parse(tmp_path / f"{name}.svg").getroot()
        assert svg.tag == "{http://www.w3.org/2000/svg}svg"
        assert experiment.title(EXPERIMENTS[name]) in (tmp_path / f"{name}.svg").read_text()  # the title


# ----------------------------------------------------------------------------------- the doc's commands

def doc_commands() -> list[str]:
    text = (ROOT / "docs" / "experiments.md").read_text()
    blocks = re.findall(r"```sh\n(.*?)```", text, re.S)
    return [line.strip() for b in blocks for line in b.splitlines() if line.strip().startswith("abte experiment")]


def test_the_doc_shows_commands():
    assert any("tiny.xml" in c for c in doc_commands()) and any("tiny.xml" not in c for c in doc_commands())


@pytest.mark.parametrize("command", [c for c in doc_commands() if "tiny.xml" in c])
def test_cheap_doc_commands_run(command, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    args = command.split()[2:]
    args[args.index("--out") + 1] = str(tmp_path)
    experiment_cli(*args)
    assert read_results(tmp_path / "results.csv")


@pytest.mark.parametrize("command", [c for c in doc_commands() if "tiny.xml" not in c])
def test_full_doc_commands_are_valid(command, tmp_path, monkeypatch):
    """The long sweeps, with the cells stubbed out: their options parse and their cells are the figures'."""
    swept = []

    def stub(cells, evaluate, results, workers=1, scheduler=None, progress=None, settings=None):
        swept.extend(cells)
        return {c: {k: "0" for k in METRICS} for c in cells}

    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(experiment, "run_sweep", stub)
    args = command.split()[2:]
    args[args.index("--out") + 1] = str(tmp_path)
    experiment_cli(*args)
    assert swept and {c.method for c in swept} <= {"abte", "greedy", "geese"}


# ------------------------------------------------------------------------------- what can go wrong

def test_an_unreachable_scheduler_is_an_error_naming_the_option(tmp_path, monkeypatch):
    import dask
    import distributed  # noqa: F401 -- loads its configuration, which config.set would otherwise replace

    monkeypatch.chdir(ROOT)
    args = ["coverage-vs-tasks", "--scenario", "scenarios/tiny.xml", "--tasks-range", "2", "--out", str(tmp_path)]
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        result = CliRunner().invoke(main, ["experiment", *args, "--scheduler", "tcp://127.0.0.1:1"])
    assert result.exit_code == 2, result.output
    assert result.output.startswith("--scheduler: no Dask scheduler answers at tcp://127.0.0.1:1 (waited 1s) (start")
    assert list(tmp_path.iterdir()) == []  # nothing recorded for a sweep that never started


@pytest.mark.parametrize("address, detail", [
    ("tcp://host:notaport", "invalid literal for int()"),
    ("foo://host:8786", "unknown address scheme 'foo'"),
    ("tcp://", "missing port number"),
    ("tcp://127.0.0.1:99999", "port 99999 is not between 1 and 65535"),
])
def test_a_malformed_scheduler_address_is_an_error(address, detail, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    args = ["coverage-vs-tasks", "--scenario", "scenarios/tiny.xml", "--tasks-range", "2", "--out", str(tmp_path)]
    result = CliRunner().invoke(main, ["experiment", *args, "--scheduler", address])
    assert result.exit_code == 2, result.output
    assert result.output.startswith(f"--scheduler: '{address}' is not a Dask scheduler address: ")
    assert detail in result.output and "(write tcp://HOST:PORT" in result.output


HEADER = ",".join(experiment.COLUMNS)
ROW = "abte,12,3,1,1.0,2.0,3.0,100.0,4,0,12,5.0,6.0,0.100"


@pytest.mark.parametrize("row, where, message", [
    ("abte,12,3,1,1.0,2.0,3.0,lots,4,0,12,5.0,6.0,0.100", "2:25", "coverage_pct is 'lots', not a finite number"),
    ("abte,12,3,1,nan,2.0,3.0,100.0,4,0,12,5.0,6.0,0.100", "2:13", "energy_mean_pct is 'nan', not a finite number"),
    ("abte,twelve,3,1,1.0,2.0,3.0,100.0,4,0,12,5.0,6.0,0.100", "2:6", "tasks is 'twelve', not a whole number >= 1"),
    ("abte,12,0,1,1.0,2.0,3.0,100.0,4,0,12,5.0,6.0,0.100", "2:9", "groups is '0', not a whole number >= 1"),
    ("abtee,12,3,1,1.0,2.0,3.0,100.0,4,0,12,5.0,6.0,0.100", "2:1", "method is 'abtee', not one of abte, greedy, geese, team-ge, random-search, generation-0, expert, bound, ssi, insertion"),
    ("abte,12,3,1,1.0\n" + ROW, "2:1", "row has 5 fields, expected 14"),  # cut, with a whole row after it
])
def test_a_bad_row_in_results_is_an_error_with_its_position(row, where, message, tmp_path):
    results = tmp_path / "results.csv"
    results.write_text(f"{HEADER}\n{row}\n")
    with pytest.raises(AbteError) as err:
        run_sweep([Cell("abte", 12, 3, 1)], fake_metrics, results)
    assert str(err.value) == f"{results}:{where}: {message} (delete the row to rerun its cell)"


@pytest.mark.parametrize("cut", [5, 30, 50], ids=["in-the-last-field", "mid-row", "after-the-cell"])
def test_a_torn_last_row_is_rerun(cut, tmp_path):
    results = tmp_path / "results.csv"
    cells = [Cell("abte", t, 3, 1) for t in (12, 16)]
    run_sweep(cells, fake_metrics, results)
    whole = results.read_text()
    results.write_text(whole[:-cut])  # a copy that stopped short
    seen = []
    run_sweep(cells, fake_metrics, results, progress=lambda c, done, total, row: seen.append(c))
    assert seen == cells[1:]
    assert without_wall(results.read_text()) == without_wall(whole)


@pytest.mark.parametrize("text, where, message", [
    ("{not json", "1:2", "settings.json is not JSON: Expecting property name enclosed in double quotes"),
    ('{"order": "priority",\n', "2:1", "settings.json is not JSON: Expecting property name enclosed"),
    ("[1, 2]", "1:1", "settings.json is not a JSON object"),
])
def test_a_corrupt_settings_file_is_an_error_with_its_position(text, where, message, tmp_path):
    results = tmp_path / "results.csv"
    run_sweep([Cell("abte", 12, 3, 1)], fake_metrics, results, settings={"order": "priority"})
    (tmp_path / "settings.json").write_text(text)
    with pytest.raises(AbteError) as err:
        run_sweep([Cell("abte", 12, 3, 1)], fake_metrics, results, settings={"order": "priority"})
    assert str(err.value).startswith(f"{tmp_path / 'settings.json'}:{where}: {message}")


def test_results_that_are_not_text_are_an_error(tmp_path):
    results = tmp_path / "results.csv"
    results.write_bytes(HEADER.encode() + b"\n\xff\xfe\n")
    with pytest.raises(AbteError, match=r"results.csv:1:1: results.csv is not UTF-8 text"):
        read_results(results)


def test_a_sweep_with_no_live_worker_fails_after_its_deadline(tmp_path):
    from dask.distributed import Client, LocalCluster

    results, cells = tmp_path / "results.csv", [Cell("abte", t, 3, 1) for t in (12, 16)]
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        run_sweep(cells[:1], fake_metrics, results, scheduler=cluster.scheduler_address)
        with Client(cluster) as client:
            cluster.scale(0)
            deadline = time.monotonic() + 10
            while client.nthreads() and time.monotonic() < deadline:
                time.sleep(0.05)
            assert not client.nthreads(), "the worker did not leave"
        start = time.monotonic()
        with pytest.raises(AbteError) as err:
            run_sweep(cells, fake_metrics, results, scheduler=cluster.scheduler_address, no_worker_deadline=1.0)
    assert str(err.value).startswith("--scheduler: no Dask worker alive for 1 s, 1 cells still to run (start workers")
    assert 1.0 <= time.monotonic() - start < 8
    assert list(read_results(results)) == cells[:1]  # the finished cell is kept


def test_the_coverage_bound_methods_are_the_bounds():
    """The sweeps and the command line name the bound's methods without importing it; they are its."""
    from abte_dsl import bound
    from abte_dsl.methods import BOUND_METHODS

    assert BOUND_METHODS == bound.METHODS


def test_a_dask_task_is_named_for_its_cell():
    """The dashboard shows which cell a task runs, though the executors know nothing of cells' fields."""
    from abte_dsl.executors import label

    assert label(Cell("team-ge", 12, 3, 7)) == "team-ge-12-3-7"


def test_ctrl_c_stops_the_sweep_with_exit_130(tmp_path):
    out = tmp_path / "sweep"
    # 1,600 cells, some 100 s of work: the group's signal lands in it however late a loaded machine sends it
    args = ["coverage-vs-tasks", "--scenario", "scenarios/tiny.xml", "--tasks-range", "1:4", "--seeds", "200",
            "--out", str(out)]
    proc = subprocess.Popen([sys.executable, "-m", "abte_dsl", "experiment", *args], cwd=ROOT,
                            start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (out / "results.csv").exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole group
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert f"interrupted: finished cells are in {out / 'results.csv'}; the same command resumes" in stderr
    assert "Traceback" not in stderr and "Aborted!" not in stderr
    parsed(out / "results.csv")


# ------------------------------------------------------------------------------------ plots for a reader

def swept(methods=("abte", "greedy"), seeds=(1, 2, 3)) -> dict:
    """Rows of fake metrics for Fig. 6's cells (12 robots), every method and seed."""
    exp = EXPERIMENTS["energy-vs-tasks"]
    return {c: experiment.format_row(fake_metrics(c), 0.1) for c in exp.cells(methods, seeds)}


def test_the_plots_labels_stay_inside_the_figure_and_its_title_is_words():
    exp = EXPERIMENTS["energy-vs-tasks"]
    fig = experiment.figure(swept(), exp)
    fig.tight_layout()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        label = ax.yaxis.label.get_window_extent(renderer)
        assert fig.bbox.y0 <= label.y0 and label.y1 <= fig.bbox.y1, (ax.get_ylabel(), label, fig.bbox)
    words = fig._suptitle.get_text()
    assert words.startswith(f"{exp.figure}: ") and exp.name not in words and "-vs-" not in words, words
    experiment.pyplot().close(fig)


def test_the_legend_says_what_the_band_spans_and_marks_the_papers_points():
    exp = EXPERIMENTS["energy-vs-tasks"]
    fig = experiment.figure(swept(), exp)
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert "abte, ± σ over the 12 robots (mean over 3 seeds)" in labels and "abte, mean" in labels
    assert any(label.endswith("the paper's value") for label in labels) == bool(exp.paper)
    experiment.pyplot().close(fig)
    coverage = EXPERIMENTS["coverage-vs-tasks"]
    fig = experiment.figure(swept(), coverage)
    assert "greedy, ± σ over 3 seeds" in fig.axes[0].get_legend_handles_labels()[1]
    experiment.pyplot().close(fig)


def test_settings_json_holds_the_settings_beside_their_digests(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    experiment_cli("coverage-vs-tasks", "--scenario", "scenarios/tiny.xml", "--tasks-range", "2", "--methods",
                   "greedy", "--out", str(tmp_path / "out"))
    recorded = json.loads((tmp_path / "out" / "settings.json").read_text())
    readable = recorded["settings"]
    assert readable["evolution"]["population"] == 20 and readable["evolution"]["generations"] == 10
    assert readable["order"] == "priority" and readable["files"]["scenario"].endswith("scenarios/tiny.xml")
    assert readable["fitness"]["alpha"] == 0.02
    assert len(recorded["evolution"]) == 16  # the digest the resumption compares
