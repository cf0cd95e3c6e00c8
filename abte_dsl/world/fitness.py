"""The GE's fitness: one robot alone in the world with its allocated tasks, running an evolved tree.

Eq. 14 of the paper, minimised::

    fitness = alpha * D**2 + beta * T + gamma * (w**2 + d**2) + penalty * unfinished

D is the distance the robot travelled, T its clock at the end (travel plus execution), w and d the
evolved tree's width (most nodes on one level) and depth, and ``unfinished`` the allocated tasks the
robot never executed (a timed task executed late is finished, and already paid for in D and T), less
the progress on the task in hand: a third of a task for having selected it, two thirds for standing at
it. In a stochastic world (a plugin's draws: failures, collapses) the fitness is the mean over the K
futures of ``<evolution futures="K">``, the same futures for every tree of a generation, drawn anew for
each generation (each a draw the world's ``future`` names, from the run's seed, the robot and the
generation: :meth:`Fitness.draw`), so that a tree that happens to suit five futures does not stay the
best for the rest of the run. A scenario may add its plugins'
fitness terms (``<term name=… weight=…/>``), each ``weight * term(robot, world)`` after the run. The
penalty (``unfinished_penalty``, 10000 by default) dwarfs every other term, so a tree that finishes
more tasks always wins; among trees that finish the same tasks, D, T and size decide.

``formula="reference"`` is the authors' code's formula instead: ``D/50 + T/50 + sqrt(d**2 + n**2)``
(n the number of nodes) for a tree that finished every task, and 10000 plus the same terms otherwise.

This is the GE's inner loop. :class:`Fitness` builds its one-robot world once and resets it in place for
each phenotype; the phenotype is fused into a flat program once (:mod:`abte_dsl.runtime.fused`: the world's
leaves only succeed or fail), or parsed (:mod:`abte_dsl.bt.phenotype`) and compiled where it cannot be,
then run by the simulation core's loop for a robot alone (:func:`abte_dsl.world.loop.alone`). It pickles without its
world, which a worker process rebuilds on first use.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from .. import runtime
from ..bt.nodes import Palette
from ..bt.phenotype import PhenotypeParser, Shape, node_shape
from ..bt.tree import Node
from ..errors import AbteError
from ..runtime.fused import Fuser, Program
from .loop import alone, clock_of
from .rescue import ACCOMPLISHED, TIMED_OUT, Agent, World, leaves, palette_for, world_for
from .scenario import FitnessConfig, Scenario, SimulationConfig, Task

FORMULAS = ("eq14", "reference")
COMPILED_CACHE = 512  # compiled trees kept per Fitness, for phenotypes seen again (elites, duplicates)


@dataclass(frozen=True)
class FitnessResult:
    fitness: float
    distance: float
    time: float
    width: int
    depth: int
    size: int
    finished: int  # allocated tasks executed (within their limit or not)
    accomplished: int  # executed within their limit
    unfinished: int
    ticks: int


def eq14(config: FitnessConfig, distance: float, time: float, width: int, depth: int, unfinished: float) -> float:
    return (config.alpha * distance ** 2 + config.beta * time + config.gamma * (width ** 2 + depth ** 2)
            + config.unfinished_penalty * unfinished)


def reference(distance: float, time: float, depth: int, size: int, unfinished: float) -> float:
    """The authors' code's formula (not the paper's Eq. 14)."""
    score = distance / 50 + time / 50 + math.sqrt(depth ** 2 + size ** 2)
    return score if unfinished == 0 else 10000 + score


class WorldBound:
    """A fitness that builds its world on first use and pickles without it: the world's leaves are
    closures, so a worker process rebuilds it (and its compiled trees) on its first evaluation."""

    _TRANSIENT = ("_world", "_compiled", "_loader", "_leaves", "_parse", "_fuse", "_start", "_terms")

    def __getstate__(self) -> dict:
        state = {k: v for k, v in self.__dict__.items() if k not in self._TRANSIENT}
        state["_world"], state["_compiled"] = None, {}
        return state

    def _ready(self) -> None:
        if self._world is None:
            self._build()

    @property
    def palette(self) -> Palette:
        """The palette phenotypes are read with (the world's own when none was given)."""
        self._ready()
        return self._palette


class Fitness(WorldBound):
    """``Fitness(scenario, robot_id, tasks)(phenotype) -> float``: the fitness of an execution subtree
    (one XML element string) for this robot on these tasks (ids or records, in execution order)."""

    def __init__(self, scenario: Scenario, robot_id: str, tasks: Sequence[str | Task], *,
                 config: FitnessConfig | None = None, simulation: SimulationConfig | None = None,
                 palette: Palette | None = None):
        self.scenario = scenario
        self.robot = scenario.robot(robot_id)
        self.tasks = tuple(t if isinstance(t, Task) else scenario.task(t) for t in tasks)
        self.config = config or scenario.fitness
        self.simulation = simulation or scenario.simulation
        if self.config.formula not in FORMULAS:
            raise ValueError(f"unknown fitness formula {self.config.formula!r}; use one of {FORMULAS}")
        self._palette = palette
        self._world: World | None = None
        self._compiled: dict[str, tuple[runtime.Tree | Program, Shape]] = {}
        self.futures = self._drawn(0)

    @property
    def redraws(self) -> bool:
        """True in a world scored in K > 1 futures: the GE draws each generation's own (:meth:`draw`)."""
        return len(self.futures) > 1

    def draw(self, generation: int) -> None:
        """Score in the futures of ``generation`` of a GE run from now on (the first generation's when built)."""
        self.futures = self._drawn(generation)

    def _drawn(self, generation: int) -> tuple[str, ...]:
        """The K futures of ``generation``: ``seed:robot:k`` for the first, ``seed:robot:generation:k`` after."""
        evolution, robot = self.scenario.evolution, self.robot.id
        at = f"{generation}:" if generation else ""
        return tuple(f"{evolution.seed}:{robot}:{at}{k}" for k in range(evolution.futures))

    def _build(self) -> None:
        self._world = world_for(self.scenario, (self.robot,), self.tasks, {self.robot.id: [t.id for t in self.tasks]},
                                future=self.futures[0])
        bound = leaves(self._world, self.robot.id)
        if self._palette is None:
            self._palette = palette_for(self._world)
        self._loader = runtime.Loader(bound, self._palette, clock=clock_of(self._world.agents[0]))
        self._parse = PhenotypeParser(self._palette)
        self._fuse = Fuser(plain_leaves(bound), self._palette)  # these return only SUCCESS or FAILURE
        self._start = self._world.agents[0].mark()  # the world as every run starts
        self._terms = tuple((weight, self.scenario.plugins.terms[name].value) for name, weight in self.config.terms)

    def __call__(self, phenotype: str) -> float:
        """The fitness, minimised; :class:`~abte_dsl.errors.AbteError` if ``phenotype`` is not a tree
        of the palette (the grammar should never produce one). The GE's path: no record is built, and
        the tree is not kept (the GE asks for each phenotype once)."""
        tree, dims = self._tree(phenotype) if phenotype in self._compiled else self._compile(phenotype)
        if len(self.futures) == 1:
            self._run(tree)
            return self._value(dims)
        total = 0.0
        for future in self.futures:
            self._run_in(tree, future)
            total += self._value(dims)
        return total / len(self.futures)

    def _value(self, dims: tuple[int, int, int]) -> float:
        """The fitness of the run just made: Eq. 14 and its penalty, and the plugins' terms."""
        fitness = score(self.config, self._world, dims)
        return fitness + self._weighted() if self._terms else fitness

    def _weighted(self) -> float:
        """The plugins' fitness terms of the run just made, each times its weight."""
        agent, world = self._world.agents[0], self._world
        return sum(weight * term(agent, world) for weight, term in self._terms)

    def evaluate_phenotype(self, phenotype: str) -> FitnessResult:
        """Parse and compile ``phenotype`` once (kept for when it comes again), reset, run, score."""
        tree, dims = self._tree(phenotype)
        return self._result(tree, dims)

    def evaluate(self, node: Node) -> FitnessResult:
        """Score a parsed tree, compiled afresh (nothing is kept)."""
        self._ready()
        return self._result(self._loader.load(node), node_shape(node))

    def _result(self, tree, dims: tuple[int, int, int]) -> FitnessResult:
        """The record of the tree's runs: the first future's, with the mean fitness over the futures."""
        if len(self.futures) == 1:
            return self._score(dims, self._run(tree))
        results = []
        for future in self.futures:
            results.append(self._score(dims, self._run_in(tree, future)))
        return replace(results[0], fitness=sum(r.fitness for r in results) / len(results))

    def _tree(self, phenotype: str) -> tuple[runtime.Tree | Program, Shape]:
        """The compiled tree of ``phenotype``, ready for a run, and its width, depth and size, kept for
        when it comes again."""
        entry = self._compiled.get(phenotype)
        if entry is not None:
            entry[0].reset()
            return entry
        entry = self._compile(phenotype)
        if len(self._compiled) >= COMPILED_CACHE:
            del self._compiled[next(iter(self._compiled))]
        self._compiled[phenotype] = entry
        return entry

    def _compile(self, phenotype: str) -> tuple[runtime.Tree | Program, Shape]:
        """Fused (:mod:`abte_dsl.runtime.fused`) when it can be, compiled node by node otherwise."""
        self._ready()
        entry = self._fuse(phenotype)
        if entry is None:
            node, dims = self._parse.parse(phenotype)
            entry = self._loader.load(node), dims
        return entry

    def _run(self, tree: runtime.Tree | Program) -> int:
        """Reset the world, run the robot alone, return its root ticks."""
        self._world.reset()
        return alone(self._world.agents[0], tree, self.simulation, self._start)[0]

    def _run_in(self, tree: runtime.Tree | Program, future: str) -> int:
        """:meth:`_run` in the world's draw ``future``, the tree put back as loaded first."""
        world = self._world
        world.future = future
        tree.reset()
        world.reset()
        return alone(world.agents[0], tree, self.simulation, world.agents[0].mark())[0]

    def _score(self, dims: tuple[int, int, int], ticks: int) -> FitnessResult:
        world = self._world
        agent, (accomplished, done) = world.agents[0], finished(world.state)
        width, depth, size = dims
        fitness = value(self.config, agent, dims, unfinished(world, done)) + (self._weighted() if self._terms else 0.0)
        return FitnessResult(fitness, agent.distance, agent.clock, width, depth, size, done, accomplished,
                             len(agent.queue) - done, ticks)


def plain_leaves(bound: dict) -> dict:
    """The leaves a fused program can call: plain callables (the world's own, and the plugins' that keep
    no state), which complete in the tick that calls them. A leaf bound per node (a plugin's, with ports)
    is bound for a node that writes none of them: the only kind of node a fused program holds (it
    declines attributes); one with a port that must be written is left to the node-by-node path."""
    plain = {}
    for name, leaf in bound.items():
        if isinstance(leaf, runtime.PerNode):
            try:
                leaf = leaf.bind(Node(name))
            except AbteError:
                continue
        if not isinstance(leaf, (runtime.PerNode, runtime.StatefulLeaf)):
            plain[name] = leaf
    return plain


def score(config: FitnessConfig, world: World, dims: tuple[int, int, int]) -> float:
    """The fitness of the run that left ``world`` (one robot alone in it) as it stands, for a tree of
    width, depth and size ``dims``."""
    return value(config, world.agents[0], dims, unfinished(world, finished(world.state)[1]))


def finished(states: list) -> tuple[int, int]:
    """Allocated tasks executed within their limit, and executed at all."""
    accomplished = states.count(ACCOMPLISHED)
    return accomplished, accomplished + states.count(TIMED_OUT)


def unfinished(world: World, done: int) -> float:
    """The robot's unfinished tasks (it is alone in ``world``, where only its own are in its queue; the
    world may hold tasks hidden from it too; ``done`` of its tasks are executed), less the
    progress made on the one in hand: a third of a task for having selected it, two thirds for standing
    at it. Without this credit every tree that finishes nothing scores alike but for its size, and the
    GE collapses onto the smallest of them before it finds one that works; with it, GetTasks, then
    MoveToTask, then Execute<Type> are each a step downhill."""
    agent = world.agents[0]
    credit = 0.0
    if agent.current >= 0 and agent.pending(agent.current):
        here = agent.x == world.task_x[agent.current] and agent.y == world.task_y[agent.current]
        credit = 2 / 3 if here else 1 / 3
    return len(agent.queue) - done - credit


def value(config: FitnessConfig, agent: Agent, dims: tuple[int, int, int], left: float) -> float:
    """The fitness of a run that left ``agent`` as it stands, with ``left`` tasks unfinished."""
    if config.formula == "eq14":
        return eq14(config, agent.distance, agent.clock, dims[0], dims[1], left)
    return reference(agent.distance, agent.clock, dims[1], dims[2], left)
