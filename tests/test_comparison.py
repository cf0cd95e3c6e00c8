"""Comparisons (abte_dsl.comparison): methods on fixed scenarios seed by seed, the spread over seeds and the
paired test; the expert method's hand-written tree; ``abte experiment dynamic`` from the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

import abte_dsl as abte
from abte_dsl import comparison as compare
from abte_dsl.cli import main
from abte_dsl.experiment import CellJob

ROOT = Path(__file__).resolve().parent.parent


def test_the_paired_test_is_scipy_s_wilcoxon_and_one_without_a_difference():
    from scipy.stats import wilcoxon

    diffs = [3.0, 1.5, -0.5, 4.0, 2.0, 6.0, 1.0, -1.0, 2.5, 3.5]
    assert compare.wilcoxon(diffs) == pytest.approx(wilcoxon(diffs).pvalue)
    assert compare.wilcoxon([0.0] * 10) == 1.0
    assert compare.wilcoxon([1.0] * 10) < 0.01


def test_a_summary_holds_each_method_s_spread_and_the_paired_difference():
    comparison = compare.Comparison("toy", (("a.xml", ("abte", "random-search")),))
    rows = {"a.xml": {abte_cell(m, s): {"coverage_pct": v, "tasks_accomplished": 1, "energy_mean_pct": 2.0}
                      for m, values in (("abte", (50.0, 60.0, 70.0)), ("random-search", (40.0, 60.0, 50.0)))
                      for s, v in enumerate(values, 1)}}
    digest = compare.summary(comparison, rows)["a.xml"]
    assert digest["methods"]["abte"]["coverage_pct"] == compare.Spread(60.0, 10.0, 50.0, 70.0)
    assert digest["paired"]["mean_difference"] == pytest.approx(10.0) and digest["paired"]["seeds"] == 3
    text = compare.table(comparison, {"a.xml": digest})
    assert "| a | abte | 60.0 ± 10.0 (50.0–70.0) |" in text and "| a | 3 | +10.0 |" in text


def abte_cell(method: str, seed: int):
    from abte_dsl.experiment import Cell

    return Cell(method, 4, 1, seed)


def test_a_comparison_runs_its_scenarios_seed_by_seed_and_writes_its_summary(tmp_path):
    path = ROOT / "tests" / "plugins" / "dynamic_tiny.xml"
    comparison = compare.Comparison("tiny", ((str(path), ("abte", "random-search", "greedy")),))
    job = CellJob(str(path), (str(ROOT / "trees" / "nodes.xml"),), str(ROOT / "trees" / "command.xml"),
                  str(ROOT / "trees" / "greedy.xml"))
    cells = {str(path): compare.cells_of(("abte", "random-search", "greedy"), 4, 1, 2)}
    rows = compare.run_comparison(comparison, {str(path): job}, cells, tmp_path)
    assert len(rows[str(path)]) == 6 and (tmp_path / "dynamic_tiny" / "results.csv").is_file()
    again = compare.run_comparison(comparison, {str(path): job}, cells, tmp_path)  # resumed: nothing runs again
    kept = lambda found: {c: (r["coverage_pct"], r["wall_s"]) for c, r in found[str(path)].items()}
    assert kept(again) == kept(rows)  # the wall times too: the rows were read back, not made again
    paths = compare.write_summary(comparison, compare.summary(comparison, rows), tmp_path)
    assert [p.name for p in paths] == ["summary.md", "summary.json", "tiny.png", "tiny.svg"]
    digest = json.loads((tmp_path / "summary.json").read_text())[str(path)]
    assert digest["paired"]["methods"] == ["abte", "random-search"] and digest["seeds"] == [1, 2]


def test_the_expert_method_runs_the_hand_written_tree_in_every_robot(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "examples" / "charging"))
    plugins = abte.Plugins((abte.load_plugin("abte_charging"),))
    scenario = abte.read_scenario(ROOT / "scenarios" / "dynamic_rescue.xml", plugins=plugins, tasks=8, groups=1)
    project = abte.read_project((str(ROOT / "trees" / "nodes.xml"),), str(ROOT / "trees" / "command.xml"))
    assert project.expert == ROOT / "trees" / "expert.xml"
    result = abte.run(scenario, project, abte.RunOptions("expert"))
    phenotypes = {e.phenotype for e in result.evolved.values()}
    assert len(phenotypes) == 1 and phenotypes.pop().startswith("<Fallback><Sequence><BatteryLow/><Charge/>")
    assert all(len(e.history) == 1 for e in result.evolved.values())  # scored once, nothing searched
    assert result.simulation.metrics.tasks_accomplished > 0


def test_abte_experiment_dynamic_from_the_command_line(tmp_path, monkeypatch):
    """The shipped comparison, with the quick method alone and two seeds."""
    monkeypatch.syspath_prepend(str(ROOT / "examples" / "charging"))
    result = CliRunner().invoke(main, ["--plugin", "abte_charging", "experiment", "dynamic", "--methods", "greedy",
                                       "--seeds", "2", "--scenario", str(ROOT / "scenarios" / "dynamic_rescue.xml"),
                                       "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    table = (tmp_path / "summary.md").read_text()
    for name in ("dynamic_rescue", "dynamic_collapses", "dynamic_energy", "disaster_rescue"):
        assert f"| {name} | greedy |" in table and (tmp_path / name / "results.csv").is_file()


def test_a_comparison_without_its_plugins_is_refused_before_any_cell(tmp_path):
    result = CliRunner().invoke(main, ["experiment", "dynamic", "--methods", "greedy", "--scenario",
                                       str(ROOT / "scenarios" / "dynamic_rescue.xml"), "--out", str(tmp_path)])
    assert result.exit_code == 2 and "plugin 'charging' is not installed" in result.output
    assert not any(tmp_path.iterdir())
