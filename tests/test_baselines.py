"""The greedy and team-ge baselines: the shipped greedy tree, claiming without double execution, the
paper's coverage curve for greedy, and a team fitness that is exactly the team's simulation (GEESE:
tests/test_geese.py)."""

from __future__ import annotations

import pickle
import random
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import pytest
from test_btxml import load_in_btcpp
from test_docs import snippets

from abte_dsl import baselines
from abte_dsl.baselines import TeamFitness, evolve_team, quick_budget, run_team_ge, run_greedy, team_score
from abte_dsl.bt import xml as btxml
from abte_dsl.ge.evolution import EvolutionConfig
from abte_dsl.ge.grammar import read_grammar
from abte_dsl.ge.mapping import sample
from abte_dsl.world.events import EXECUTED
from abte_dsl.world.options import SimulationOptions
from abte_dsl.world.scenario import FitnessConfig, read_scenario
from abte_dsl.world.simulate import simulate

QUIET = SimulationOptions(trace=False)
SMALL_GE = EvolutionConfig(population=20, generations=8, max_tree_depth=7, seed=1)


@pytest.fixture(scope="module")
def greedy(root, palette):
    return btxml.read_tree(root / "trees" / "greedy.xml", palette)


@pytest.fixture(scope="module")
def template(root):
    return read_grammar(root / "grammars" / "abte_template.bnf")


def executions(result) -> Counter:
    return Counter(e.task for e in result.events() if e.kind in EXECUTED)


# ---- the shipped tree ---------------------------------------------------------------------------------

def test_greedy_xml_is_canonical_and_loads_in_btcpp(root, palette, greedy):
    text = (root / "trees" / "greedy.xml").read_text()
    assert btxml.to_xml(greedy, palette) == text
    load_in_btcpp(text, palette)


def test_greedy_xml_says_what_get_tasks_does_with_claiming(greedy):
    (model,) = [m for m in greedy.models if m.id == "GetTasks"]
    assert "nearest idle task" in model.description


def test_docs_show_the_shipped_greedy_tree(palette, greedy):
    (snippet,) = snippets("baselines.md", "xml")
    shown = btxml.parse_tree(snippet, palette=palette)
    assert shown.trees == greedy.trees and shown.main == greedy.main


def test_docs_python_example_runs(root, monkeypatch):
    (example,) = snippets("baselines.md", "python")
    monkeypatch.chdir(root)
    exec(compile(example, "docs/baselines.md", "exec"), {})


# ---- greedy -------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["tiny.xml", "paper_tasks.xml"])
def test_greedy_executes_no_task_twice_and_its_metrics_add_up(root, palette, greedy, name):
    scenario = read_scenario(root / "scenarios" / name)
    result = run_greedy(scenario, greedy, palette=palette)
    sim, m = result.simulation, result.simulation.metrics
    done = executions(sim)
    assert all(n == 1 for n in done.values())
    states = Counter(state for _, state in sim.tasks)
    assert len(done) == states["accomplished"] + states["timed_out"] == m.tasks_accomplished + m.tasks_timed_out
    assert m.tasks_total == len(scenario.tasks) and 0 <= m.coverage_pct <= 100
    assert 0 < m.energy_mean_pct <= 100 and m.distance == sum(r.distance for r in sim.robots)
    assert all(r.energy >= 0.05 * scenario.robot(r.id).type.energy for r in sim.robots)
    assert set(result.trees) == {r.id for r in scenario.robots} and result.history == ()
    assert all(doc.main == "Greedy" for doc in result.documents().values())


def test_greedy_on_tiny_shares_out_every_task(root, palette, greedy):
    result = run_greedy(read_scenario(root / "scenarios" / "tiny.xml"), greedy, palette=palette)
    robots = {e.task: e.robot for e in result.simulation.events() if e.kind in EXECUTED}
    assert sorted(robots) == ["T1", "T2", "T3", "T4"] and set(robots.values()) == {"R1-1", "R4-1"}
    assert result.simulation.metrics.coverage_pct == 100


# The paper (Fig. 8, 12 robots): the baseline covers every high-priority task up to 28 tasks, drops below
# 100 % from 32 and reaches 24.4 % at 120. Measured here: 100, 95.8, 51.1, 25.6.
@pytest.mark.parametrize("tasks, low, high", [(12, 100, 100), (32, 90, 99.9), (60, 40, 60), (120, 20, 30)])
def test_greedy_coverage_follows_the_papers_baseline(root, palette, greedy, tasks, low, high):
    scenario = read_scenario(root / "scenarios" / "paper_tasks.xml", tasks=tasks)
    coverage = run_greedy(scenario, greedy, palette=palette, options=QUIET).simulation.metrics.coverage_pct
    print(f"greedy coverage at {tasks} tasks: {coverage:.1f} %")
    assert low <= coverage <= high


# ---- team-ge: the team fitness --------------------------------------------------------------------------

def test_team_score_is_the_mean_robot_eq14_plus_the_teams_penalty():
    config = FitnessConfig(alpha=1, beta=10, gamma=100, unfinished_penalty=1000)
    # robots: 1 + 10*2 and 9 + 10*4 -> mean 35; tree (w 2, d 3) 1300 once; 2 unfinished 2000
    assert team_score(config, [1, 3], [2, 4], (2, 3, 5), 2) == 35 + 1300 + 2000
    reference = replace(config, formula="reference")
    assert team_score(reference, [50, 150], [100, 0], (2, 3, 4), 0) == 2 + 1 + 5
    assert team_score(reference, [50, 150], [100, 0], (2, 3, 4), 1) == 10008


@pytest.mark.parametrize("name", ["tiny.xml", "disaster_rescue.xml"])
def test_team_fitness_is_the_teams_simulation(root, name):
    scenario = read_scenario(root / "scenarios" / name)
    fitness = TeamFitness(scenario)
    for phenotype in sample(read_grammar(scenario.grammar), 12, random.Random(2), scenario.evolution.limits):
        got = fitness.evaluate_phenotype(phenotype)
        tree = fitness.parse(phenotype)
        sim = simulate(scenario, {r.id: tree for r in scenario.robots}, options=QUIET)
        m = sim.metrics
        assert (got.accomplished, got.finished, got.unfinished) == (
            m.tasks_accomplished, m.tasks_accomplished + m.tasks_timed_out, m.tasks_total - got.finished)
        assert (got.distance, got.makespan, got.ticks) == (m.distance, m.makespan, sum(r.ticks for r in sim.robots))
        assert fitness(phenotype) == got.fitness  # again, from the compiled cache


def test_team_fitness_of_the_greedy_tree_matches_run_greedy(root, palette, greedy):
    scenario = read_scenario(root / "scenarios" / "paper_tasks.xml", tasks=40)
    phenotype = btxml.node_xml(greedy.main_tree).replace("\n", "").replace(" ", "")
    got = TeamFitness(scenario, palette=palette).evaluate_phenotype(phenotype)
    m = run_greedy(scenario, greedy, palette=palette, options=QUIET).simulation.metrics
    assert (got.accomplished, got.distance, got.makespan) == (m.tasks_accomplished, m.distance, m.makespan)


def test_team_fitness_pickles_without_its_world(root):
    scenario = read_scenario(root / "scenarios" / "tiny.xml")
    fitness = TeamFitness(scenario)
    phenotype = sample(read_grammar(scenario.grammar), 1, random.Random(4), scenario.evolution.limits)[0]
    before = fitness(phenotype)
    copy = pickle.loads(pickle.dumps(fitness))
    assert copy._world is None and copy(phenotype) == before


# ---- team-ge: evolution ---------------------------------------------------------------------------------

def test_team_ge_improves_on_its_first_generation_and_repeats_per_seed(root, template):
    scenario = read_scenario(root / "scenarios" / "tiny.xml")
    tree, run = evolve_team(scenario, template, SMALL_GE)
    assert run.history[-1].best < run.history[0].best
    again, rerun = evolve_team(scenario, template, SMALL_GE, rng=random.Random(SMALL_GE.seed))
    assert again == tree and rerun.history == tuple(replace(h, seconds=s.seconds) for h, s in
                                                    zip(run.history, rerun.history))
    assert TeamFitness(scenario).evaluate_phenotype(run.best.phenotype).unfinished == 0


def test_team_ge_on_processes_is_the_serial_run(root, template):
    scenario = read_scenario(root / "scenarios" / "tiny.xml")
    config = replace(SMALL_GE, generations=3)
    serial = evolve_team(scenario, template, config)[1]
    with ProcessPoolExecutor(2) as pool:
        parallel = evolve_team(scenario, template, config, executor=pool)[1]
    assert [h.best_phenotype for h in parallel.history] == [h.best_phenotype for h in serial.history]
    assert parallel.best == serial.best


def test_run_team_ge_gives_every_robot_the_evolved_tree(root, template, palette):
    scenario = read_scenario(root / "scenarios" / "tiny.xml")
    result = run_team_ge(scenario, template, SMALL_GE, palette=palette)
    (tree,) = set(result.trees.values())
    assert result.method == "team-ge" and set(result.trees) == {r.id for r in scenario.robots}
    assert len(result.history) == SMALL_GE.generations + 1
    assert result.simulation.metrics.tasks_total == 4 and all(n == 1 for n in executions(result.simulation).values())
    for doc in result.documents().values():
        assert btxml.parse_tree(btxml.to_xml(doc, palette), palette=palette).main_tree == tree


def test_quick_budget_keeps_everything_but_the_budget(root):
    config = read_scenario(root / "scenarios" / "paper_tasks.xml").evolution
    quick = quick_budget(config)
    assert (quick.population, quick.generations) == (baselines.QUICK_BUDGET["population"],
                                                     baselines.QUICK_BUDGET["generations"])
    assert replace(quick, population=config.population, generations=config.generations) == config
