"""The methods ABTE is compared with (SPEC "Baselines"), all run in a world with nearest-task claiming.

``greedy`` is what the paper's comparison curve really was (the authors' code, not its text): every robot
runs one fixed tree (``trees/greedy.xml``) whose ``GetTasks`` claims the nearest idle task, with no
auction and no evolution. ``geese`` is the method the paper names, GEESE as its authors built it: one GE
population per robot, evolved online during the mission, genomes exchanged between robots that meet
(:mod:`abte_dsl.geese`). ``team-ge`` is what this package called geese before: one tree, evolved
centrally before the mission by ABTE's GE engine and grammar, shared by the whole team and scored by a
simulation of the whole team (it is not GEESE: no per-robot genomes, no exchange, nothing online).

What claiming means is :mod:`abte_dsl.world.rescue`'s ``World(claiming=True)``: ``GetTasks`` keeps the robot's
current task until it is executed or given up, otherwise claims the idle task nearest on the Manhattan
route (ties: listed first) that the robot is capable of and can afford, giving up on the way every
nearer one it cannot afford. A claimed task is no longer idle, so no other robot takes it; a robot that
gives a claimed task up (unreachable, or unaffordable when it gets there) releases it. Task priorities
and time limits play no part in the choice, which is exactly what the comparison is about.

Every baseline returns a :class:`BaselineResult` with what ABTE's pipeline writes: each robot's final
tree, the simulation of the team and, for ``team-ge``, the GE's per-generation records.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Mapping
from concurrent.futures import Executor
from dataclasses import dataclass, field, replace

from . import runtime
from .bt.nodes import BUILTINS, Palette
from .bt.phenotype import PhenotypeParser, node_shape
from .bt.tree import Node
from .bt.xml import Document, document
from .errors import AbteError
from .ge.evolution import EvolutionConfig, GenerationStats, Run, evolve
from .ge.grammar import Grammar
from .methods import Method
from .world.fitness import FORMULAS, WorldBound, eq14, reference
from .world.loop import clock_of, run
from .world.options import SimulationOptions
from .world.rescue import TaskState, World, leaves, palette_for, world_for
from .world.scenario import FitnessConfig, Scenario, SimulationConfig
from .world.simulate import SimulationResult, simulate


COMPILED_CACHE = 256  # phenotypes whose team of compiled trees a TeamFitness keeps (elites, duplicates)
# A budget for sweeps of many cells: Table 1's 100 x 100 evaluates up to 10,000 team simulations per cell.
QUICK_BUDGET = {"population": 30, "generations": 20}


@dataclass(frozen=True)
class BaselineResult:
    """What a baseline produced: each robot's tree (a :class:`Node`, or the :class:`Document` it was read
    from, whose SubTrees it may use), the team's simulation and, for ``geese``, the GE's records."""

    method: str
    trees: dict[str, Node | Document]
    simulation: SimulationResult
    history: tuple[GenerationStats, ...] = ()
    counts: dict = field(default_factory=dict)  # geese: exchanges, genetic steps, injections, adoptions
    files: dict[str, str] = field(default_factory=dict)  # geese: run-folder files (path -> text), e.g. histories

    def documents(self, tree_id: str = "MainTree") -> dict[str, Document]:
        """Each robot's tree as a BT.CPP file, ready for :func:`~abte_dsl.bt.xml.write_tree`."""
        return {rid: t if isinstance(t, Document) else document(t, tree_id) for rid, t in self.trees.items()}


# ------------------------------------------------------------------------------------------------ greedy

def greedy_trees(scenario: Scenario, tree: Document | Node) -> dict[str, Document | Node]:
    """The same fixed tree for every robot of the team."""
    return {robot.id: tree for robot in scenario.robots}


def run_greedy(scenario: Scenario, tree: Document | Node, *, palette: Palette = BUILTINS,
               config: SimulationConfig | None = None, options: SimulationOptions = SimulationOptions()
               ) -> BaselineResult:
    """Every robot runs ``tree`` (``trees/greedy.xml``) claiming the nearest idle task; ``options``
    say how :func:`~abte_dsl.world.simulate.simulate` runs it (e.g. in BT.CPP)."""
    trees = greedy_trees(scenario, tree)
    result = simulate(scenario, trees, palette=palette, config=config, options=options)
    return BaselineResult(Method.GREEDY, trees, result)


# ----------------------------------------------------------------------------------------------- team-ge

@dataclass(frozen=True)
class TeamFitnessResult:
    fitness: float
    distance: float  # the team's total
    makespan: float  # the latest robot clock
    width: int
    depth: int
    size: int
    finished: int  # tasks executed by some robot (within their limit or not)
    accomplished: int  # executed within their limit
    unfinished: int
    ticks: int  # root ticks, all robots


def team_score(config: FitnessConfig, distances: list[float], clocks: list[float], dims: tuple[int, int, int],
               unfinished: int) -> float:
    """Eq. 14 for a team sharing one tree: the mean over robots of each robot's Eq. 14 without its
    unfinished term, plus the penalty for every task no robot executed.

    Why the mean: it keeps each term on the scale of one robot's Eq. 14, so the scenario's weights
    (alpha, beta, gamma, penalty) weigh distance, time, size and unfinished work as they do in ABTE's GE,
    and the one shared tree pays its size once, not once per robot. Why the team's unfinished tasks:
    with claiming no robot owns a task list; the team owns all the tasks, and a task left undone is left
    undone by the team. ``formula="reference"`` is the authors' formula on the same team terms."""
    width, depth, size = dims
    n = len(distances)
    if config.formula == "reference":
        return reference(sum(distances) / n, sum(clocks) / n, depth, size, unfinished)
    robots = sum(eq14(config, d, t, width, depth, 0) for d, t in zip(distances, clocks)) / n
    return robots + config.unfinished_penalty * unfinished


class TeamFitness(WorldBound):
    """``TeamFitness(scenario)(phenotype) -> float``: the fitness of one tree (an XML element string)
    run by every robot of the team, all claiming the nearest idle task, minimised.

    This is the GE's inner loop and a team simulation is its whole cost, so the world is built once and
    reset in place, each phenotype is parsed once and compiled once per robot (kept for when it comes
    again), and the simulation core (:func:`~abte_dsl.world.loop.run`) runs them without the per-run
    setup or trace of :func:`~abte_dsl.world.simulate.simulate`, so a score is exactly that of
    ``simulate`` without an allocation. It pickles without its world, which a worker process rebuilds on
    first use, so process executors can evaluate a generation."""

    def __init__(self, scenario: Scenario, *, config: FitnessConfig | None = None,
                 simulation: SimulationConfig | None = None, palette: Palette | None = None):
        self.scenario = scenario
        self.config = config or scenario.fitness
        self.simulation = simulation or scenario.simulation
        if self.config.formula not in FORMULAS:
            raise ValueError(f"unknown fitness formula {self.config.formula!r}; use one of {FORMULAS}")
        if not scenario.robots:
            raise AbteError(f"scenario '{scenario.name}' has no robots to share a tree")
        self._palette = palette
        self._world: World | None = None
        self._compiled: dict[str, tuple[dict[str, runtime.Tree], tuple[int, int, int]]] = {}


    def _build(self) -> None:
        s = self.scenario
        self._world = world_for(s, claiming=True)
        self._leaves = {r.id: leaves(self._world, r.id) for r in s.robots}
        if self._palette is None:
            self._palette = palette_for(self._world)
        self._parse = PhenotypeParser(self._palette)

    def parse(self, phenotype: str) -> Node:
        self._ready()
        return self._parse(phenotype)

    def __call__(self, phenotype: str) -> float:
        return self.evaluate_phenotype(phenotype).fitness

    def evaluate_phenotype(self, phenotype: str) -> TeamFitnessResult:
        """Parse and compile ``phenotype`` once per robot (kept for when it comes again), reset, run, score."""
        entry = self._compiled.get(phenotype)
        if entry is None:
            node = self.parse(phenotype)
            entry = {rid: runtime.load(node, table, self._palette, clock=clock_of(self._world.agent(rid)))
                     for rid, table in self._leaves.items()}, node_shape(node)
            if len(self._compiled) >= COMPILED_CACHE:
                del self._compiled[next(iter(self._compiled))]
            self._compiled[phenotype] = entry
        else:
            for tree in entry[0].values():
                tree.reset()
        return self._score(entry[1], self._run(entry[0]))

    def _run(self, trees: dict[str, runtime.Tree]) -> int:
        """Reset the world, run the team, return its root ticks."""
        self._world.reset()
        return sum(ticks for ticks, _, _ in run(self._world, trees, self.simulation))

    def _score(self, dims: tuple[int, int, int], ticks: int) -> TeamFitnessResult:
        world = self._world
        agents, states = world.agents, world.state
        accomplished = states.count(TaskState.ACCOMPLISHED)
        finished = accomplished + states.count(TaskState.TIMED_OUT)
        unfinished = len(states) - finished
        distances, clocks = [a.distance for a in agents], [a.clock for a in agents]
        value = team_score(self.config, distances, clocks, dims, unfinished)
        return TeamFitnessResult(value, sum(distances), max(clocks), *dims, finished, accomplished, unfinished, ticks)


def quick_budget(config: EvolutionConfig, population: int = QUICK_BUDGET["population"],
                 generations: int = QUICK_BUDGET["generations"]) -> EvolutionConfig:
    """``config`` with a smaller population and fewer generations, for sweeps where Table 1's budget
    (a team simulation per evaluation) would take too long; see docs/baselines.md for the timings."""
    return replace(config, population=population, generations=generations, elite=min(config.elite, population - 1))


def evolve_team(scenario: Scenario, grammar: Grammar, config: EvolutionConfig | None = None, *,
                 rng: random.Random | None = None, executor: Executor | None = None,
                 progress: Callable[[GenerationStats], None] | None = None,
                 palette: Palette | None = None) -> tuple[Node, Run]:
    """Evolve the team's one shared tree with :class:`TeamFitness`; ``config`` defaults to the
    scenario's GE settings and ``rng`` to ``random.Random(config.seed)``."""
    config = config or scenario.evolution
    fitness = TeamFitness(scenario, palette=palette)
    result = evolve(grammar, fitness, config, rng=rng or random.Random(config.seed), executor=executor,
                    progress=progress)
    if result.best.phenotype is None:
        raise AbteError("the GE found no valid tree", hint="check the grammar with 'abte grammar check'")
    return fitness.parse(result.best.phenotype), result


def run_team_ge(scenario: Scenario, grammar: Grammar, config: EvolutionConfig | None = None, *,
              rng: random.Random | None = None, executor: Executor | None = None,
              progress: Callable[[GenerationStats], None] | None = None, palette: Palette | None = None,
              options: SimulationOptions = SimulationOptions()) -> BaselineResult:
    """Evolve the shared tree, then simulate the team running it with claiming (both under the
    scenario's stopping rules); ``options`` say how :func:`~abte_dsl.world.simulate.simulate` runs it."""
    tree, result = evolve_team(scenario, grammar, config, rng=rng, executor=executor, progress=progress,
                                palette=palette)
    trees: Mapping[str, Node] = {robot.id: tree for robot in scenario.robots}
    sim = simulate(scenario, trees, palette=palette or BUILTINS, options=options)
    return BaselineResult(Method.TEAM_GE, dict(trees), sim, result.history)
