"""Evaluations per second of the Eq. 14 fitness: the fixed execution tree on a 5-task allocation.

Run from the project root: ``python bench/fitness.py``. Three paths are timed in the same run:

* naive:  parse the phenotype with lxml, build a fresh world and leaves, compile, run, score;
* cold:   ``Fitness.__call__`` on a phenotype it has not seen (fast parser, world reset in place);
* warm:   ``Fitness.__call__`` on a phenotype seen before (compiled once, reset and run again).

The GE caches fitness by phenotype, so the evaluations it asks for are cold ones; warm is what the
simulation itself costs per evaluation once a tree is compiled. Target: warm >= 20,000 evaluations/s.
"""

from __future__ import annotations

import argparse
import time

from abte_dsl import runtime
from abte_dsl.btxml import node_xml, parse_fragment, read_tree
from abte_dsl.fitness import Fitness
from abte_dsl.nodes import read_palette
from abte_dsl.scenario import read_scenario
from abte_dsl.simulate import stop_reason
from abte_dsl.world import World, leaves

TARGET = 20_000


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


def rate(fn, seconds: float) -> float:
    """Calls per second of ``fn(i)``, best of three rounds of about ``seconds / 3`` each."""
    best = 0.0
    for _ in range(3):
        n, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds / 3:
            for _ in range(100):
                fn(n)
                n += 1
        best = max(best, n / (time.perf_counter() - start))
    return best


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

    def cold(i: int) -> float:
        fitness._compiled.clear()
        return fitness(phenotype)

    results = {
        "naive": rate(lambda i: naive(scenario, robot, tasks, terrain, palette, phenotype, fitness), args.seconds),
        "cold": rate(cold, args.seconds),
        "warm": rate(lambda i: fitness(phenotype), args.seconds),
    }
    print(f"Eq. 14 fitness, fixed tree, {args.robot} on {len(tasks)} tasks (fitness {warm_value:.3f})")
    for name, per_s in results.items():
        print(f"  {name:5}  {per_s:9,.0f} evaluations/s  {1e6 / per_s:7.1f} us each  "
              f"x{per_s / results['naive']:.1f} vs naive")
    verdict = "meets" if results["warm"] >= TARGET else "misses"
    print(f"  warm {verdict} the target of {TARGET:,}/s; a new phenotype (cold) costs {1e6 / results['cold']:.0f} us")


if __name__ == "__main__":
    main()
