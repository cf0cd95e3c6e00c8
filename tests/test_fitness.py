"""Eq. 14 fitness: hand-checked on the tiny world, equal to a one-robot simulation, penalising unfinished
tasks, the reference formula, the fast phenotype parser, and pickling for worker processes."""

from __future__ import annotations

import math
import pickle

import pytest

from abte_dsl.bt.xml import node_xml, parse_fragment, read_tree
from abte_dsl.errors import AbteError
from abte_dsl.bt.phenotype import PhenotypeParser, node_shape, parse_phenotype
from abte_dsl.world.fitness import Fitness
from abte_dsl.world.scenario import FitnessConfig, read_scenario
from abte_dsl.world.simulate import simulate

TASKS = ["T1", "T2", "T3", "T4"]


@pytest.fixture(scope="module")
def tiny(root):
    return read_scenario(root / "scenarios" / "tiny.xml")


@pytest.fixture(scope="module")
def fixed(root, palette):
    return read_tree(root / "trees" / "examples" / "fixed_execution.xml", palette).main_tree


def test_eq14_by_hand(tiny, fixed):
    """R1-1 on T1..T4 of tiny.xml: D = 5 + 17 (detour) + 8 + 13 + 14 = 57, T = 5.7 + 1 + 2 + 2 + 2 = 12.7,
    the fixed tree is 10 wide and 4 deep: 0.02 * 57**2 + 0.05 * 12.7 + (100 + 16) = 181.615."""
    result = Fitness(tiny, "R1-1", TASKS).evaluate(fixed)
    assert (result.distance, result.width, result.depth, result.unfinished) == (57, 10, 4, 0)
    assert result.time == pytest.approx(12.7)
    assert result.fitness == pytest.approx(181.615)


def test_fitness_equals_a_one_robot_simulation(tiny, fixed, palette):
    sim = simulate(tiny, {"R1-1": fixed}, {"R1-1": TASKS}, palette=palette).robots[0]
    result = Fitness(tiny, "R1-1", TASKS).evaluate(fixed)
    assert (result.distance, result.time, result.ticks) == (sim.distance, sim.clock, sim.ticks)


def test_unfinished_tasks_are_penalised(tiny, palette):
    no_detour = parse_fragment("<Sequence><GetTasks/><MoveToTask/><ExecuteExcavation/></Sequence>", palette)
    result = Fitness(tiny, "R1-1", TASKS).evaluate(no_detour)
    # Stuck behind the obstacle at T1 until 50 root failures: everything unfinished, but T1 is in hand
    # (a third of a task's credit for having selected it).
    assert (result.unfinished, result.ticks) == (4, 50)
    assert result.fitness == pytest.approx(0.02 * 5 ** 2 + 0.05 * 0.5 + (3 ** 2 + 2 ** 2) + (4 - 1 / 3) * 10000)


def test_progress_on_the_task_in_hand_is_credited(tiny, palette):
    def unfinished_penalty(xml: str) -> float:
        result = Fitness(tiny, "R1-1", TASKS).evaluate(parse_fragment(xml, palette))
        return round((result.fitness - 0.02 * result.distance ** 2 - 0.05 * result.time
                      - (result.width ** 2 + result.depth ** 2)) / 10000, 6)
    assert unfinished_penalty("<Sequence><MoveToTask/></Sequence>") == 4
    assert unfinished_penalty("<Sequence><GetTasks/></Sequence>") == round(4 - 1 / 3, 6)
    detour = "<Sequence><GetTasks/><Fallback><MoveToTask/><AvoidObstacle/></Fallback></Sequence>"
    assert unfinished_penalty(detour) == round(4 - 2 / 3, 6)


def test_the_reference_formula(tiny, fixed):
    result = Fitness(tiny, "R1-1", TASKS, config=FitnessConfig(formula="reference")).evaluate(fixed)
    assert result.fitness == pytest.approx(57 / 50 + 12.7 / 50 + math.sqrt(4 ** 2 + 22 ** 2))
    with pytest.raises(ValueError):
        Fitness(tiny, "R1-1", TASKS, config=FitnessConfig(formula="eq15"))


def test_a_phenotype_string_scores_like_its_tree_and_repeats_exactly(tiny, fixed):
    fitness = Fitness(tiny, "R1-1", TASKS)
    phenotype = node_xml(fixed).replace("\n", "").replace(" ", "")
    assert fitness(phenotype) == fitness(phenotype) == fitness.evaluate(fixed).fitness


def test_pickles_for_worker_processes(tiny, fixed):
    fitness = Fitness(tiny, "R1-1", TASKS)
    phenotype = node_xml(fixed)
    before = fitness(phenotype)
    clone = pickle.loads(pickle.dumps(fitness))
    assert clone(phenotype) == before


@pytest.mark.parametrize("text", [
    "<Sequence><CheckState/><GetTasks/></Sequence>",
    "<Fallback>\n  <Sequence><IsSearch/><ExecuteSearch/></Sequence>\n  <AvoidObstacle />\n</Fallback>",
    "<Inverter><IsBlocked/></Inverter>",
    '<Sequence name="x"><CheckState/></Sequence>',  # attributes: the full parser
    "<Parallel success_count=\"1\"><CheckState/><GetTasks/></Parallel>",
])
def test_fast_parser_agrees_with_the_full_one(palette, text):
    node = parse_phenotype(text, palette)
    assert node == parse_fragment(text, palette)
    assert node_shape(node) == (node.width(), node.depth(), node.size())
    assert PhenotypeParser(palette).parse(text) == (node, node_shape(node))


@pytest.mark.parametrize("text, message", [
    ("<Sequence><MoveTo/></Sequence>", "unknown node <MoveTo>"),
    ("<Sequence/>", "needs at least 1"),
    ("<CheckState><GetTasks/></CheckState>", "cannot have children"),
    ("<Sequence><CheckState/>", "malformed XML"),
])
def test_fast_parser_reports_errors_like_the_full_one(palette, text, message):
    with pytest.raises(AbteError, match=message):
        parse_phenotype(text, palette)
