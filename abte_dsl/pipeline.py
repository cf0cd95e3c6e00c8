"""The whole ABTE flow, one stage per line of :func:`run`:

scenario -> command layer (every robot ticks the command tree: handshake, SSI auction, EvolveBehaviors runs
the GE for its tasks, robots in parallel processes) -> splice each evolved subtree into the robot's command
tree -> simulate all robots in the world -> metrics.

Each robot's GE has its own seed, derived from the run's seed and the robot id, so a run gives the same
trees and metrics serial or with any number of workers.
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field, replace

from . import btxml
from .btxml import Document
from .command import HandshakeResult, auction_scenario
from .evolution import GenerationStats, evolve
from .fitness import Fitness
from .grammar import Grammar, read_grammar
from .nodes import Palette
from .protocol import TaskSpec
from .scenario import Scenario
from .simulate import SimulationResult, simulate
from .splice import SLOT, splice

METHODS = ("abte",)


@dataclass(frozen=True)
class RunOptions:
    method: str = "abte"
    seed: int | None = None  # overrides the scenario's evolution seed
    workers: int = 1
    order: str | None = None  # overrides the scenario's auction order
    runtime: str = "ours"  # or "btcpp": execute the final trees in the real BT.CPP


@dataclass(frozen=True)
class Evolved:
    """One robot's GE result: the best execution subtree and the per-generation records."""

    robot: str
    phenotype: str
    fitness: float
    history: tuple[GenerationStats, ...]


@dataclass(frozen=True)
class RunResult:
    scenario: Scenario
    handshake: HandshakeResult
    evolved: dict[str, Evolved]
    trees: dict[str, Document]  # robot id -> its final BT.CPP file (command tree with the evolved slot)
    simulation: SimulationResult
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def allocation(self):
        return self.handshake.allocation


def run(scenario: Scenario, command: Document, palette: Palette, options: RunOptions = RunOptions(),
        progress: Callable[[str, str], None] | None = None) -> RunResult:
    """Auction, evolve, splice, simulate; ``progress(stage, detail)`` hears each step."""
    clock = Stopwatch()
    grammar = read_grammar(scenario.grammar)
    scenario = with_seed(scenario, options.seed)
    with clock("auction + evolution"), evolvers(scenario, grammar, options.workers, progress) as evolver:
        handshake = auction_scenario(scenario, command, palette, options.order, evolver)
    evolved = handshake.evolved
    with clock("splice"):
        trees = {rid: splice(command, btxml.parse_fragment(e.phenotype, palette), palette) for rid, e in evolved.items()}
    with clock("simulation"):
        notify(progress, "simulation", f"{len(trees)} robots")
        result = simulate(scenario, {rid: doc.tree(SLOT) for rid, doc in trees.items()}, handshake.allocation.plan(),
                          palette=palette, **runtime_options(options))
    return RunResult(scenario, handshake, evolved, trees, result, clock.laps)


def runtime_options(options: RunOptions) -> dict:
    return {} if options.runtime == "ours" else {"runtime": options.runtime}


def with_seed(scenario: Scenario, seed: int | None) -> Scenario:
    return scenario if seed is None else replace(scenario, evolution=replace(scenario.evolution, seed=seed))


# ---------------------------------------------------------------------------------------------- evolution

def evolve_robot(scenario: Scenario, grammar: Grammar, robot: str, tasks: tuple[str, ...]) -> Evolved:
    """The GE for one robot on its appointed tasks (run in a worker process when there are several)."""
    rng = random.Random(f"{scenario.evolution.seed}:{robot}")
    best = evolve(grammar, Fitness(scenario, robot, tasks), scenario.evolution, rng=rng)
    return Evolved(robot, best.best.phenotype, best.best.fitness, best.history)


@contextmanager
def evolvers(scenario: Scenario, grammar: Grammar, workers: int,
             progress: Callable[[str, str], None] | None = None) -> Iterator[Callable[[str, tuple[TaskSpec, ...]], Future]]:
    """``evolver(robot, tasks) -> Future[Evolved]`` for EvolveBehaviors: inline for one worker, else processes."""
    def report(future: Future) -> None:
        if not future.cancelled() and future.exception() is None:
            notify(progress, "evolved", future.result().robot)

    if workers <= 1:
        def inline(robot: str, tasks: tuple[TaskSpec, ...]) -> Future:
            future: Future = Future()
            future.set_result(evolve_robot(scenario, grammar, robot, tuple(t.id for t in tasks)))
            report(future)
            return future
        yield inline
        return
    with ProcessPoolExecutor(workers) as pool:
        def submit(robot: str, tasks: tuple[TaskSpec, ...]) -> Future:
            future = pool.submit(evolve_robot, scenario, grammar, robot, tuple(t.id for t in tasks))
            future.add_done_callback(report)
            return future
        yield submit


def notify(progress: Callable[[str, str], None] | None, stage: str, detail: str) -> None:
    if progress is not None:
        progress(stage, detail)


class Stopwatch:
    """Wall time per stage, for the run's summary and ``bench/run.py``."""

    def __init__(self) -> None:
        self.laps: dict[str, float] = {}

    @contextmanager
    def __call__(self, stage: str):
        start = time.perf_counter()
        try:
            yield
        finally:
            self.laps[stage] = self.laps.get(stage, 0.0) + time.perf_counter() - start
