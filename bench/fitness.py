"""Evaluations per second of the Eq. 14 fitness: the fixed execution tree on a 5-task allocation.

Run from the project root: ``python bench/fitness.py``. Three paths are timed in the same run:

* naive:  parse the phenotype with lxml, build a fresh world and leaves, ``runtime.load``, tick by tick
          with :func:`~abte_dsl.world.loop.stop_reason`, score (the map's terrain is shared);
* cold:   ``Fitness.__call__`` on a phenotype it has not seen (compact parser, a ``runtime.Loader``, the
          world reset in place);
* warm:   ``Fitness.__call__`` on a phenotype seen before (compiled once, reset and run again).

The GE caches fitness by phenotype, so the evaluations it asks for are cold ones; warm is what the
simulation itself costs per evaluation once a tree is compiled. Targets: warm >= 20,000 evaluations/s
(50 us each) and cold under 100 us. Each figure is the best of several short rounds, so a busy machine
slows it less than one long round would.

Then a whole Table-1 GE run (the scenario's ``EvolutionConfig``, its grammar) for one robot on the
allocation the scenario's auction gives it, once with :class:`~abte_dsl.world.fitness.Fitness` and once with the
naive path as the fitness: the same run (same evaluations, same best), two wall times.
"""

from __future__ import annotations

import argparse
import time

from abte_dsl import runtime
from abte_dsl.bt.nodes import read_palette
from abte_dsl.bt.xml import node_xml, parse_fragment, read_tree
from abte_dsl.command.auction import auction
from abte_dsl.command.layer import task_specs, team_states
from abte_dsl.ge.evolution import evolve
from abte_dsl.ge.grammar import read_grammar
from abte_dsl.world.fitness import Fitness
from abte_dsl.world.rescue import World, leaves
from abte_dsl.world.scenario import read_scenario
from abte_dsl.world.loop import stop_reason

TARGET = 20_000
COLD_TARGET_US = 100


def naive(scenario, robot, tasks, terrain, palette, phenotype: str, fitness: Fitness) -> float:
    """The straightforward path: everything rebuilt for every evaluation (the map's terrain aside)."""
    node = parse_fragment(phenotype, palette)
    world = World(scenario.world, (robot,), tasks, {robot.id: [t.id for t in tasks]}, terrain=terrain,
                  type_names=[t.name for t in scenario.task_types])
    tree = runtime.load(node, leaves(world, robot.id), palette)
    agent, ticks, failures = world.agents[0], 0, 0
    while stop_reason(agent, ticks, failures, scenario.simulation) is None:
        ticks += 1
        failures += tree.tick_once() is runtime.Status.FAILURE
    config = fitness.config
    unfinished = sum(1 for s in world.state if s < 2)
    return (config.alpha * agent.distance ** 2 + config.beta * agent.clock
            + config.gamma * (node.width() ** 2 + node.depth() ** 2) + config.unfinished_penalty * unfinished)


def rate(fn, seconds: float, rounds: int = 7) -> float:
    """Calls per second of ``fn()``, best of ``rounds`` rounds of about ``seconds / rounds`` each."""
    best = 0.0
    for _ in range(rounds):
        n, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds / rounds:
            for _ in range(50):
                fn()
            n += 50
        best = max(best, n / (time.perf_counter() - start))
    return best


def ge_run(grammar, fitness, config, repeats: int = 3):
    """The GE run and its best wall time over ``repeats`` runs (each starts from a fresh fitness)."""
    best, run = float("inf"), None
    for _ in range(repeats):
        f = fitness()
        start = time.perf_counter()
        run = evolve(grammar, f, config)
        best = min(best, time.perf_counter() - start)
    return run, best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default="scenarios/paper_tasks.xml")
    parser.add_argument("--tree", default="trees/examples/fixed_execution.xml")
    parser.add_argument("--palette", default="trees/nodes.xml")
    parser.add_argument("--robot", default="R1-1")
    parser.add_argument("--tasks", default="T1,T2,T3,T4,T5")
    parser.add_argument("--seconds", type=float, default=3.0, help="per path")
    args = parser.parse_args()

    palette = read_palette(args.palette)
    scenario = read_scenario(args.scenario)
    phenotype = node_xml(read_tree(args.tree, palette).main_tree).replace("\n", "").replace("  ", "")
    fitness = Fitness(scenario, args.robot, args.tasks.split(","), palette=palette)
    warm_value = fitness(phenotype)
    robot, tasks = fitness.robot, fitness.tasks
    terrain = fitness._world.terrain
    assert naive(scenario, robot, tasks, terrain, palette, phenotype, fitness) == warm_value

    def cold() -> float:
        fitness._compiled.clear()
        return fitness(phenotype)

    results = {
        "naive": rate(lambda: naive(scenario, robot, tasks, terrain, palette, phenotype, fitness), args.seconds),
        "cold": rate(cold, args.seconds),
        "warm": rate(lambda: fitness(phenotype), args.seconds),
    }
    print(f"Eq. 14 fitness, fixed tree, {args.robot} on {len(tasks)} tasks (fitness {warm_value:.3f})")
    for name, per_s in results.items():
        print(f"  {name:5}  {per_s:9,.0f} evaluations/s  {1e6 / per_s:7.1f} us each  "
              f"x{per_s / results['naive']:.1f} vs naive")
    cold_us = 1e6 / results["cold"]
    print(f"  warm {'meets' if results['warm'] >= TARGET else 'misses'} the target of {TARGET:,}/s; "
          f"cold {'meets' if cold_us < COLD_TARGET_US else 'misses'} the target of {COLD_TARGET_US} us")

    allocated = [t.id for t in auction(team_states(scenario), task_specs(scenario), scenario.auction.order)
                 .tasks_of(args.robot)]
    grammar, config = read_grammar(scenario.grammar), scenario.evolution
    fast, fast_s = ge_run(grammar, lambda: Fitness(scenario, args.robot, allocated, palette=palette), config)
    robot_tasks = tuple(scenario.task(t) for t in allocated)
    reference = Fitness(scenario, args.robot, allocated, palette=palette)
    slow, slow_s = ge_run(grammar, lambda: lambda p: naive(scenario, robot, robot_tasks, terrain, palette, p,
                                                           reference), config)
    assert (fast.best, fast.evaluations) == (slow.best, slow.evaluations)
    print(f"Table-1 GE run ({config.population} x {config.generations}), {args.robot} on its {len(allocated)} "
          f"allocated tasks: {fast.evaluations} evaluations, best {fast.best.fitness:.3f}")
    print(f"  naive fitness  {slow_s:6.3f} s")
    print(f"  Fitness        {fast_s:6.3f} s  x{slow_s / fast_s:.1f} vs naive")


if __name__ == "__main__":
    main()
