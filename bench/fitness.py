"""Evaluations per second of the Eq. 14 fitness on the trees a real GE run evaluates, and the GE runs it feeds.

Run from the project root: ``python bench/fitness.py [--scenario S] [--robots R1-2,R2-3] [--rounds 3] [--no-runs]``.

First a Table-1 GE run (the scenario's grammar and ``<evolution>``, the robot's own seed, as ``abte
run`` evolves it) is recorded for each robot: every phenotype the engine asks the fitness for, in order
(each is new to the run: the engine caches the rest). Then the recorded mix is replayed, cold (each tree
new to the fitness, as in the GE), through five paths, timed in the same run:

* naive:     lxml, a fresh world, ``runtime.load``, ticked until a stopping rule holds;
* compiled:  the compact parser, a ``runtime.Loader``, the world reset in place, every tick counted;
* + forward: the same, with ticks that change nothing fast-forwarded (:func:`abte_dsl.world.loop.alone`);
* fused, before: the tree fused (:mod:`abte_dsl.runtime.fused`) and fast-forwarded, with the rest as
             the fitness ran before: every tree kept for a phenotype seen again, a detour's search run
             over the whole map at its first query, the world copied whole (task lists included) after
             every tick to tell whether it changed;
* fused:     :class:`~abte_dsl.world.fitness.Fitness` as the GE calls it: fused, fast-forwarded, nothing
             kept, each detour's search run only as far as its queries need, ticks told apart by
             :meth:`~abte_dsl.world.rescue.Agent.mark`.

Every path must give every phenotype the same fitness before a rate is printed. Target: >= 20,000
evaluations/s for ``fused`` on the GE's own mix. Each figure is the best of several rounds (CPU time), so a
busy machine slows it less than one long round would.

Then each robot's whole Table-1 GE run, with ``Fitness``, with the fitness as it ran before, and with
the compiled path as its fitness: the same run (same evaluations, same best) each time, the times, and
the engine's own share (the run less the replay of its trees). Target: <= 0.3 s a robot.
"""

from __future__ import annotations

import argparse
import random
import time
from statistics import median

from abte_dsl import runtime
from abte_dsl.bt.xml import parse_fragment
from abte_dsl.cli.project import load_project
from abte_dsl.command.layer import auction_scenario
from abte_dsl.ge.evolution import evolve
from abte_dsl.ge.grammar import read_grammar
from abte_dsl.world.fitness import Fitness, score
from abte_dsl.world.loop import repeated, stop_reason
from abte_dsl.world.rescue import Agent, TaskState, Terrain, World, leaves

TARGET = 20_000
ROBOT_TARGET_S = 0.3


class Recording(Fitness):
    """The fitness, keeping every phenotype it is asked for."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.asked: list[str] = []

    def __call__(self, phenotype: str) -> float:
        self.asked.append(phenotype)
        return super().__call__(phenotype)


class Compiled(Fitness):
    """The fitness with every tree compiled node by node (no fusing); ``forward=False`` also hides that
    the tree is memoryless, so the loop ticks every tick."""

    def __init__(self, *args, forward: bool = True, **kwargs):
        super().__init__(*args, **kwargs)
        self.forward = forward

    def _compile(self, phenotype: str):
        self._ready()
        node, dims = self._parse.parse(phenotype)
        tree = self._loader.load(node)
        return (tree if self.forward else Unforwarded(tree)), dims


class Unforwarded:
    """A tree that does not say it is memoryless."""

    def __init__(self, tree: runtime.Tree):
        self.tick_once = tree.tick_once


class Before(Fitness):
    """The fitness as it was before its world and loop were made cheaper (see the module docstring);
    the same values."""

    def __call__(self, phenotype: str) -> float:
        tree, dims = self._tree(phenotype)  # kept
        self._world.reset()
        snapshot_alone(self._world.agents[0], tree, self.simulation)
        return score(self.config, self._world, dims)

    def _build(self) -> None:
        super()._build()
        self._world.terrain = WholeMap(self.scenario.world)


class WholeMap(Terrain):
    """Each target's search run over the whole map at its first query."""

    def _start(self, tx: int, ty: int):
        dist, queue = super()._start(tx, ty)
        cols, free = self.columns, self.free
        while queue:
            i = queue.popleft()
            d = dist[i] + 1
            x = i % cols
            for j in (i - cols, i + cols, i - 1 if x > 0 else -1, i + 1 if x < cols - 1 else -1):
                if 0 <= j < len(free) and free[j] and dist[j] < 0:
                    dist[j] = d
                    queue.append(j)
        return dist, queue


def snapshot_alone(agent: Agent, tree, config) -> tuple[int, int]:
    """The one-robot loop for a memoryless tree, comparing whole snapshots (task lists copied) after
    every tick."""
    stop_level, max_failures, max_ticks = config.stop_energy * agent.e0, config.max_root_failures, config.max_ticks
    failures, before = 0, agent.snapshot()
    for tick in range(max_ticks):
        if agent.work_done() or agent.energy <= stop_level:
            return tick, failures
        failed = tree.tick_once() is runtime.Status.FAILURE
        failures += failed
        if failures >= max_failures:
            return tick + 1, failures
        after = agent.snapshot()
        if after == before:
            return repeated(tick + 1, failed, failures, config)
        before = after
    return max_ticks, failures


def naive(fitness: Fitness, phenotype: str) -> float:
    """The straightforward path: everything rebuilt for every evaluation (the map's terrain aside)."""
    scenario, robot, tasks = fitness.scenario, fitness.robot, fitness.tasks
    node = parse_fragment(phenotype, fitness.palette)
    world = World(scenario.world, (robot,), tasks, {robot.id: [t.id for t in tasks]},
                  terrain=fitness._world.terrain, type_names=[t.name for t in scenario.task_types])
    tree = runtime.load(node, leaves(world, robot.id), fitness.palette)
    agent, ticks, failures = world.agents[0], 0, 0
    while stop_reason(agent, ticks, failures, fitness.simulation) is None:
        ticks += 1
        failures += tree.tick_once() is runtime.Status.FAILURE
    finished = sum(1 for s in world.state if s >= TaskState.ACCOMPLISHED)
    credit = 0.0
    if agent.current >= 0 and agent.pending(agent.current):
        here = (agent.x, agent.y) == (world.task_x[agent.current], world.task_y[agent.current])
        credit = 2 / 3 if here else 1 / 3
    config = fitness.config
    return (config.alpha * agent.distance ** 2 + config.beta * agent.clock
            + config.gamma * (node.width() ** 2 + node.depth() ** 2)
            + config.unfinished_penalty * (len(world.state) - finished - credit))


def replay(make, phenotypes: list[str], rounds: int) -> tuple[float, list[float]]:
    """Best CPU seconds over ``rounds`` replays of the mix, each through a fresh ``make()`` fitness, and
    the values it gave."""
    best, values = float("inf"), []
    for _ in range(rounds):
        evaluate = make()
        start = time.process_time()
        values = [evaluate(p) for p in phenotypes]
        best = min(best, time.process_time() - start)
    return best, values


def setup(path: str):
    scenario, project = load_project(path, None, ())
    plan = auction_scenario(scenario, project.command, project.palette).allocation.plan()
    return scenario, project.palette, read_grammar(scenario.grammar), plan


def ge_run(grammar, scenario, make, robot: str):
    """One robot's Table-1 run as ``abte run`` runs it, and its CPU time."""
    fitness = make()
    start = time.process_time()
    run = evolve(grammar, fitness, scenario.evolution, rng=random.Random(f"{scenario.evolution.seed}:{robot}"))
    return run, time.process_time() - start


def mix(args, scenario, palette, grammar, plan) -> None:
    print(f"Eq. 14 fitness on the GE's own trees ({args.scenario}, CPU time, best of {args.rounds})")
    for robot in args.robots.split(","):
        tasks = plan[robot]
        recording = Recording(scenario, robot, tasks, palette=palette)
        evolve(grammar, recording, scenario.evolution, rng=random.Random(f"{scenario.evolution.seed}:{robot}"))
        asked = recording.asked
        paths = {
            "naive": lambda: (lambda p, f=Fitness(scenario, robot, tasks, palette=palette): naive(f, p)),
            "compiled": lambda: Compiled(scenario, robot, tasks, palette=palette, forward=False),
            "+ forward": lambda: Compiled(scenario, robot, tasks, palette=palette),
            "fused, before": lambda: Before(scenario, robot, tasks, palette=palette),
            "fused": lambda: Fitness(scenario, robot, tasks, palette=palette),
        }
        timed = {name: replay(make, asked, 1 if name == "naive" else args.rounds) for name, make in paths.items()}
        reference = timed["naive"][1]
        for name, (_, values) in timed.items():
            assert values == reference, f"{name} gives other fitness values than naive"
        print(f"  {robot} on {len(tasks)} tasks: {len(asked)} trees, {sum(v < 10000 for v in reference)} do every task")
        base = timed["naive"][0]
        for name, (seconds, _) in timed.items():
            rate = len(asked) / seconds
            print(f"    {name:13}  {rate:9,.0f} evaluations/s  {1e6 / rate:7.1f} us each"
                  f"  x{base / seconds:5.1f} vs naive")
        fused = len(asked) / timed["fused"][0]
        print(f"    fused x{timed['fused, before'][0] / timed['fused'][0]:.2f} vs fused, before; "
              f"{'meets' if fused >= TARGET else 'misses'} the target of {TARGET:,}/s")


def runs(args, scenario, palette, grammar, plan) -> None:
    print(f"Table-1 GE runs, every robot of {args.scenario} (CPU time, best of {args.rounds})")
    times = []
    for robot, tasks in plan.items():
        if not tasks:
            continue
        fitness = {name: (lambda kind=kind: kind(scenario, robot, tasks, palette=palette))
                   for name, kind in (("fused", Fitness), ("before", Before), ("compiled", Compiled))}
        timed = {name: best_run(grammar, scenario, make, robot, args.rounds) for name, make in fitness.items()}
        run, seconds = timed["fused"]
        for name, (other, _) in timed.items():
            assert (other.best, other.evaluations) == (run.best, run.evaluations), (robot, name)
        recording = Recording(scenario, robot, tasks, palette=palette)
        ge_run(grammar, scenario, lambda: recording, robot)
        engine = seconds - replay(fitness["fused"], recording.asked, args.rounds)[0]
        times.append(seconds)
        print(f"  {robot}: {run.evaluations:5} evaluations  {seconds:6.3f} s (engine {engine:5.3f} s)"
              f"  fitness as before {timed['before'][1]:6.3f} s  x{timed['before'][1] / seconds:.2f}"
              f"  compiled-tree fitness {timed['compiled'][1]:6.3f} s  x{timed['compiled'][1] / seconds:.1f}")
    print(f"  median {median(times):.3f} s, slowest {max(times):.3f} s: "
          f"{'meets' if max(times) <= ROBOT_TARGET_S else 'misses'} the target of {ROBOT_TARGET_S} s a robot")


def best_run(grammar, scenario, make, robot: str, rounds: int):
    """The fastest of ``rounds`` identical runs, each with a fresh fitness."""
    return min((ge_run(grammar, scenario, make, robot) for _ in range(rounds)), key=lambda r: r[1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default="scenarios/disaster_rescue.xml")
    parser.add_argument("--robots", default="R1-2,R2-3", help="whose GE runs give the mix")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--no-runs", action="store_true", help="only the mix, not every robot's GE run")
    args = parser.parse_args()
    loaded = setup(args.scenario)
    mix(args, *loaded)
    if not args.no_runs:
        runs(args, *loaded)


if __name__ == "__main__":
    main()
