"""GEESE in the Disaster Rescue world: one GE population per robot, evolved online during the mission,
genomes exchanged between robots that meet (Neupane, Goodrich & Mercer, GECCO 2018 and IJCAI 2019; SPEC
"Baselines").

Every robot carries its own population (:class:`~abte_dsl.world.scenario.GeeseConfig`: 25 individuals, codons below 2000, genomes of
at most 50 codons, random derivation trees up to depth 7, derivations up to depth 10) and runs its best
individual's tree from the mission's start, claiming the nearest idle task (no auction). Nothing is
evolved before the mission: :class:`Flock` is the simulation core's adopt hook
(:data:`~abte_dsl.world.loop.Adopt`), called before every root tick of a robot, in the core's event order
(smallest clock first), so one seed gives one run. Before a robot's tick it

1. scores the tick just done: the running individual's fitness is its *diversity* fitness (25 × how
   evenly its phenotype uses the grammar's behaviors, given at creation) plus its *task* fitness,
   updated online: cells of a ``cell`` grid visited − 1, plus a reward decayed by β each tick to which
   every task taken adds 1, reached 4, executed within its limit 8;
2. exchanges genomes: with every robot within ``meeting_radius`` (Manhattan, where each stands now) it
   stores the other's current genome and the other stores its own;
3. runs a genetic step when the authors' trigger holds: it has stored genomes from at least N/10 robots,
   has run its tree for ``step_after`` ticks and its tree has done no task work in the last ``step_after``
   ticks (the authors' "no progress"); or, when its task
   fitness is still ≤ 0 after ``inject_after`` ticks, it first injects ``injection`` random individuals
   (replacing its worst). A step pools the population with the stored genomes, keeps the best half
   (truncation; the running individual ranks by its whole fitness, the others by their diversity), breeds a new population by variable one-point crossover (p 0.9) and int-flip mutation
   per codon (p 0.1) within the used codons, and the robot adopts the new best individual and clears its
   storage. The core then runs the new tree, counting root failures afresh.

Every adoption is a typed :class:`~abte_dsl.world.events.Event` (kind ``adopt``, the phenotype in
``tree``) in the trace, and each robot keeps its history of :class:`Adoption` s.

The authors' thresholds are in their simulator's steps (200 steps before a step, 100 before injecting, in
episodes of thousands of steps); a robot here makes at most ``max_ticks`` (200) root ticks in a mission, so
the defaults are scaled to it (20 and 10). Mapping and initialisation are :mod:`abte_dsl.ge.mapping`'s;
the step's operators are written here, small, because GEESE's step (truncation, one generation, on the
robot's own rng) is not the GE engine's run.
"""

from __future__ import annotations

import math
import random
import re
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

from .baselines import BaselineResult
from .bt.nodes import BUILTINS, Palette
from .bt.phenotype import PhenotypeParser
from .bt.tree import Node
from .errors import AbteError
from .ge.draws import Draws
from .ge.grammar import Grammar
from .ge.mapping import Limits, Mapper, encode, grow
from .methods import Method
from .world.events import Event, Kind
from .world.options import SimulationOptions
from .world.rescue import Agent, TaskState
from .world.scenario import GeeseConfig, Scenario
from .world.simulate import simulate

LEAF = re.compile(r"<(\w+)\s*/>")


@dataclass(frozen=True, slots=True)
class Member:
    """One individual of a robot's population; ``phenotype`` is ``None`` when invalid."""

    genome: tuple[int, ...]
    phenotype: str | None
    used: int
    diversity: float

    @property
    def valid(self) -> bool:
        return self.phenotype is not None


@dataclass(frozen=True)
class Adoption:
    """A robot started running ``phenotype`` at ``time`` on its clock, after ``tick`` root ticks; ``cause``
    is ``start``, ``step`` (a genetic step) or ``injection`` (a step after injecting random individuals)."""

    time: float
    tick: int
    cause: str
    phenotype: str
    fitness: float  # the individual's fitness when adopted (its diversity fitness)


@dataclass
class Goose:
    """One robot's GEESE state: its population, the running individual and what it has done."""

    population: list[Member]
    current: Member
    rng: random.Random
    history: list[Adoption] = field(default_factory=list)
    storage: dict[str, tuple[int, ...]] = field(default_factory=dict)
    ticks: int = 0  # root ticks of the robot
    since: int = 0  # root ticks with the current tree
    cells: set = field(default_factory=set)
    delayed: float = 0.0
    idle: int = 0  # root ticks since its tree last did task work (took, reached or executed a task)
    task: int = -1  # the task it is on, as last seen
    reached: bool = False
    executed: bool = False
    steps: int = 0
    injections: int = 0

    @property
    def task_fitness(self) -> float:
        return max(0, len(self.cells) - 1) + self.delayed

    @property
    def fitness(self) -> float:
        return self.current.diversity + self.task_fitness


class Breeder:
    """Creates, maps and breeds genomes of one grammar under :class:`GeeseConfig`."""

    def __init__(self, grammar: Grammar, config: GeeseConfig):
        self.config = config
        self.limits = Limits(max_derivation_depth=config.max_derivation_depth)
        self.mapper = Mapper(grammar, self.limits)
        texts = [t for t in self.mapper.tables.texts if isinstance(t, str)]
        self.behaviors = sorted({name for text in texts for name in LEAF.findall(text)})

    def member(self, genome) -> Member:
        genome = tuple(genome)
        phenotype, used, _ = self.mapper.map(genome)
        if len(genome) > self.config.max_genome_length:
            phenotype = None
        return Member(genome, phenotype, used, self.diversity(phenotype) if phenotype else -math.inf)

    def diversity(self, phenotype: str) -> float:
        """25 × the normalised entropy of the phenotype's behaviors over the grammar's: 0 for one kind
        used, 25 for every kind used equally often."""
        counts = Counter(LEAF.findall(phenotype))
        total, k = sum(counts.values()), len(self.behaviors)
        if total == 0 or k < 2:
            return 0.0
        entropy = -sum(c / total * math.log(c / total) for c in counts.values())
        return self.config.diversity_weight * entropy / math.log(k)

    def random(self, rng: random.Random, count: int) -> list[Member]:
        """``count`` valid individuals: random derivations up to the init depth (uniform trees), encoded."""
        out, tables, cfg = [], self.mapper.tables, self.config
        with Draws(rng) as draws:
            for _ in range(count * 50):
                if len(out) == count:
                    break
                choices = grow(tables, draws, cfg.max_init_depth, self.limits)
                if choices is not None and len(choices) <= cfg.max_genome_length:
                    genome = encode(choices, draws, cfg.codon_size, tail=0.0)
                    member = self.member(genome)
                    if member.valid:
                        out.append(member)
        if len(out) < count:
            raise AbteError("the grammar gives no tree within GEESE's genome length and depths",
                            hint="check the grammar with 'abte grammar check'")
        return out

    def breed(self, parents: list[Member], rng: random.Random) -> list[Member]:
        """A new population from ``parents``: variable one-point crossover, int-flip per codon."""
        cfg, children = self.config, []
        while len(children) < cfg.population:
            a, b = rng.choice(parents), rng.choice(parents)
            if rng.random() < cfg.crossover_probability:
                ca, cb = rng.randint(1, max(1, a.used)), rng.randint(1, max(1, b.used))
                pair = [a.genome[:ca] + b.genome[cb:], b.genome[:cb] + a.genome[ca:]]
            else:
                pair = [a.genome, b.genome]
            children.extend(self.member(self.mutate(g, rng)) for g in pair)
        return children[:cfg.population]

    def mutate(self, genome: tuple[int, ...], rng: random.Random) -> tuple[int, ...]:
        p, size = self.config.mutation_probability, self.config.codon_size
        return tuple(rng.randrange(size) if rng.random() < p else c for c in genome)


def best(members: list[Member]) -> Member:
    """The fittest valid member (first among equals)."""
    return max((m for m in members if m.valid), key=lambda m: m.diversity)


class Flock:
    """The team's GEESE: each robot's :class:`Goose`, and the simulation core's adopt hook.

    ``Flock(robots, grammar, palette, config)``; :meth:`trees` are the robots' first trees, and the
    flock itself is the :data:`~abte_dsl.world.loop.Adopt` hook for
    :func:`~abte_dsl.world.simulate.simulate`. :attr:`counts` says what happened."""

    def __init__(self, robots: list[str], grammar: Grammar, palette: Palette, config: GeeseConfig = GeeseConfig()):
        self.config, self.breeder, self.parse = config, Breeder(grammar, config), PhenotypeParser(palette)
        self.robots = list(robots)
        self.quorum = max(1, math.ceil(len(self.robots) / 10))
        self.geese = {rid: self._hatch(rid) for rid in self.robots}
        self.exchanges = 0

    def _hatch(self, robot: str) -> Goose:
        rng = random.Random(f"{self.config.seed}:geese:{robot}")
        population = self.breeder.random(rng, self.config.population)
        return Goose(population, best(population), rng)

    def trees(self) -> dict[str, Node]:
        return {rid: self.parse(g.current.phenotype) for rid, g in self.geese.items()}

    def __call__(self, agent: Agent) -> tuple[Node | None, tuple[Event, ...]] | None:
        goose = self.geese[agent.robot.id]
        if not goose.history:
            return None, (self._adopt(agent, goose, goose.current, "start"),)
        goose.ticks += 1
        goose.since += 1
        self._score(agent, goose)
        self._exchange(agent, goose)
        cause = self._trigger(goose)
        if cause is None:
            return None
        chosen = self._step(goose, cause)
        if chosen is None:
            return None
        return self.parse(chosen.phenotype), (self._adopt(agent, goose, chosen, cause),)

    # -- fitness ------------------------------------------------------------------------------

    def _score(self, agent: Agent, goose: Goose) -> None:
        """Task fitness of the tick just done: a new cell, a task taken, reached, executed in time."""
        world, reward = agent.world, 0.0
        goose.cells.add((agent.x // self.config.cell, agent.y // self.config.cell))
        t = agent.current
        if t >= 0 and t != goose.task:
            goose.task, goose.reached, goose.executed = t, False, False
            reward += 1
        t = goose.task
        if t >= 0 and not goose.reached and (agent.x, agent.y) == (world.task_x[t], world.task_y[t]):
            goose.reached = True
            reward += 4
        if t >= 0 and not goose.executed and world.state[t] == TaskState.ACCOMPLISHED and world.owner[t] == agent.index:
            goose.executed = True
            reward += 8
        goose.delayed = self.config.beta * goose.delayed + reward
        goose.idle = 0 if reward > 0 else goose.idle + 1

    # -- exchange -----------------------------------------------------------------------------

    def _exchange(self, agent: Agent, goose: Goose) -> None:
        """Store the current genome of every robot within the meeting radius, and give it ours."""
        me, radius = agent.robot.id, self.config.meeting_radius
        for other in agent.world.agents:
            rid = other.robot.id
            if other is agent or rid not in self.geese or abs(other.x - agent.x) + abs(other.y - agent.y) > radius:
                continue
            theirs = self.geese[rid]
            for keeper, giver, genome in ((goose, rid, theirs.current.genome), (theirs, me, goose.current.genome)):
                if keeper.storage.get(giver) != genome:
                    keeper.storage[giver] = genome
                    self.exchanges += 1

    # -- evolution ----------------------------------------------------------------------------

    def _trigger(self, goose: Goose) -> str | None:
        cfg = self.config
        if goose.since >= cfg.inject_after and goose.task_fitness <= 0:
            return "injection"
        if len(goose.storage) >= self.quorum and min(goose.since, goose.idle) >= cfg.step_after:
            return "step"
        return None

    def _step(self, goose: Goose, cause: str) -> Member | None:
        """One genetic step (after an injection, when ``cause`` says so); the member to adopt, if any."""
        cfg, rng = self.config, goose.rng
        fitness = lambda m: goose.fitness if m is goose.current else m.diversity  # only the current one has run
        population = sorted(goose.population, key=fitness, reverse=True)
        if cause == "injection":
            goose.injections += 1
            population = population[:max(0, len(population) - cfg.injection)] + self.breeder.random(rng, cfg.injection)
        pool = population + [self.breeder.member(g) for _, g in sorted(goose.storage.items())]
        valid = sorted((m for m in pool if m.valid), key=fitness, reverse=True)
        parents = valid[:max(2, int(len(valid) * cfg.truncation))]
        children = self.breeder.breed(parents, rng)
        goose.steps += 1
        goose.storage.clear()
        goose.population = children if any(m.valid for m in children) else population
        return best(goose.population)

    def _adopt(self, agent: Agent, goose: Goose, member: Member, cause: str) -> Event:
        goose.current, goose.since, goose.idle, goose.cells, goose.delayed = member, 0, 0, set(), 0.0
        goose.task, goose.reached, goose.executed = agent.current, False, False
        goose.history.append(Adoption(agent.clock, goose.ticks, cause, member.phenotype, member.diversity))
        return replace(agent.event(Kind.ADOPT, steps=len(goose.history) - 1, cause=cause), tree=member.phenotype)

    # -- what happened ------------------------------------------------------------------------

    @property
    def counts(self) -> dict:
        """Exchanges (genomes stored), genetic steps, injections and adoptions, for the team and per robot."""
        geese = self.geese.values()
        return {"exchanges": self.exchanges, "genetic_steps": sum(g.steps for g in geese),
                "injections": sum(g.injections for g in geese),
                "adoptions": sum(len(g.history) for g in geese),
                "robots": {rid: {"genetic_steps": g.steps, "injections": g.injections, "adoptions": len(g.history),
                                 "fitness": g.fitness} for rid, g in self.geese.items()}}

    def histories(self) -> Mapping[str, list[Adoption]]:
        return {rid: g.history for rid, g in self.geese.items()}


def history_csv(history: list[Adoption]) -> str:
    """A robot's trees, one row per adoption: ``index,time,tick,cause,fitness,phenotype``."""
    import csv
    import io

    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["index", "time", "tick", "cause", "fitness", "phenotype"])
    writer.writerows([k, a.time, a.tick, a.cause, a.fitness, a.phenotype] for k, a in enumerate(history))
    return out.getvalue()


def run_geese(scenario: Scenario, grammar: Grammar, config: GeeseConfig | None = None, *,
              palette: Palette = BUILTINS, options: SimulationOptions = SimulationOptions()) -> BaselineResult:
    """GEESE on ``scenario``: every robot evolves its own tree online while the team runs, claiming the
    nearest idle task; ``config`` defaults to the scenario's (:attr:`Scenario.geese`) with its GE seed."""
    config = config or replace(scenario.geese, seed=scenario.evolution.seed)
    flock = Flock([r.id for r in scenario.robots], grammar, palette, config)
    sim = simulate(scenario, flock.trees(), palette=palette, options=options, adopt=flock)
    final = {rid: flock.parse(g.current.phenotype) for rid, g in flock.geese.items()}
    files = {f"robots/{rid}.history.csv": history_csv(h) for rid, h in flock.histories().items()}
    return BaselineResult(Method.GEESE, final, sim, counts=flock.counts, files=files)
