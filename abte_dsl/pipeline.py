"""The whole ABTE flow, one stage per line of :func:`run_abte`:

scenario -> command layer (every robot ticks the command tree: handshake, SSI auction, EvolveBehaviors runs
the GE for its tasks, robots in parallel processes) -> splice each evolved subtree into the robot's command
tree -> simulate all robots in the world -> metrics.

Each robot's GE has its own seed, derived from the run's seed and the robot id, so a run gives the same
trees and metrics serial or with any number of workers. The baselines (``greedy``, ``geese``) give the same
:class:`RunResult`, so every method writes the same outputs; their "allocation" is what each robot ended
up executing. ``random-search`` and ``generation-0`` are ABTE with another search in the GE's place
(:mod:`abte_dsl.ge.search`): the baselines of what evolution adds.
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path
from uuid import uuid4

from . import baselines
from .bt import xml as btxml
from .bt.nodes import Palette
from .bt.phenotype import compact
from .bt.splice import SLOT, splice
from .bt.tree import Node
from .bt.xml import Document
from .command.auction import Allocation, Assignment, Order
from .command.layer import HandshakeResult, Reauction, auction_scenario, task_specs
from .command.protocol import TaskSpec
from .errors import AbteError, check_choice
from .ge.evolution import GenerationStats, Run, evolve
from .ge.grammar import Grammar, read_grammar
from .ge.search import generation_zero, hand_written, random_search
from .methods import Method
from .plugins import Plugins
from .world.events import EXECUTED
from .world.fitness import Fitness
from .world.options import SimulationOptions
from .world.rescue import world_tasks
from .world.scenario import Scenario
from .world.simulate import SimulationResult, simulate

EXPERT_FILE = "expert.xml"  # the expert method's tree, beside the command tree
Search = Callable[..., Run]  # a robot's search, with evolve's signature: (grammar, fitness, config, *, rng) -> Run


@dataclass(frozen=True)
class Project:
    """The editable files a run uses besides the scenario: the palette, the command tree, the greedy
    baseline's tree, and the hand-written tree of the ``expert`` method (read when that method runs:
    it may use a plugin's leaves)."""

    palette: Palette
    command: Document
    greedy: Document | None = None
    expert: Path | None = None


@dataclass(frozen=True)
class RunOptions:
    """How to run: the method, the overrides of the scenario's seed and auction order, the processes
    evolving robots, and how the final trees are simulated (runtime, faults, Groot2: one record that
    goes to :func:`~abte_dsl.world.simulate.simulate` as it is)."""

    method: Method | str = Method.ABTE  # a built-in method, or a plugin's by its name
    seed: int | None = None  # overrides the scenario's evolution seed
    workers: int = 1
    order: Order | None = None  # overrides the scenario's auction order
    simulation: SimulationOptions = SimulationOptions(btlog=True)  # a run's folder holds the robots' .btlog
    bids: bool = False  # allocation.json keeps every bid, not only each round's summary
    scheduler: str | None = None  # evolve the robots on this Dask cluster (an address, or local:N), not locally

    def __post_init__(self) -> None:
        """A built-in method or an order given by its name is stored as its enum member; another name
        is a plugin's method, looked up when the run starts (:func:`method_runner`)."""
        if self.method in tuple(Method):
            object.__setattr__(self, "method", Method(self.method))
        if self.order is not None:
            object.__setattr__(self, "order", check_choice(self.order, Order, "auction order", str))
        if self.workers < 1:
            raise AbteError(f"{self.workers} workers", hint="evolve robots in 1 process or more")


@dataclass(frozen=True)
class Evolved:
    """One robot's GE result: the best execution subtree and the per-generation records."""

    robot: str
    phenotype: str
    fitness: float
    history: tuple[GenerationStats, ...]

    def subtree(self, palette: Palette) -> Node:
        """The phenotype as a tree, ready for :func:`~abte_dsl.bt.splice.splice`."""
        return btxml.parse_fragment(self.phenotype, palette)


@dataclass(frozen=True)
class RunResult:
    scenario: Scenario
    method: Method | str
    allocation: Allocation
    evolved: dict[str, Evolved]  # robot id (or "team" for team-ge) -> its GE result
    trees: dict[str, Document]  # robot id -> its final BT.CPP file
    simulation: SimulationResult
    timings: dict[str, float] = field(default_factory=dict)
    handshake: HandshakeResult | None = None
    options: RunOptions | None = None  # how it was run (set by :func:`run`)
    counts: dict = field(default_factory=dict)  # geese: exchanges, genetic steps, … (metrics.json's "geese")
    files: dict[str, str] = field(default_factory=dict)  # more files of the run folder (path -> text)

    @classmethod
    def claimed(cls, scenario: Scenario, method: str, trees: dict[str, Document], simulation: SimulationResult,
                timings: dict[str, float] | None = None, **more) -> RunResult:
        """The result of a method without an auction (the baselines, a plugin's method): its allocation
        is what each robot executed, read from the simulation's trace."""
        return cls(scenario, method, executed(scenario, simulation), {}, trees, simulation, dict(timings or {}), **more)


def run(scenario: Scenario, project: Project, options: RunOptions = RunOptions(),
        progress: Callable[[str, str], None] | None = None) -> RunResult:
    """One run of ``options.method`` (a built-in, or a method of the scenario's plugins);
    ``progress(stage, detail)`` hears each step. The project's palette gains the plugins' leaves."""
    scenario = with_seed(scenario, options.seed)
    runner = method_runner(options.method, scenario.plugins)
    project = replace(project, palette=project.palette | scenario.plugins.models())
    return replace(runner(scenario, project, options, progress), options=options)


def method_runner(name: str, plugins: Plugins) -> Callable:
    """The function that runs the method ``name``: one of :class:`Method`, or a plugin's."""
    runners = {Method.ABTE: run_abte, Method.GREEDY: run_greedy, Method.GEESE: run_geese, Method.TEAM_GE: run_team_ge,
               Method.RANDOM_SEARCH: partial(run_abte, search=random_search),
               Method.GENERATION_0: partial(run_abte, search=generation_zero), Method.EXPERT: run_expert}
    for method in plugins.methods.values():
        if method.name in runners:
            raise AbteError(f"plugin {plugins.owner('method', method.name)} defines the method '{method.name}', "
                            "a built-in one", hint="give the plugin's method another name")
        runners[method.name] = method.run
    return runners[check_choice(name, tuple(runners), "method")]


def run_abte(scenario: Scenario, project: Project, options: RunOptions, progress=None, search: Search = evolve
             ) -> RunResult:
    """Auction, evolve (with ``search``: the GE, or a baseline of the search), splice, simulate."""
    clock, palette, command = Stopwatch(), project.palette, project.command
    grammar = read_grammar(scenario.grammar)
    with clock("auction + evolution"), \
            evolvers(scenario, grammar, options.workers, progress, search, options.scheduler) as evolver:
        handshake = auction_scenario(scenario, command, palette, options.order, evolver, bids=options.bids)
    evolved = handshake.evolved
    final = lambda rid: splice(command, evolved[rid].subtree(palette), palette)
    with clock("splice"):
        trees = {rid: final(rid) for rid in evolved}
    reauction = Reauction(scenario, command, palette, lambda rid, tasks: evolve_subtree(
        scenario, grammar, palette, rid, tasks, evolved, search), options.order)
    with clock("simulation"):
        notify(progress, "simulation", f"{len(trees)} robots")
        result = simulate(scenario, {rid: execution(doc) for rid, doc in trees.items()}, handshake.allocation.plan(),
                          palette=palette, options=options.simulation, reassign=reauction,
                          discover=reauction.discover)
    trees |= {rid: final(rid) for _, again in reauction.results for rid, won in again.received.items() if won}
    allocation = handshake.allocation
    for _, again in reauction.results:
        allocation = allocation.extended(again.allocation)
    return RunResult(scenario, options.method, allocation, evolved, trees, result, clock.laps, handshake)


def run_expert(scenario: Scenario, project: Project, options: RunOptions, progress=None) -> RunResult:
    """ABTE with the project's hand-written tree (``trees/expert.xml``) as every robot's subtree."""
    if project.expert is None:
        raise AbteError("the expert method needs its tree", hint=f"keep trees/{EXPERT_FILE} beside trees/command.xml")
    tree = btxml.read_tree(project.expert, project.palette).main_tree
    return run_abte(scenario, project, options, progress, partial(hand_written, phenotype=compact(tree)))


def execution(final: Document) -> Document:
    """The tree of a final document that runs in the world, under its own ID (as Groot2 shows it)."""
    return btxml.document(final.tree(SLOT), SLOT)


def evolve_subtree(scenario: Scenario, grammar: Grammar, palette: Palette, robot: str, tasks: tuple[str, ...],
                   evolved: dict[str, Evolved], search: Search = evolve):
    """A new execution tree for ``robot`` on ``tasks`` after a re-auction (kept in ``evolved``).

    Its fitness runs the robot from the scenario's start, not from where it stands: the tree's shape is
    what is evolved, and the world run afterwards takes it from where the robot really is."""
    evolved[robot] = evolve_robot(scenario, grammar, robot, tasks, search)
    return evolved[robot].subtree(palette)


def run_greedy(scenario: Scenario, project: Project, options: RunOptions, progress=None) -> RunResult:
    """Every robot runs ``trees/greedy.xml``, claiming the nearest idle task."""
    clock = Stopwatch()
    if project.greedy is None:
        raise AbteError("the greedy method needs its tree", hint="keep trees/greedy.xml beside trees/command.xml")
    with clock("simulation"):
        notify(progress, "simulation", f"{len(scenario.robots)} robots")
        result = baselines.run_greedy(scenario, project.greedy, palette=project.palette, options=options.simulation)
    return RunResult.claimed(scenario, Method.GREEDY, {r.id: project.greedy for r in scenario.robots},
                             result.simulation, clock.laps)


def run_geese(scenario: Scenario, project: Project, options: RunOptions, progress=None) -> RunResult:
    """GEESE: every robot evolves its own tree online while the team runs, claiming the nearest idle task."""
    from .geese import run_geese as geese

    clock, palette = Stopwatch(), project.palette
    grammar = read_grammar(scenario.grammar)
    with clock("evolution + simulation"):
        notify(progress, "simulation", f"{len(scenario.robots)} robots")
        result = geese(scenario, grammar, palette=palette, options=options.simulation)
    trees = {rid: btxml.document(tree, "GeeseBehaviors") for rid, tree in result.trees.items()}
    return RunResult.claimed(scenario, Method.GEESE, trees, result.simulation, clock.laps, counts=result.counts,
                             files=result.files)


def run_team_ge(scenario: Scenario, project: Project, options: RunOptions, progress=None) -> RunResult:
    """One tree for the whole team, evolved on the team's simulated result, with nearest-task claiming."""
    clock, palette = Stopwatch(), project.palette
    grammar = read_grammar(scenario.grammar)
    rng = random.Random(f"{scenario.evolution.seed}:team")
    with clock("evolution + simulation"):
        result = baselines.run_team_ge(scenario, grammar, scenario.evolution, rng=rng, palette=palette,
                                       options=options.simulation)
    notify(progress, "evolved", "team")
    tree = next(iter(result.trees.values()))
    doc = tree if isinstance(tree, Document) else btxml.document(tree, "TeamBehaviors")
    last = result.history[-1] if result.history else None  # elitism: the last generation holds the best
    evolved = {"team": Evolved("team", last.best_phenotype, last.best, result.history)} if last else {}
    trees = {r.id: doc for r in scenario.robots}
    return RunResult(scenario, Method.TEAM_GE, executed(scenario, result.simulation), evolved, trees, result.simulation,
                     clock.laps)


def executed(scenario: Scenario, result: SimulationResult) -> Allocation:
    """What each robot executed, in order, read from the trace's events: the baselines' allocation."""
    specs = {t.id: t for t in task_specs(scenario, world_tasks(scenario))}
    done: dict[str, list[TaskSpec]] = {r.id: [] for r in scenario.robots}
    for event in result.events():
        if event.kind in EXECUTED:
            done[event.robot].append(specs[event.task])
    taken = {t.id for tasks in done.values() for t in tasks}
    return Allocation("claimed", tuple(Assignment(r.id, r.type.name, tuple(done[r.id])) for r in scenario.robots),
                      tuple(t for t in specs.values() if t.id not in taken))


def read_project(palettes: tuple[str, ...], command: str, greedy: str | None = None) -> Project:
    """The project's files by path (how a worker process, local or remote, gets them)."""
    from .bt.nodes import BUILTINS
    from .bt.palettes import read_palette

    palette = BUILTINS
    for path in palettes:
        palette = palette | read_palette(path)
    expert = Path(command).parent / EXPERT_FILE
    return Project(palette, btxml.read_tree(command, palette), btxml.read_tree(greedy, palette) if greedy else None,
                   expert if expert.is_file() else None)


def with_seed(scenario: Scenario, seed: int | None) -> Scenario:
    return scenario if seed is None else replace(scenario, evolution=replace(scenario.evolution, seed=seed))


# ---------------------------------------------------------------------------------------------- evolution

def evolve_robot(scenario: Scenario, grammar: Grammar, robot: str, tasks: tuple[str, ...],
                 search: Search = evolve) -> Evolved:
    """The GE for one robot on its appointed tasks (run in a worker process when there are several);
    ``search`` is another search with the GE's signature (:mod:`abte_dsl.ge.search`)."""
    rng = random.Random(f"{scenario.evolution.seed}:{robot}")
    best = search(grammar, Fitness(scenario, robot, tasks), scenario.evolution, rng=rng)
    return Evolved(robot, best.best.phenotype, best.best.fitness, best.history)


@contextmanager
def evolvers(scenario: Scenario, grammar: Grammar, workers: int, progress: Callable[[str, str], None] | None = None,
             search: Search = evolve, scheduler: str | None = None
             ) -> Iterator[Callable[[str, tuple[TaskSpec, ...]], Future]]:
    """``evolver(robot, tasks) -> Future[Evolved]`` for EvolveBehaviors: inline for one worker, else
    processes, or tasks on the Dask cluster of ``scheduler`` (an address, or ``local:N``). Each robot's GE
    seeds itself from the run's seed and its id, so where it runs changes nothing in its result."""
    def report(future: Future) -> None:
        if not future.cancelled() and future.exception() is None:
            notify(progress, "evolved", future.result().robot)

    if scheduler:
        from .executors import dask_client

        with dask_client(scheduler) as client:
            [shared] = client.scatter([(scenario, grammar)], broadcast=True)  # once per worker, not per robot

            def remote(robot: str, tasks: tuple[TaskSpec, ...]) -> Future:
                future = client.submit(_evolve_shared, shared, robot, tuple(t.id for t in tasks), search,
                                       key=f"evolve-{robot}-{uuid4().hex[:12]}")
                future.add_done_callback(report)
                return future
            yield remote
        return

    if workers <= 1:
        def inline(robot: str, tasks: tuple[TaskSpec, ...]) -> Future:
            future: Future = Future()
            future.set_result(evolve_robot(scenario, grammar, robot, tuple(t.id for t in tasks), search))
            report(future)
            return future
        yield inline
        return
    with ProcessPoolExecutor(workers) as pool:
        def submit(robot: str, tasks: tuple[TaskSpec, ...]) -> Future:
            future = pool.submit(evolve_robot, scenario, grammar, robot, tuple(t.id for t in tasks), search)
            future.add_done_callback(report)
            return future
        yield submit


def _evolve_shared(shared: tuple[Scenario, Grammar], robot: str, tasks: tuple[str, ...], search: Search) -> Evolved:
    """:func:`evolve_robot` on a Dask worker, the scenario and grammar scattered to it once."""
    return evolve_robot(*shared, robot, tasks, search)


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
