"""Delay, Sleep and Timeout in a robot's tree wait on that robot's simulated clock (seconds; the
attributes are BT.CPP's milliseconds), in the team simulation, traced or not, and in the GE's fitness: a
robot whose tree waits on a timer idles until the deadline, and nothing sleeps."""

from __future__ import annotations

import pytest

from abte_dsl.bt.tree import Node
from abte_dsl.bt.xml import read_tree
from abte_dsl.world.fitness import Fitness
from abte_dsl.world.options import SimulationOptions
from abte_dsl.world.scenario import read_scenario
from abte_dsl.world.simulate import simulate

TASKS = ["T1", "T2", "T3", "T4", "T5"]
BASE_CLOCK = 409 / 100 + 80  # the fixed tree on T1..T5 (tests/test_simulate.py works it out by hand)


@pytest.fixture(scope="module")
def paper(root):
    return read_scenario(root / "scenarios" / "paper_tasks.xml")


@pytest.fixture(scope="module")
def fixed(root, palette):
    return read_tree(root / "trees" / "examples" / "fixed_execution.xml", palette).main_tree


def run(paper, tree: Node, palette, trace: bool):
    return simulate(paper, {"R1-1": tree}, {"R1-1": TASKS}, palette=palette,
                    options=SimulationOptions(trace=trace)).robots[0]


@pytest.mark.parametrize("trace", [False, True])
def test_a_delay_is_waited_out_in_simulated_seconds(paper, fixed, palette, trace):
    """Each root tick starts the Delay (RUNNING: the robot idles 2.5 s), the next runs the tree once."""
    robot = run(paper, Node("Delay", {"delay_msec": "2500"}, (fixed,)), palette, trace)
    assert robot.clock == pytest.approx(BASE_CLOCK + 5 * 2.5)
    assert robot.ticks == 10 and robot.stop == "done"


@pytest.mark.parametrize("trace", [False, True])
def test_a_sleep_before_each_task_takes_simulated_time(paper, fixed, palette, trace):
    tree = Node("Sequence", (), (Node("Sleep", {"msec": "1000"}), fixed))
    robot = run(paper, tree, palette, trace)
    assert robot.clock == pytest.approx(BASE_CLOCK + 5 * 1.0)
    assert robot.ticks == 10 and robot.stop == "done"


@pytest.mark.parametrize("trace", [False, True])
def test_a_timeout_fires_on_the_simulated_clock(paper, fixed, palette, trace):
    """The Timeout (1 s) fires before the Delay (5 s) under it ends: every root tick fails after 1 s."""
    tree = Node("Timeout", {"msec": "1000"}, (Node("Delay", {"delay_msec": "5000"}, (fixed,)),))
    robot = run(paper, tree, palette, trace)
    failures = paper.simulation.max_root_failures
    assert robot.stop == "failures" and robot.root_failures == failures
    assert robot.clock == pytest.approx(failures * 1.0) and robot.distance == 0


def test_a_timeout_that_is_not_reached_lets_the_tree_finish(paper, fixed, palette):
    tree = Node("Timeout", {"msec": "6000"}, (Node("Delay", {"delay_msec": "5000"}, (fixed,)),))
    robot = run(paper, tree, palette, trace=False)
    assert robot.stop == "done" and robot.root_failures == 0
    assert robot.clock == pytest.approx(BASE_CLOCK + 5 * 5.0)


def test_the_fitness_runs_timed_nodes_on_the_simulated_clock(paper, fixed):
    fitness = Fitness(paper, "R1-1", TASKS)
    plain = fitness.evaluate(fixed)
    delayed = fitness.evaluate(Node("Delay", {"delay_msec": "2500"}, (fixed,)))
    assert delayed.time == pytest.approx(plain.time + 5 * 2.5) and delayed.ticks == 2 * plain.ticks
