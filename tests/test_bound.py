"""The optimality bound: the model is the world's (a brute force over every allocation, run in the world,
finds the solver's optimum), and the solver's allocation, executed by ``abte simulate``, does what it claims."""

from __future__ import annotations

import itertools
import re
import json
import random
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from abte_dsl import bound
from abte_dsl.bt.xml import read_tree
from abte_dsl.cli import load_palette, main
from abte_dsl.world.options import SimulationOptions
from abte_dsl.world.rescue import World
from abte_dsl.world.scenario import read_scenario
from abte_dsl.world.simulate import simulate

pytest.importorskip("ortools", reason="the bound needs OR-Tools (pip install 'abte_dsl[bound]')")

ROOT = Path(__file__).resolve().parents[1]
QUIET = SimulationOptions(trace=False)
TINY = ROOT / "scenarios" / "tiny.xml"


def tight(tmp_path: Path, limit: float, energy: float) -> Path:
    """tiny.xml (T1 behind the obstacle) with a shorter time limit and a smaller battery, so the choice matters."""
    text = TINY.read_text().replace('time_limit="30"', f'time_limit="{limit}"').replace(
        'energy="500"', f'energy="{energy}"').replace("../grammars", str(ROOT / "grammars"))
    path = tmp_path / f"tight_{limit}_{energy}.xml"
    path.write_text(text)
    return path


def fixed_tree(scenario_path: Path):
    return read_tree(ROOT / "trees" / "examples" / "fixed_execution.xml", load_palette((), scenario_path)).main_tree


def allocations(tasks: list[str], robots: list[str]):
    """Every allocation: each task to one robot or none, every order on every robot."""
    for owner in itertools.product([None, *robots], repeat=len(tasks)):
        groups = [[t for t, o in zip(tasks, owner) if o == r] for r in robots]
        for orders in itertools.product(*(itertools.permutations(g) for g in groups)):
            yield dict(zip(robots, orders))


def best_in_the_world(path: Path) -> tuple[int, float]:
    """(most timed tasks done in time, least energy doing that) over every allocation, each run in the world."""
    scenario, tree = read_scenario(path), fixed_tree(path)
    robots = [r.id for r in scenario.robots]
    best = (-1, 0.0)
    for plan in allocations([t.id for t in scenario.tasks], robots):
        result = simulate(scenario, {r: tree for r in robots}, plan, options=QUIET)
        done = sum(1 for t, state in result.tasks if state == "accomplished" and scenario.task(t).type.time_limit)
        used = sum(r.type.energy for r in scenario.robots) - sum(o.energy for o in result.robots)
        best = max(best, (done, -used))
    return best[0], -best[1]


@pytest.mark.parametrize("limit, energy", [(6, 30), (4, 500), (6, 500)])
def test_the_solvers_optimum_is_the_brute_forces(tmp_path, limit, energy):
    """Energy binds at E0 = 30 (one task), time at tau = 4 (two); at (6, 500) all three fit."""
    path = tight(tmp_path, limit, energy)
    result = bound.solve(read_scenario(path), time_limit=20, prove_energy=True)
    assert result.status == "OPTIMAL" and result.proven and result.detours_never_help
    assert (result.found, result.energy) == best_in_the_world(path)
    assert result.bound == result.found and result.gap == 0


@pytest.mark.parametrize("name", ["tiny.xml", "paper_tasks.xml"])
def test_walk_length_is_the_distance_the_world_walks(name):
    scenario = read_scenario(ROOT / "scenarios" / name)
    world = World(scenario.world, scenario.robots[:1], scenario.tasks)
    agent, rng = world.agents[0], random.Random(3)
    free = [(x, y) for x in range(scenario.world.width + 1) for y in range(scenario.world.height + 1)
            if scenario.world.free(x, y)]
    for _ in range(200):
        t = rng.randrange(len(scenario.tasks))
        agent.reset()
        agent.x, agent.y = rng.choice(free)
        agent.current = t
        task = scenario.tasks[t]
        expected = bound.walk_length(world.terrain, agent.x, agent.y, task.x, task.y)
        agent.move_to_task()
        if agent.blocked:
            agent.avoid_obstacle()
        assert agent.distance == expected or (expected < 0 and agent.current < 0)


def trees_folder(tmp_path: Path, scenario_path: Path) -> Path:
    folder = tmp_path / "trees"
    folder.mkdir()
    for robot in read_scenario(scenario_path).robots:
        shutil.copy(ROOT / "trees" / "examples" / "fixed_execution.xml", folder / f"{robot.id}.xml")
    return folder


@pytest.mark.parametrize("scenario, options", [("tight", []), ("paper", ["--tasks", "12", "--groups", "1"])])
def test_the_bounds_allocation_in_the_world_covers_what_it_claims(tmp_path, scenario, options):
    """abte bound writes allocation.json; abte simulate runs it with the fixed tree: the same count."""
    path = tight(tmp_path, 4, 500) if scenario == "tight" else ROOT / "scenarios" / "paper_tasks.xml"
    out = tmp_path / "allocation.json"
    runner = CliRunner()
    solved = runner.invoke(main, ["bound", str(path), *options, "--time-limit", "20", "-o", str(out)])
    assert solved.exit_code == 0, solved.output
    found = int(solved.stdout.split("found")[1].split()[0])
    assert json.loads(out.read_text())["order"] == "bound"
    simulated = runner.invoke(main, ["simulate", str(path), *options, "--trees", str(trees_folder(tmp_path, path)),
                                     "--allocation", str(out), "--json"])
    assert simulated.exit_code == 0, simulated.output
    metrics = json.loads(simulated.stdout)["metrics"]
    assert metrics["tasks_accomplished"] == found
    assert metrics["tasks_timed_out"] == 0


@pytest.mark.parametrize("args, message", [
    (["bound", "no/such.xml"], "no/such.xml"),
    (["bound", str(TINY), "--time-limit", "0"], "--time-limit"),
])
def test_bad_input_is_exit_2_with_a_message(tmp_path, args, message):
    result = CliRunner().invoke(main, args + ["-o", str(tmp_path / "a.json")])
    assert result.exit_code == 2
    assert message in result.output
    assert not (tmp_path / "a.json").exists()


def test_the_docs_python_example_runs(monkeypatch, capsys):
    (example,) = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "bound.md").read_text(), re.S)
    monkeypatch.chdir(ROOT)
    exec(compile(example, "docs/bound.md", "exec"), {})
    assert capsys.readouterr().out.split() == ["3", "3", "0%"]


def test_at_the_time_limit_it_returns_the_auctions_allocation_the_first_bound_and_the_gap(tmp_path):
    """A limit too short for the solver to start (the tight world needs the search: its auctions fall
    short of the first bound): the answer is still an allocation, a proven bound and their gap."""
    scenario = read_scenario(tight(tmp_path, 6, 500))
    cut = bound.solve(scenario, time_limit=1e-9)
    full = bound.solve(scenario, time_limit=20)
    assert cut.status == bound.TIME_LIMIT and full.status == "OPTIMAL"
    assert cut.found < cut.bound and cut.gap == (cut.bound - cut.found) / cut.bound
    assert cut.found <= full.found <= full.bound <= cut.bound  # the bound holds; the search only improves on it
    said = CliRunner().invoke(main, ["bound", str(tight(tmp_path, 6, 500)), "--time-limit", "1e-9",
                                     "-o", str(tmp_path / "a.json")])
    assert said.exit_code == 0 and "the time limit came before the solver could start" in said.stdout


def test_numbers_that_are_not_whole_at_any_scale_are_rounded_up_and_the_bound_is_not_proven(tmp_path):
    """V = 3: a walk of d steps takes d/3, whole at no decimal scale. Durations are rounded up, so the
    found allocation is still feasible in the world, but the bound is no longer claimed as proven."""
    path = tight(tmp_path, 12, 500)
    path.write_text(path.read_text().replace('speed="10"', 'speed="3"'))
    scenario = read_scenario(path)
    result = bound.solve(scenario, time_limit=10)
    assert not result.proven
    run = simulate(scenario, {r.id: fixed_tree(path) for r in scenario.robots}, result.plan, options=QUIET)
    assert run.metrics.tasks_accomplished == result.found > 0 and run.metrics.tasks_timed_out == 0
