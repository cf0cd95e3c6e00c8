"""The GE's fitness: one robot alone in the world with its allocated tasks, running an evolved tree.

Eq. 14 of the paper, minimised::

    fitness = alpha * D**2 + beta * T + gamma * (w**2 + d**2) + penalty * unfinished

D is the distance the robot travelled, T its clock at the end (travel plus execution), w and d the
evolved tree's width (most nodes on one level) and depth, and ``unfinished`` the allocated tasks the
robot never executed (a timed task executed late is finished, and already paid for in D and T), less
the progress on the task in hand: a third of a task for having selected it, two thirds for standing at
it. The penalty (``unfinished_penalty``, 10000 by default) dwarfs every other term, so a tree that
finishes more tasks always wins; among trees that finish the same tasks, D, T and size decide.

``formula="reference"`` is the authors' code's formula instead: ``D/50 + T/50 + sqrt(d**2 + n**2)``
(n the number of nodes) for a tree that finished every task, and 10000 plus the same terms otherwise.

This is the GE's inner loop. :class:`Fitness` builds its one-robot world once and resets it in place for
each phenotype; the phenotype is parsed and compiled once, then ticked with the stopping rules of
:mod:`abte_dsl.world.simulate` inlined (one robot needs no event queue). It pickles without its world, which
a worker process rebuilds on first use.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

from .. import runtime
from ..bt.nodes import BUILTINS, NodeModel, Palette
from ..bt.tree import Node
from ..bt.xml import parse_fragment
from ..runtime import Status
from .rescue import TaskState, World, leaves
from .scenario import FitnessConfig, Scenario, SimulationConfig, Task

CONDITIONS = ("IsBlocked", "ReachLocation")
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


def shape(node: Node) -> tuple[int, int, int]:
    """Width, depth and size (as :class:`~abte_dsl.bt.tree.Node` defines them) in one pass over the levels."""
    level, width, depth, size = [node], 0, 0, 0
    while level:
        width, depth, size = max(width, len(level)), depth + 1, size + len(level)
        level = [c for n in level for c in n.children]
    return width, depth, size


def palette_for(world: World) -> Palette:
    """The built-ins plus the world's leaves, for phenotypes checked without a palette file."""
    names = leaves(world, world.agents[0].robot.id)
    return BUILTINS | [NodeModel(n, "Condition" if n in CONDITIONS or n.startswith("Is") else "Action")
                       for n in names]


class WorldBound:
    """A fitness that builds its world on first use and pickles without it: the world's leaves are
    closures, so a worker process rebuilds it (and its compiled trees) on its first evaluation."""

    _TRANSIENT = ("_world", "_compiled", "_loader", "_leaves", "_rules")

    def __getstate__(self) -> dict:
        state = {k: v for k, v in self.__dict__.items() if k not in self._TRANSIENT}
        state["_world"], state["_compiled"] = None, {}
        return state

    @property
    def palette(self) -> Palette:
        """The palette phenotypes are read with (the world's own when none was given)."""
        if self._world is None:
            self._build()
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
        self._compiled: dict[str, tuple[runtime.Tree, tuple[int, int, int]]] = {}


    def _build(self) -> None:
        self._world = World(self.scenario.world, (self.robot,), self.tasks, {self.robot.id: [t.id for t in self.tasks]},
                            type_names=[t.name for t in self.scenario.task_types])
        bound = leaves(self._world, self.robot.id)
        if self._palette is None:
            self._palette = palette_for(self._world)
        self._loader = runtime.Loader(bound, self._palette)
        self._rules = phenotype_rules(self._palette)

    def __call__(self, phenotype: str) -> float:
        """The fitness, minimised; :class:`~abte_dsl.errors.AbteError` if ``phenotype`` is not a tree
        of the palette (the grammar should never produce one). The GE's path: no record is built."""
        tree, dims = self._tree(phenotype)
        self._run(tree)
        return self._value(dims, self._unfinished(self._finished()[1]))

    def evaluate_phenotype(self, phenotype: str) -> FitnessResult:
        """Parse and compile ``phenotype`` once (kept for when it comes again), reset, run, score."""
        tree, dims = self._tree(phenotype)
        return self._score(dims, self._run(tree))

    def evaluate(self, node: Node) -> FitnessResult:
        """Score a parsed tree, compiled afresh (nothing is kept)."""
        if self._world is None:
            self._build()
        tree = self._loader.load(node)
        return self._score(shape(node), self._run(tree))

    def _tree(self, phenotype: str) -> tuple[runtime.Tree, tuple[int, int, int]]:
        """The compiled tree of ``phenotype``, ready for a run, and its width, depth and size."""
        entry = self._compiled.get(phenotype)
        if entry is None:
            node = parse_phenotype(phenotype, self.palette, self._rules)
            entry = self._loader.load(node), shape(node)
            if len(self._compiled) >= COMPILED_CACHE:
                del self._compiled[next(iter(self._compiled))]
            self._compiled[phenotype] = entry
        else:
            entry[0].reset()
        return entry

    def _run(self, tree: runtime.Tree) -> int:
        """The stopping rules of :func:`abte_dsl.world.simulate.stop_reason`, inlined for one robot.

        An evolved tree often fails the same way tick after tick. The world's leaves return only SUCCESS
        or FAILURE, so a memoryless tree (:attr:`~abte_dsl.runtime.Tree.memoryless`) starts every tick as
        loaded, and a tick is a function of the world alone: once a failed tick leaves the world as the
        failed tick before it did, every later tick fails the same way and changes nothing. The loop then
        stops counting them one by one and returns the tick the rules would stop at."""
        world = self._world
        world.reset()
        agent = world.agents[0]
        sim = self.simulation
        stop_level = sim.stop_energy * agent.e0
        failures, max_failures, max_ticks = 0, sim.max_root_failures, sim.max_ticks
        tick_once, work_done, failure = tree.tick_once, agent.work_done, Status.FAILURE
        snapshot = agent.snapshot if tree.memoryless else None
        after = None  # the world after the last tick, when that tick failed
        for tick in range(max_ticks):
            if work_done() or agent.energy <= stop_level:
                return tick
            if tick_once() is failure:
                failures += 1
                if failures >= max_failures:
                    return tick + 1
                if snapshot is not None:
                    before, after = after, snapshot()
                    if after == before:
                        return min(tick + 1 + max_failures - failures, max_ticks)
            else:
                after = None
        return max_ticks

    def _score(self, dims: tuple[int, int, int], ticks: int) -> FitnessResult:
        agent = self._world.agents[0]
        accomplished, finished = self._finished()
        width, depth, size = dims
        return FitnessResult(self._value(dims, self._unfinished(finished)), agent.distance, agent.clock, width,
                             depth, size, finished, accomplished, len(self._world.state) - finished, ticks)

    def _unfinished(self, finished: int) -> float:
        """Unfinished tasks, less the progress made on the one in hand: a third of a task for having
        selected it, two thirds for standing at it. Without this credit every tree that finishes nothing
        scores alike but for its size, and the GE collapses onto the smallest of them before it finds one
        that works; with it, GetTasks, then MoveToTask, then Execute<Type> are each a step downhill."""
        agent = self._world.agents[0]
        credit = 0.0
        if agent.current >= 0 and agent.pending(agent.current):
            here = agent.x == self._world.task_x[agent.current] and agent.y == self._world.task_y[agent.current]
            credit = 2 / 3 if here else 1 / 3
        return len(self._world.state) - finished - credit

    def _finished(self) -> tuple[int, int]:
        """Allocated tasks executed within their limit, and executed at all."""
        states = self._world.state
        accomplished = states.count(TaskState.ACCOMPLISHED)
        return accomplished, accomplished + states.count(TaskState.TIMED_OUT)

    def _value(self, dims: tuple[int, int, int], unfinished: int) -> float:
        agent = self._world.agents[0]
        width, depth, size = dims
        if self.config.formula == "eq14":
            return eq14(self.config, agent.distance, agent.clock, width, depth, unfinished)
        return reference(agent.distance, agent.clock, depth, size, unfinished)


_TAG = re.compile(r"<(/?)([A-Za-z_][\w-]*)\s*(/?)>")
_TAGS_ONLY = re.compile(r"(?:\s*<(?:/?)[A-Za-z_][\w-]*\s*/?>)*\s*")
_NAME = re.compile(r"[A-Za-z_][\w-]*")


class PhenotypeRules(dict):
    """Tag to its allowed child counts (``least, most``), for the nodes the fast parsers may build.

    ``tokens`` serves the fastest of them: a phenotype exactly as the grammar writes it splits at ``>``
    into ``<Tag``, ``</Tag`` and ``<Tag/``, and each maps to what it opens (``(tag, least, most)``), closes
    (the tag) or is (one shared, immutable leaf :class:`~abte_dsl.bt.tree.Node`)."""

    def __init__(self, rules: dict[str, tuple[int, float]]):
        super().__init__(rules)
        self.tokens: dict[str, tuple[str, int, float] | str | Node] = {}
        for tag, (least, most) in rules.items():
            if _NAME.fullmatch(tag):
                self.tokens[f"<{tag}"], self.tokens[f"</{tag}"] = (tag, least, most), tag
                if least == 0:
                    self.tokens[f"<{tag}/"] = Node(tag)


def parse_phenotype(text: str, palette: Palette, rules: dict[str, tuple[int, float]] | None = None) -> Node:
    """A phenotype as the grammar writes it (compact tags, no attributes) without lxml; anything else,
    and anything wrong, goes through :func:`~abte_dsl.bt.xml.parse_fragment` for its checks and messages."""
    tokens = getattr(rules, "tokens", None)
    node = None if tokens is None else _parse_compact(text, tokens)
    return node if node is not None else _parse_tags(text, palette, rules)


def _parse_compact(text: str, tokens: dict) -> Node | None:
    """Tags back to back, nothing between them, one lookup per tag; ``None`` for anything else, which
    :func:`_parse_tags` then decides (it accepts what this accepts, and builds the same tree)."""
    parts = text.split(">")
    if parts.pop():
        return None
    stack: list = []  # (what the open tag maps to, the children of its parent so far)
    kids: list[Node] = []
    for part in parts:
        entry = tokens.get(part)
        if entry is None:
            return None
        if entry.__class__ is Node:
            kids.append(entry)
        elif entry.__class__ is tuple:
            stack.append((entry, kids))
            kids = []
        else:
            if not stack:
                return None
            (tag, least, most), outer = stack.pop()
            if tag != entry or not least <= len(kids) <= most:
                return None
            outer.append(Node(tag, (), tuple(kids)))
            kids = outer
    return kids[0] if not stack and len(kids) == 1 else None


def _parse_tags(text: str, palette: Palette, rules: dict[str, tuple[int, float]] | None) -> Node:
    if not _TAGS_ONLY.fullmatch(text):
        return parse_fragment(text, palette)
    rules = phenotype_rules(palette) if rules is None else rules
    stack: list[tuple[str, list[Node]]] = [("", [])]
    for closing, tag, empty in _TAG.findall(text):
        rule = rules.get(tag)
        if rule is None or (closing and (empty or stack[-1][0] != tag)):
            return parse_fragment(text, palette)
        if closing:
            tag, kids = stack.pop()
            if not rule[0] <= len(kids) <= rule[1]:
                return parse_fragment(text, palette)
            stack[-1][1].append(Node(tag, (), tuple(kids)))
        elif empty:
            if rule[0] > 0:
                return parse_fragment(text, palette)
            stack[-1][1].append(Node(tag))
        else:
            stack.append((tag, []))
    if len(stack) != 1 or len(stack[0][1]) != 1:
        return parse_fragment(text, palette)
    return stack[0][1][0]


def phenotype_rules(palette: Palette) -> PhenotypeRules:
    """Tag to its allowed child counts, for the nodes the fast path may build (no ports, no special
    child rules); other tags are absent, so they take the full parser."""
    rules = {}
    for tag, model in palette.items():
        least, most = model.children_range
        if not model.ports and model.min_children is None and model.max_children is None:
            rules[tag] = (least, float("inf") if most is None else most)
    return PhenotypeRules(rules)
