"""Grammatical evolution of execution subtrees (paper §3.2, Table 1): the engine, its configuration and its records.

The engine is a textbook GE loop (initialise, then select, cross, mutate, map, evaluate, replace) whose
cost is dominated by the fitness: in ABTE each evaluation simulates a robot. So the engine evaluates each
phenotype at most once per run (a phenotype-keyed cache), evaluates only a generation's *unique new*
phenotypes, can hand them to a ``concurrent.futures`` executor, and never passes an invalid individual to
the fitness. Fitness is any picklable callable ``phenotype -> float``, minimised.

One ``random.Random`` drives every choice, and evaluation order never feeds back into it, so one seed
reproduces a run exactly, serial or on an executor.
"""

from __future__ import annotations

import csv
import io
import json
import math
import random
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from ..errors import AbteError
from .draws import Draws
from .grammar import MAX_DERIVATION_DEPTH, MAX_TREE_DEPTH, Grammar
from .mapping import CODON_SIZE, CODON_SIZE_LIMIT, Genome, Limits, Mapper, encode, grow_derivation

Fitness = Callable[[str], float]
WORST = math.inf

INITIALISERS = ("sensible", "pi_grow", "random")
CROSSOVERS = ("variable_onepoint", "fixed_onepoint", "subtree")
MUTATIONS = ("int_flip_per_codon", "int_flip_per_ind")
REPLACEMENTS = ("generational", "steady_state")
DUPLICATES = ("keep", "replace", "replace-seen")
NEIGHBOUR_TRIES = 10  # one-codon mutants tried for a repeat (``neighbours``) before a new derivation
MAX_REPLACE_DEPTH = 15  # against 17: every robot works, the sweeps' cells unchanged, x1.16 (docs/evolution.md §5)


@dataclass(frozen=True)
class EvolutionConfig:
    """GE settings; the defaults are the paper's Table 1 where it gives one, PonyGE2's otherwise.

    ``max_tree_depth`` bounds the behavior tree (``Node.depth()`` of the phenotype), as the paper means
    it; the derivation tree has its own bound. Sensible initialisation ramps the derivation depth from the
    start rule's minimum up to ``max_init_depth``, half grow and half full at each depth; the derivations
    that replace a generation's repeats (``duplicates="replace"``) ramp up to ``max_replace_depth`` (and
    no deeper than ``max_init_depth``), except the share ``neighbours`` of them (every second one at 0.5),
    which are first replaced by a new neighbour, a copy with one used codon drawn anew (docs/evolution.md
    §5, §7: with ``crossover="subtree"``, the better setting on expression grammars)."""

    population: int = 100
    generations: int = 100
    max_tree_depth: int = MAX_TREE_DEPTH
    max_derivation_depth: int = MAX_DERIVATION_DEPTH
    max_wraps: int = 0
    init: str = "sensible"
    max_init_depth: int = MAX_DERIVATION_DEPTH
    max_replace_depth: int = MAX_REPLACE_DEPTH
    genome_length: int = 100
    codon_size: int = CODON_SIZE
    tail: float = 0.5
    crossover: str = "variable_onepoint"
    crossover_probability: float = 0.75
    within_used: bool = True
    mutation: str = "int_flip_per_codon"
    mutation_probability: float = 0.01
    mutation_events: int = 1
    tournament_size: int = 2
    elite: int = 1
    replacement: str = "generational"
    duplicates: str = "replace"
    neighbours: float = 0.0
    seed: int = 1
    futures: int = 1  # the draws of a stochastic world each tree is scored in, drawn anew each generation (the fitness reads it)

    def __post_init__(self) -> None:
        for name, allowed in (("init", INITIALISERS), ("crossover", CROSSOVERS),
                              ("mutation", MUTATIONS), ("replacement", REPLACEMENTS),
                              ("duplicates", DUPLICATES)):
            if getattr(self, name) not in allowed:
                raise AbteError(f"unknown {name} '{getattr(self, name)}'", hint="use one of " + ", ".join(allowed))
        if self.population < 2 or self.generations < 0 or not 0 <= self.elite < self.population:
            raise AbteError("population must be at least 2, generations at least 0, elite below the population")
        if not 0 <= self.neighbours <= 1:
            raise AbteError(f"neighbours must be between 0 and 1, got {self.neighbours}",
                            hint="the share of the replaced repeats that a neighbour replaces")
        if self.neighbours and self.duplicates == "keep":
            raise AbteError("neighbours needs duplicates 'replace'", hint="with duplicates 'keep' no repeat is replaced")
        if self.futures < 1:
            raise AbteError(f"futures must be at least 1, got {self.futures}", hint="the futures each tree is scored in")
        if self.tournament_size < 1 or not 2 <= self.codon_size <= CODON_SIZE_LIMIT:
            raise AbteError(f"tournament_size must be at least 1 and codon_size between 2 and {CODON_SIZE_LIMIT}")

    @property
    def limits(self) -> Limits:
        return Limits(self.max_derivation_depth, self.max_tree_depth, self.max_wraps)


@dataclass(frozen=True, slots=True)
class Individual:
    """A genome with what it maps to; ``phenotype`` is ``None`` for an invalid individual (fitness inf)."""

    genome: tuple[int, ...]
    phenotype: str | None
    used: int
    fitness: float = WORST

    @property
    def invalid(self) -> bool:
        return self.phenotype is None


_SET_FIELDS = tuple(getattr(Individual, f.name).__set__ for f in fields(Individual))  # the slots' own setters


def _individual(genome: tuple[int, ...], phenotype: str | None, used: int, fitness: float) -> Individual:
    """``Individual(genome, phenotype, used, fitness)``, built as the engine builds one per child, some
    10,000 a run: a frozen dataclass's ``__init__`` is Python code that sets each field through
    ``object.__setattr__``, ten times what setting the slots directly costs."""
    ind = object.__new__(Individual)
    set_genome, set_phenotype, set_used, set_fitness = _SET_FIELDS
    set_genome(ind, genome)
    set_phenotype(ind, phenotype)
    set_used(ind, used)
    set_fitness(ind, fitness)
    return ind


@dataclass(frozen=True)
class GenerationStats:
    """One generation's record. ``mean`` is over valid individuals; ``size`` is the mean number of tree
    nodes (characters for a grammar that is not a tree grammar); ``evaluations`` are fitness calls;
    ``unique`` the distinct valid phenotypes (the population's diversity)."""

    generation: int
    best: float
    mean: float
    invalids: int
    evaluations: int
    cache_hits: int
    genome_length: float
    used_codons: float
    size: float
    seconds: float
    best_phenotype: str
    unique: int = 0


@dataclass(frozen=True)
class Run:
    best: Individual
    population: tuple[Individual, ...]
    history: tuple[GenerationStats, ...]

    @property
    def evaluations(self) -> int:
        return sum(s.evaluations for s in self.history)

    @property
    def cache_hits(self) -> int:
        return sum(s.cache_hits for s in self.history)


def evolve(grammar: Grammar, fitness: Fitness, config: EvolutionConfig = EvolutionConfig(), *,
           rng: random.Random | None = None, executor: Executor | None = None,
           progress: Callable[[GenerationStats], None] | None = None, seeds: Sequence[Genome] = ()) -> Run:
    """Evolve phenotypes of ``grammar`` that minimise ``fitness``.

    ``rng`` defaults to ``random.Random(config.seed)``; ``executor`` (e.g. a ProcessPoolExecutor) evaluates
    each generation's unique phenotypes in parallel; ``progress`` receives every generation's record;
    ``seeds`` are genomes placed in the initial population (e.g. a hand-written tree's)."""
    engine = _Engine(grammar, fitness, config, rng or random.Random(config.seed), executor)
    with engine.draws:  # every draw of the run goes through it
        return engine.run(progress, seeds)


class _Engine:
    def __init__(self, grammar: Grammar, fitness: Fitness, config: EvolutionConfig, rng: random.Random,
                 executor: Executor | None):
        self.mapper = Mapper(grammar, config.limits)
        self.tree = grammar.is_tree
        self.fitness, self.config, self.rng, self.executor = fitness, config, rng, executor
        self.draws = Draws(rng)
        self.cache: dict[str, float] = {}
        self.sizes: dict[str, int] = {}  # of the cached phenotypes, for the records
        self.evaluations = self.hits = 0
        self.subtrees: dict[tuple[int, ...], list | None] = {}  # of the population's parents (subtree crossover)

    def run(self, progress, seeds: Sequence[Genome]) -> Run:
        """population ← initialise; for each generation: population ← replace(population, breed(population))"""
        clock = time.perf_counter()
        population = self.evaluate(self.initial(seeds))
        history = [self.record(0, population, clock)]
        if progress:
            progress(history[-1])
        generational = self.config.replacement == "generational"
        step = self.generational if generational else self.steady_state
        redraws = generational and _redraws(self.fitness)
        for generation in range(1, self.config.generations + 1):
            clock = time.perf_counter()
            if self.subtrees:  # keep the population's, drop the rest
                self.subtrees = {i.genome: self.subtrees[i.genome] for i in population if i.genome in self.subtrees}
            if redraws:  # a stochastic world: this generation scores its trees, elites too, in futures of its own
                self.fitness.draw(generation)
                self.cache.clear()
            population = step(population)
            history.append(self.record(generation, population, clock))
            if progress:
                progress(history[-1])
        return Run(min(population, key=_key), tuple(population), tuple(history))

    # ------------------------------------------------------------------ initialisation

    def initial(self, seeds: Sequence[Genome]) -> list[tuple[tuple[int, ...], tuple]]:
        cfg = self.config
        genomes = [tuple(g) for g in seeds][:cfg.population]
        if cfg.init == "random":
            draws = self.draws
            genomes += [tuple([draws.below(cfg.codon_size) for _ in range(cfg.genome_length)])
                        for _ in range(cfg.population - len(genomes))]
            return [(g, self.mapper.map(g)) for g in genomes]
        return self.ramped(genomes)

    def ramped(self, genomes: list[tuple[int, ...]]) -> list[tuple[tuple[int, ...], tuple]]:
        """Ramped half-and-half (or PI grow): each depth of the ramp in turn, retrying for unique phenotypes."""
        out = [(g, self.mapper.map(g)) for g in genomes]
        return out + self.fresh(self.config.population - len(out), {m[0] for _, m in out})

    def fresh(self, count: int, seen: set, offset: int = 0, deepest: int = MAX_DERIVATION_DEPTH
              ) -> list[tuple[tuple[int, ...], tuple]]:
        """``count`` new derivations over the ramp of depths (from step ``offset``, up to ``deepest``),
        each unlike ``seen`` if 50 attempts allow (``seen`` grows with them). Where no ``full`` (or PI
        grow) derivation fits a depth — a grammar whose every branch splits passes the node bound long
        before depth 17 — it is grown instead, as the sampler does."""
        cfg = self.config
        low = int(self.mapper.grammar.min_depth[self.mapper.grammar.start])
        depths = list(range(low, max(low, min(cfg.max_init_depth, cfg.max_derivation_depth, deepest)) + 1))
        out = []
        for i in range(offset, offset + count):
            method = "pi_grow" if cfg.init == "pi_grow" else ("grow", "full")[i % 2]
            target = depths[(i // 2) % len(depths)]
            found = self._derive(method, target, seen) or (method != "grow" and self._derive("grow", target, seen))
            if not found:
                raise AbteError(f"no derivation fits depth {target} within the limits", hint="raise max_init_depth")
            seen.add(found[1][0])
            out.append(found)
        return out

    def _derive(self, method: str, target: int, seen: set) -> tuple[tuple[int, ...], tuple] | None:
        """The first of 50 derivations whose phenotype is not in ``seen``, else the last one that fitted;
        ``None`` if none did."""
        cfg, found = self.config, None
        for _ in range(50):
            grown = grow_derivation(self.mapper.tables, self.draws, target, self.mapper.limits, method)
            if grown is None:
                continue
            genome = tuple(encode(grown[0], self.draws, cfg.codon_size, cfg.tail))
            found = genome, (grown[1], len(grown[0]), 0)  # what the mapper gives the genome (tests hold them to it)
            if found[1][0] not in seen:
                break
        return found

    # ------------------------------------------------------------------ variation

    def select(self, population: list[Individual]) -> Individual:
        """A tournament: ``min(rng.choices(population, k=size), key=fitness)``, drawn inline."""
        if not self.draws.exact:
            return min(self.rng.choices(population, k=self.config.tournament_size), key=_key)
        return _tournament(self.draws, population, self.config.tournament_size)

    def breed(self, population: list[Individual], count: int) -> list[tuple[tuple[int, ...], tuple | None]]:
        """``count`` children, each ``(genome, mapping)``; the mapping is the parent's when nothing changed."""
        children: list = []
        while len(children) < count:
            a, b = self.select(population), self.select(population)
            for genome, bound, parent in self.cross(a, b):
                mutated = self.mutate(genome, bound)
                if mutated is None and parent is not None:
                    children.append((parent.genome, (parent.phenotype, parent.used, 0)))
                else:
                    children.append((mutated or genome, None))
        return children[:count]

    def cross(self, a: Individual, b: Individual):
        """Two children as ``(genome, mutation bound, parent if the genome is the parent's)``."""
        cfg, draws = self.config, self.draws
        if draws.random() >= cfg.crossover_probability:
            return [(a.genome, self._bound(a), a), (b.genome, self._bound(b), b)]
        if cfg.crossover == "subtree":
            return self._swap_subtrees(a, b)
        return _one_point(draws, a.genome, b.genome, self._bound(a), self._bound(b), cfg.crossover == "fixed_onepoint")

    def _swap_subtrees(self, a: Individual, b: Individual):
        """Subtree crossover (PonyGE2's ``subtree``) on the genomes: a rule both parents expand, drawn
        among those, then one expansion of it in each; the children swap those expansions' codons. Parents
        with no rule in common (one invalid, or wrapped) are copied."""
        sa, sb = self._subtrees(a), self._subtrees(b)
        common = sorted({r for r, _, _ in sa} & {r for r, _, _ in sb}) if sa and sb else []
        if not common:
            return [(a.genome, self._bound(a), a), (b.genome, self._bound(b), b)]
        rule = self.draws.choice(common)
        _, a0, a1 = self.draws.choice([t for t in sa if t[0] == rule])
        _, b0, b1 = self.draws.choice([t for t in sb if t[0] == rule])
        ga, gb = a.genome, b.genome
        return [(ga[:a0] + gb[b0:b1] + ga[a1:], a.used - (a1 - a0) + (b1 - b0), None),
                (gb[:b0] + ga[a0:a1] + gb[b1:], b.used - (b1 - b0) + (a1 - a0), None)]

    def _subtrees(self, ind: Individual) -> list[tuple[int, int, int]] | None:
        if ind.invalid:
            return None
        if ind.genome not in self.subtrees:
            self.subtrees[ind.genome] = self.mapper.subtrees(ind.genome)
        return self.subtrees[ind.genome]

    def _bound(self, ind: Individual) -> int:
        return min(ind.used, len(ind.genome)) if self.config.within_used else len(ind.genome)

    def mutate(self, genome: tuple[int, ...], bound: int) -> tuple[int, ...] | None:
        """Int-flip; ``None`` when no codon changed. Per codon, the gaps between flipped codons are drawn
        from the geometric distribution, so a generation costs one draw per flip, not one per codon."""
        cfg, draws = self.config, self.draws
        bound = min(bound, len(genome))
        if bound <= 0:
            return None
        if cfg.mutation == "int_flip_per_ind":
            sites = [draws.below(bound) for _ in range(cfg.mutation_events)]
        else:
            sites = _geometric_sites(draws, cfg.mutation_probability, bound)
        if not sites:
            return None
        out = list(genome)
        for i in sites:
            out[i] = draws.below(cfg.codon_size)
        return tuple(out)

    # ------------------------------------------------------------------ evaluation and replacement

    def evaluate(self, children) -> list[Individual]:
        """Map what changed, score each unique new valid phenotype once, and build the individuals."""
        mapped = [(g, m if m is not None else self.mapper.map(g)) for g, m in children]
        phenos = [m[0] for _, m in mapped if m[0] is not None]
        new = [p for p in dict.fromkeys(phenos) if p not in self.cache]
        self.cache.update(zip(new, self.score(new)))
        self.sizes.update([(p, _size(p, self.tree)) for p in new])
        self.evaluations += len(new)
        self.hits += len(phenos) - len(new)
        cache = self.cache
        return [_individual(g, p, used, cache[p] if p is not None else WORST) for g, (p, used, _) in mapped]

    def score(self, phenotypes: list[str]) -> list[float]:
        if self.executor is None or len(phenotypes) < 2:
            values = map(self.fitness, phenotypes)
        else:
            values = self.executor.map(self.fitness, phenotypes, chunksize=max(1, len(phenotypes) // 16))
        return [_finite_or_worst(v) for v in values]

    def generational(self, population: list[Individual]) -> list[Individual]:
        """elites ∪ (pop − elite children from tournament selection, crossover and mutation)"""
        elite = sorted(population, key=_key)[:self.config.elite]
        children = self.breed(population, len(population) - len(elite))
        if not self.cache:  # the futures were drawn anew (or nothing is scored yet): the elites are scored again
            elite = self.evaluate([(i.genome, None) for i in elite])
        if self.config.duplicates == "replace":
            children = self.distinct(children, {i.phenotype for i in elite})
        elif self.config.duplicates == "replace-seen":  # a tree of an earlier generation is a repeat too
            children = self.distinct(children, {*self.sizes, *(i.phenotype for i in elite)})
        return elite + self.evaluate(children)

    def distinct(self, children, seen: set) -> list[tuple[tuple[int, ...], tuple]]:
        """The children with each phenotype once (``seen``'s not again), invalids and repeats replaced by
        new random derivations, or the share ``neighbours`` of them by a new neighbour where one is found:
        a population that has converged keeps searching instead of re-scoring copies of its best."""
        kept, share, repeats = [], self.config.neighbours, 0
        for genome, mapping in children:
            mapping = mapping if mapping is not None else self.mapper.map(genome)
            if share and (mapping[0] is None or mapping[0] in seen):
                repeats += 1  # the share's repeats are spread evenly: the first, then every 1/share-th
                if math.ceil(repeats * share) > math.ceil((repeats - 1) * share):
                    genome, mapping = self.neighbour(genome, mapping, seen)
            if mapping[0] is not None and mapping[0] not in seen:
                seen.add(mapping[0])
                kept.append((genome, mapping))
        return kept + self.fresh(len(children) - len(kept), seen, self.draws.below(1 << 16),
                                 self.config.max_replace_depth)

    def neighbour(self, genome: tuple[int, ...], mapping: tuple, seen: set) -> tuple[tuple[int, ...], tuple]:
        """The first of ``NEIGHBOUR_TRIES`` mutants of ``genome``, each with one used codon drawn anew,
        that maps to a valid phenotype not in ``seen``; the genome itself if none does."""
        cfg, draws = self.config, self.draws
        bound = max(1, min(mapping[1], len(genome)))
        for _ in range(NEIGHBOUR_TRIES):
            i = draws.below(bound)
            mutant = genome[:i] + (draws.below(cfg.codon_size),) + genome[i + 1:]
            mapped = self.mapper.map(mutant)
            if mapped[0] is not None and mapped[0] not in seen:
                return mutant, mapped
        return genome, mapping

    def steady_state(self, population: list[Individual]) -> list[Individual]:
        """pop/2 times: breed two children, which replace the two worst individuals if they are better"""
        population = list(population)
        for _ in range(max(1, len(population) // 2)):
            population = sorted(population + self.evaluate(self.breed(population, 2)), key=_key)[:len(population)]
        return population

    def record(self, generation: int, population: list[Individual], clock: float) -> GenerationStats:
        evals, hits = self.evaluations, self.hits
        self.evaluations = self.hits = 0
        valid = [i for i in population if i.phenotype is not None]
        scores = [i.fitness for i in valid if i.fitness < WORST]
        best = min(population, key=_key)
        sizes = self.sizes
        return GenerationStats(
            generation, best.fitness, sum(scores) / len(scores) if scores else WORST,
            len(population) - len(valid), evals, hits,
            _mean([len(i.genome) for i in population]), _mean([i.used for i in population]),
            _mean([sizes[i.phenotype] for i in valid]), time.perf_counter() - clock, best.phenotype or "",
            len({i.phenotype for i in valid}))


def _redraws(fitness) -> bool:
    """Whether ``fitness`` scores in futures that each generation draws anew (:meth:`Fitness.draw
    <abte_dsl.world.fitness.Fitness.draw>`: a stochastic world scored in K > 1 futures)."""
    return getattr(fitness, "redraws", False)


def _size(phenotype: str, tree: bool) -> int:
    """A phenotype's size for the records: a tree's nodes (its opening tags), else its length."""
    return phenotype.count("<") - phenotype.count("</") if tree else len(phenotype)


def _key(ind: Individual) -> float:
    return ind.fitness


def _mean(values: list) -> float:
    return sum(values) / len(values) if values else 0.0


def _finite_or_worst(value) -> float:
    value = float(value)
    return WORST if math.isnan(value) else value


def _one_point(draws: Draws, ga: tuple[int, ...], gb: tuple[int, ...], ba: int, bb: int, fixed: bool) -> list:
    """One-point crossover of two genomes cut within their bounds ``ba`` and ``bb``, at one point each
    (variable) or at the same point (``fixed``): the children as :meth:`_Engine.cross` gives them."""
    if fixed:
        ca = cb = draws.between(1, max(1, min(ba, bb)))
    else:
        ca, cb = draws.between(1, max(1, ba)), draws.between(1, max(1, bb))
    return [(ga[:ca] + gb[cb:], ca + max(0, bb - cb), None), (gb[:cb] + ga[ca:], cb + max(0, ba - ca), None)]


def _tournament(draws: Draws, population: list[Individual], size: int) -> Individual:
    """``min(rng.choices(population, k=size), key=fitness)``, drawn one pick at a time (ties: the first)."""
    best = draws.pick(population)
    for _ in range(size - 1):
        rival = draws.pick(population)
        if rival.fitness < best.fitness:
            best = rival
    return best


def _geometric_sites(draws: Draws, p: float, bound: int) -> list[int]:
    """The codons below ``bound`` that a flip with probability ``p`` each picks, as gaps drawn from the
    geometric distribution."""
    if p <= 0:
        return []
    if p >= 1:
        return list(range(bound))
    scale, sites, i = 1 / math.log1p(-p), [], -1
    while True:
        i += 1 + int(math.log(1.0 - draws.random()) * scale)
        if i >= bound:
            return sites
        sites.append(i)


# ----------------------------------------------------------------------------------------------- records

def stats_csv(history: Sequence[GenerationStats]) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow([f.name for f in fields(GenerationStats)])
    writer.writerows([list(asdict(s).values()) for s in history])
    return out.getvalue()


def stats_json(history: Sequence[GenerationStats]) -> str:
    return json.dumps([{k: (None if v == WORST else v) for k, v in asdict(s).items()} for s in history], indent=2)


def write_stats(history: Sequence[GenerationStats], path: str | Path) -> None:
    """Per-generation records as CSV (``.csv``) or JSON (anything else), written atomically."""
    from ..atomic import write_text

    path = Path(path)
    write_text(path, stats_csv(history) if path.suffix.lower() == ".csv" else stats_json(history) + "\n")
