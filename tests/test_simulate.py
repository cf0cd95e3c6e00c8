"""Whole-team simulation: the authors' fixed tree on their task list, the cost model by hand-checked
numbers, the stopping rules, the metrics' definitions, and determinism."""

from __future__ import annotations

import csv
import dataclasses
import io
import random
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from abte_dsl.bt.xml import parse_fragment, read_tree
from abte_dsl.command import cost
from abte_dsl.world.options import SimulationOptions
from abte_dsl.world.scenario import SimulationConfig, generate_tasks, read_scenario
from abte_dsl.world.events import Event, Kind
from abte_dsl.world.simulate import simulate, trace_csv

QUIET = SimulationOptions(trace=False)


@pytest.fixture(scope="module")
def fixed(root, palette):
    """The execution tree of reference/README.md, as the project ships it."""
    return read_tree(root / "trees" / "examples" / "fixed_execution.xml", palette).main_tree


@pytest.fixture(scope="module")
def paper(root):
    return read_scenario(root / "scenarios" / "paper_tasks.xml")


def test_fixed_tree_reproduces_the_cost_model_by_hand(paper, fixed, palette):
    """R1-1 from (50, 50) on T1..T5 of the authors' list; every leg is free of obstacles, so
    Pc is Manhattan: 80 + 100 + 142 + 79 + 8 = 409; f = 5, V = 100; execution mu*sigma/C with C = 5, 5,
    10, 5, 10 costs 2000 + 2000 + 1000 + 2000 + 1000 and takes 20 + 20 + 10 + 20 + 10."""
    result = simulate(paper, {"R1-1": fixed}, {"R1-1": ["T1", "T2", "T3", "T4", "T5"]}, palette=palette)
    r1 = result.robots[0]
    assert r1.distance == 409
    assert r1.energy == 20000 - 5 * 409 - 8000 == 9955
    assert r1.clock == pytest.approx(409 / 100 + 80)
    assert r1.energy == pytest.approx(20000 - sum(
        cost.task_energy(d, 5, 100, 100, c) for d, c in ((80, 5), (100, 5), (142, 10), (79, 5), (8, 10))))
    # T3 (Excavation) ends at 20.8 + 21 + 11.42 = 53.22 <= 60; T5 at 84.09 > 60: executed late.
    states = dict(result.tasks)
    assert [states[t] for t in ("T1", "T2", "T3", "T4", "T5")] == ["accomplished"] * 4 + ["timed_out"]
    assert r1.stop == "done" and r1.ticks == 5 and r1.root_failures == 0


def test_fixed_tree_completes_every_affordable_task(paper, fixed, palette):
    """60 tasks dealt round-robin to 12 robots: enough energy for all, so every one is executed."""
    allocation = {r.id: [t.id for t in paper.tasks[i:60:12]] for i, r in enumerate(paper.robots)}
    result = simulate(paper, {r.id: fixed for r in paper.robots}, allocation, palette=palette, options=QUIET)
    states = dict(result.tasks)
    assert all(states[t] in ("accomplished", "timed_out") for ts in allocation.values() for t in ts)
    assert all(r.stop == "done" for r in result.robots)
    assert result.metrics.tasks_accomplished + result.metrics.tasks_timed_out == 60


def test_when_energy_runs_short_the_rest_is_unaffordable(paper, fixed, palette):
    """One robot with 40 tasks cannot do them all. Energy only falls, and by at least f times any
    displacement, so a task it could not afford when it gave it up is unaffordable from where it ends;
    each task it left is therefore one it could not afford (or it stopped at the 10 % threshold)."""
    tasks = [t.id for t in paper.tasks[:40]]
    result = simulate(paper, {"R2-1": fixed}, {"R2-1": tasks}, palette=palette)
    r2 = next(r for r in result.robots if r.id == "R2-1")
    left = [t for t, s in result.tasks if t in tasks and s == "idle"]
    assert left and r2.energy >= cost.RESERVE * 20000
    assert any(e.kind is Kind.GIVE_UP and e.robot == "R2-1" and e.task in left for e in result.events())
    capability = dict(paper.robot("R2-1").type.capabilities)
    for t in map(paper.task, left):
        need = cost.task_energy(cost.path_cost(r2.x, r2.y, t.x, t.y), 5, 100, 100, capability[t.type.name])
        assert r2.stop == "energy" or not cost.affordable(r2.energy, need, 20000)


def test_trace_csv_has_the_old_columns_then_one_per_event_field(paper, fixed, palette):
    tasks = [t.id for t in paper.tasks[:40]]
    result = simulate(paper, {"R2-1": fixed}, {"R2-1": tasks}, palette=palette)
    rows = list(csv.reader(io.StringIO(trace_csv(result.trace))))
    assert rows[0] == ["time", "robot", "node", "status", "event", "kind", "task", "x", "y", "energy", "steps", "cause"]
    assert len(rows) == len(result.trace) + 1
    for record, row in zip(result.trace, rows[1:]):
        assert row[:5] == [repr(record.time), record.robot, record.node, record.status, record.event]
        assert row[5:] == [";".join(str(v) for v in values) for values in zip(*(
            (e.kind.value, e.task, e.x, e.y, e.energy, e.steps, e.cause) for e in record.events))] or (
            not record.events and row[5:] == [""] * 7)
    several = next(row for record, row in zip(result.trace, rows[1:]) if len(record.events) > 1)
    assert several[2:4] == ["GetTasks", "SUCCESS"] and several[5].startswith("give_up;")
    assert several[5].endswith(";select")
    assert several[4].startswith("gives up ") and "; takes " in several[4]


def test_stopping_rules(paper, palette):
    always_fails = parse_fragment("<Sequence><GetTasks/><IsBlocked/></Sequence>", palette)
    result = simulate(paper, {"R1-1": always_fails}, {"R1-1": ["T1"]}, palette=palette, options=QUIET,
                      config=SimulationConfig(max_ticks=200, max_root_failures=50))
    assert (result.robots[0].stop, result.robots[0].ticks, result.robots[0].root_failures) == ("failures", 50, 50)
    idles = parse_fragment("<Sequence><CheckState/></Sequence>", palette)
    result = simulate(paper, {"R1-1": idles}, {"R1-1": ["T1"]}, palette=palette, options=QUIET)
    assert (result.robots[0].stop, result.robots[0].ticks) == ("ticks", 200)
    assert result.robots[1].stop == "idle"


def test_energy_threshold_stops_a_robot(paper, fixed, palette):
    config = SimulationConfig(stop_energy=0.9)  # stop once 10 % is spent: after the first task
    result = simulate(paper, {"R1-1": fixed}, {"R1-1": ["T1", "T2"]}, palette=palette, config=config)
    assert result.robots[0].stop == "energy" and dict(result.tasks)["T2"] == "idle"


def test_metrics_follow_their_definitions(paper, fixed, palette):
    result = simulate(paper, {"R1-1": fixed}, {"R1-1": ["T1", "T2", "T3", "T4", "T5"]}, palette=palette)
    m = result.metrics
    consumed = 20000 - 9955
    assert m.energy_mean_pct == pytest.approx(100 * consumed / (12 * 20000))
    assert m.dissipation_pct == pytest.approx(100 * consumed / 120 / 20000)
    assert m.coverage_pct == pytest.approx(100 * 3 / 90)  # T1, T2, T3 in time; 90 timed tasks
    assert (m.tasks_accomplished, m.tasks_timed_out, m.tasks_total) == (4, 1, 120)
    assert m.distance == 409 and m.makespan == pytest.approx(84.09)
    assert m.energy_std_pct == pytest.approx(100 * (consumed / 20000) / 12 ** 0.5)  # one robot of 12 used


def test_the_trace_records_nodes_and_events(root, palette, fixed):
    tiny = read_scenario(root / "scenarios" / "tiny.xml")
    result = simulate(tiny, {"R1-1": fixed, "R4-1": fixed}, {"R1-1": ["T1", "T2"], "R4-1": ["T4", "T3"]},
                      palette=palette)
    events = [(r.node, e) for r in result.trace for e in r.events]
    blocked = next(e for node, e in events if e.kind is Kind.BLOCKED)
    assert blocked == Event(Kind.BLOCKED, "R1-1", 0.5, 7, 10, 495.0, "T1", 5)
    detour = next((node, e) for node, e in events if e.kind is Kind.DETOUR)
    assert detour == ("AvoidObstacle", Event(Kind.DETOUR, "R1-1", 2.2, 14, 10, 478.0, "T1", 17))
    assert {(node, e.kind, e.task) for node, e in events if e.robot == "R1-1" and e.task == "T1"} == {
        ("GetTasks", Kind.SELECT, "T1"), ("MoveToTask", Kind.BLOCKED, "T1"), ("AvoidObstacle", Kind.DETOUR, "T1"),
        ("ExecuteExcavation", Kind.ACCOMPLISH, "T1")}
    assert events[-1][1].kind is Kind.STOP and events[-1][1].cause == "done"
    # the event column words the same records
    assert [r.event for r in result.trace if r.events and r.events[0].kind is Kind.BLOCKED] == ["blocked at (7, 10)"]
    assert all(r.events == () for r in result.trace if r.node in ("Sequence", "Fallback"))
    assert all(r.time >= 0 for r in result.trace)
    for robot in ("R1-1", "R4-1"):
        times = [r.time for r in result.trace if r.robot == robot]
        assert times == sorted(times)  # each robot's clock is monotone


def test_claiming_baseline_shares_out_the_tasks(root, palette, fixed):
    tiny = read_scenario(root / "scenarios" / "tiny.xml")
    result = simulate(tiny, {"R1-1": fixed, "R4-1": fixed}, palette=palette)
    assert result.metrics.tasks_accomplished + result.metrics.tasks_timed_out == 4
    assert {r.stop for r in result.robots} == {"done"}


@settings(max_examples=10)
@given(st.integers(0, 10 ** 6), st.booleans())
def test_same_seed_same_trace(root, palette, fixed, seed, claiming):
    path = root / "scenarios" / "disaster_rescue.xml"

    def run():
        s = read_scenario(path, tasks=0, groups=1)
        s = dataclasses.replace(s, tasks=generate_tasks(s.task_types, 16, s.world.free_cells(), random.Random(seed)))
        allocation = {r.id: [t.id for t in s.tasks[i::4]] for i, r in enumerate(s.robots)}
        return simulate(s, {r.id: fixed for r in s.robots}, None if claiming else allocation,
                        palette=palette)

    first, second = run(), run()
    assert first == second
    assert sum(1 for _, state in first.tasks if state in ("accomplished", "timed_out")) <= 16


def test_the_example_in_docs_world_md_runs(root, monkeypatch):
    text = (root / "docs" / "world.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks
    monkeypatch.chdir(root)
    for block in blocks:
        exec(compile(block, "docs/world.md", "exec"), {})


def test_cli_simulate_json(root, tmp_path):
    import json
    import shutil

    from click.testing import CliRunner

    from abte_dsl.cli import main

    for robot in ("R1-1", "R4-1"):
        shutil.copy(root / "trees" / "examples" / "fixed_execution.xml", tmp_path / f"{robot}.xml")
    (tmp_path / "allocation.json").write_text(json.dumps({"allocation": [
        {"robot": {"id": "R1-1", "type": "R1"}, "tasks": [{"id": "T1"}, {"id": "T2"}]},
        {"robot": {"id": "R4-1", "type": "R4"}, "tasks": [{"id": "T4"}, {"id": "T3"}]}]}))
    result = CliRunner().invoke(main, ["simulate", str(root / "scenarios" / "tiny.xml"), "--trees", str(tmp_path),
                                       "--allocation", str(tmp_path / "allocation.json"), "--json",
                                       "--trace", str(tmp_path / "trace.csv")])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["metrics"]["tasks_accomplished"] == 4 and data["tasks"]["T1"] == "accomplished"
    assert (tmp_path / "trace.csv").read_text().startswith("time,robot,node,status,event,kind,task,x,y,energy,steps,cause\n")
    bad = CliRunner().invoke(main, ["simulate", str(root / "scenarios" / "tiny.xml"), "--trees", str(tmp_path),
                                    "--tasks", "9"])
    assert bad.exit_code == 2 and "more than the 4 tasks listed" in bad.stderr
