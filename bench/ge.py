"""GE engine benchmark: the engine's own time (everything but the fitness) in a Table 1 run on
grammars/disaster_rescue.bnf, against the straightforward engine measured in the same run.

The run is the engine as ``abte run`` runs it: population 100, 100 generations, sensible initialisation
ramped to derivation depth 17, repeated phenotypes replaced by fresh derivations. The fitness is a toy
behavior-tree score that costs about 30 us (Eq. 14's width^2 + depth^2 plus a penalty per required node
the tree lacks, after a calibrated busy wait standing in for the simulation); the time it takes is
measured and taken off, which leaves the engine's own time.

The baseline is the straightforward engine, as the engine was written before it was made fast: it grows
derivations as trees of node objects, filtering and sorting the fitting alternatives at every node, maps
every genome with a recursive mapper, and draws through ``random.Random``'s methods. It makes the same
random draws in the same order, so both runs must give the same individuals; the benchmark checks that
(every generation's record and the final population) before it prints a ratio. Target: the engine's own
time at most 0.1 s per run, about 10 us per individual.

    python bench/ge.py [--grammar FILE] [--seed S] [--cost-us 30] [--repeat 3]
"""

from __future__ import annotations

import argparse
import random
import re
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

from abte_dsl.ge.draws import Draws
from abte_dsl.ge.evolution import EvolutionConfig, _Engine, _geometric_sites
from abte_dsl.ge.grammar import MAX_DERIVATION_DEPTH, Grammar, read_grammar, terminal_levels
from abte_dsl.ge.mapping import Limits, Mapper, Tables, encode, grow_derivation, merged

TAG = re.compile(r"<(/?)(\w+)(/?)>")
REQUIRED = ("GetTasks", "MoveToTask", "ExecuteExcavation", "ExecuteSearch")
TARGET_S = 0.1


class ToyFitness:
    """width^2 + depth^2 + 10 per missing required node, after ``cost`` seconds of busy work; ``spent`` is
    the CPU time its calls took."""

    def __init__(self, cost: float):
        self.cost, self.spent = cost, 0.0

    def __call__(self, phenotype: str) -> float:
        start = time.process_time()
        end = time.perf_counter() + self.cost
        level, depth, per_level, names = 0, 0, {}, set()
        for closing, name, empty in TAG.findall(phenotype):
            if closing:
                level -= 1
                continue
            names.add(name)
            per_level[level] = per_level.get(level, 0) + 1
            depth = max(depth, level + 1)
            level += not empty
        while time.perf_counter() < end:
            pass
        self.spent += time.process_time() - start
        return max(per_level.values()) ** 2 + depth ** 2 + 10 * sum(n not in names for n in REQUIRED)


# ------------------------------------------------------------------------------ the straightforward engine

class _Invalid(Exception):
    pass


def plain_map(grammar: Grammar, genome, limits: Limits) -> tuple[str | None, int, int]:
    """The mapping written plainly (recursive, one check per symbol): ``(phenotype or None, used, depth)``."""
    state = {"i": 0, "wraps": 0, "level": 0, "top": 0}
    out: list[str] = []

    def codon() -> int:
        if state["i"] == len(genome):
            if state["wraps"] == limits.max_wraps or not genome:
                raise _Invalid
            state["i"], state["wraps"] = 0, state["wraps"] + 1
        state["i"] += 1
        return genome[state["i"] - 1]

    def terminal(text: str) -> None:
        out.append(text)
        net, peak, _ = terminal_levels(text)
        if state["level"] + peak > state["top"]:
            state["top"] = state["level"] + peak
            if state["top"] > limits.max_tree_depth:
                raise _Invalid
        state["level"] += net

    def expand(name: str, depth: int) -> None:
        if depth >= limits.max_derivation_depth:
            raise _Invalid
        alts = grammar.rule(name).alternatives
        for s in merged(alts[0 if len(alts) == 1 else codon() % len(alts)]):
            expand(s.text, depth + 1) if not isinstance(s, str) else terminal(s)

    try:
        expand(grammar.start, 0)
    except _Invalid:
        return None, state["i"] + state["wraps"] * len(genome), state["top"]
    return "".join(out), state["i"] + state["wraps"] * len(genome), state["top"]


@dataclass
class _Node:
    rule: int
    depth: int
    level: int
    choice: int = -1
    children: list | None = None


def plain_grow(tables: Tables, rng: random.Random, target: int, limits: Limits, method: str) -> list | None:
    """Sensible initialisation's grow and full, written plainly: a tree of nodes, the fitting alternatives
    filtered and sorted at each one, then read in mapping order."""
    root = _Node(tables.start, 1, 0)
    frontier = [root]
    while frontier:
        node = frontier.pop()
        r = node.rule
        fits = sorted((k for k in range(tables.counts[r])
                       if node.depth - 1 + tables.alt_depth[r][k] <= min(target, limits.max_derivation_depth)
                       and node.level + tables.alt_peak[r][k] <= limits.max_tree_depth),
                      key=lambda k: (tables.alt_depth[r][k], tables.alt_peak[r][k]))
        if not fits:
            return None
        deep = [k for k in fits if tables.recursive[r][k]] if method == "full" else []
        node.choice = rng.choice(deep or fits)
        node.children = [_Node(c, node.depth + 1, node.level + off)
                         for c, off in zip(tables.alt_symbols[r][node.choice], tables.offsets[r][node.choice])
                         if c < tables.rules]
        frontier.extend(reversed(node.children))
    out, stack = [], [root]
    while stack:
        node = stack.pop()
        if tables.counts[node.rule] > 1:
            out.append((node.choice, tables.counts[node.rule]))
        stack.extend(reversed(node.children))
    return out


def plain_encode(choices, rng: random.Random, codon_size: int, tail: float) -> list[int]:
    genome = [c + n * rng.randrange(max(1, codon_size // n)) for c, n in choices]
    return genome + [rng.randrange(codon_size) for _ in range(int(len(genome) * tail))]


class _PlainMapper:
    def __init__(self, grammar: Grammar, limits: Limits):
        self.grammar, self.limits, self.tables = grammar, limits, Mapper(grammar, limits).tables

    def map(self, genome):
        return plain_map(self.grammar, genome, self.limits)


class PlainEngine(_Engine):
    """The same loop with the straightforward parts (for the engine's defaults: sensible initialisation,
    variable one-point crossover, per-codon int flip)."""

    def __init__(self, grammar, fitness, config, rng, executor):
        super().__init__(grammar, fitness, config, rng, executor)
        self.mapper = _PlainMapper(grammar, config.limits)

    def fresh(self, count, seen, offset=0, deepest=MAX_DERIVATION_DEPTH):
        cfg, tables = self.config, self.mapper.tables
        low = int(self.mapper.grammar.min_depth[self.mapper.grammar.start])
        depths = list(range(low, max(low, min(cfg.max_init_depth, cfg.max_derivation_depth, deepest)) + 1))
        out = []
        for i in range(offset, offset + count):
            for attempt in range(50):
                choices = plain_grow(tables, self.rng, depths[(i // 2) % len(depths)], cfg.limits, ("grow", "full")[i % 2])
                if choices is None:
                    continue
                genome = tuple(plain_encode(choices, self.rng, cfg.codon_size, cfg.tail))
                mapped = self.mapper.map(genome)
                if mapped[0] is not None and (mapped[0] not in seen or attempt == 49):
                    break
            seen.add(mapped[0])
            out.append((genome, mapped))
        return out

    def select(self, population):
        return min(self.rng.choices(population, k=self.config.tournament_size), key=lambda i: i.fitness)

    def cross(self, a, b):
        cfg, rng = self.config, self.rng
        if rng.random() >= cfg.crossover_probability:
            return [(a.genome, self._bound(a), a), (b.genome, self._bound(b), b)]
        ba, bb = self._bound(a), self._bound(b)
        ca, cb = rng.randint(1, max(1, ba)), rng.randint(1, max(1, bb))
        return [(a.genome[:ca] + b.genome[cb:], ca + max(0, bb - cb), None),
                (b.genome[:cb] + a.genome[ca:], cb + max(0, ba - ca), None)]

    def mutate(self, genome, bound):
        bound = min(bound, len(genome))
        sites = _geometric_sites(Draws(self.rng), self.config.mutation_probability, bound) if bound > 0 else []
        if not sites:
            return None
        out = list(genome)
        for i in sites:
            out[i] = self.rng.randrange(self.config.codon_size)
        return tuple(out)


# --------------------------------------------------------------------------------------------- measuring

def measure(engine_class, grammar: Grammar, config: EvolutionConfig, cost: float, repeat: int):
    """The fastest of ``repeat`` runs: ``(run, total CPU s, fitness CPU s)``."""
    best = None
    for _ in range(repeat):
        fitness = ToyFitness(cost)
        engine = engine_class(grammar, fitness, config, random.Random(config.seed), None)
        start = time.process_time()
        run = engine.run(None, ())
        total = time.process_time() - start
        if best is None or total - fitness.spent < best[1] - best[2]:
            best = (run, total, fitness.spent)
    return best


def same_individuals(a, b) -> bool:
    records = [[replace(s, seconds=0.0) for s in r.history] for r in (a, b)]
    return records[0] == records[1] and a.population == b.population


def parts(grammar: Grammar, config: EvolutionConfig, run, repeat: int) -> list[tuple[str, float, float, bool]]:
    """Per-part costs in us, ``(part, engine, baseline, same results)``: growing and encoding one fresh
    derivation (the baseline maps it too, the engine has its phenotype from growing), and mapping a
    genome of the final population."""
    mapper, plain = Mapper(grammar, config.limits), _PlainMapper(grammar, config.limits)
    targets = [(t, ("grow", "full")[t % 2]) for t in range(5, 18)] * 40
    genomes = [ind.genome for ind in run.population] * 20

    def fast_grow():
        rng = random.Random(1)
        return [(g, tuple(encode(g[0], rng, config.codon_size, config.tail)), g[1]) for g in
                (grow_derivation(mapper.tables, rng, t, config.limits, m) for t, m in targets)]

    def plain_grow_map():
        rng = random.Random(1)
        out = []
        for t, m in targets:
            choices = plain_grow(plain.tables, rng, t, config.limits, m)
            genome = tuple(plain_encode(choices, rng, config.codon_size, config.tail))
            out.append(((choices, plain.map(genome)[0]), genome, plain.map(genome)[0]))
        return out

    rows = []
    for name, fast, slow, n in (("grow a derivation", fast_grow, plain_grow_map, len(targets)),
                                ("map a genome", lambda: [mapper.map(g) for g in genomes],
                                 lambda: [plain.map(g) for g in genomes], len(genomes))):
        (a, ta), (b, tb) = timed(fast, repeat), timed(slow, repeat)
        rows.append((name, ta / n * 1e6, tb / n * 1e6, a == b))
    return rows


def timed(work, repeat: int):
    best = None
    for _ in range(repeat):
        start = time.process_time()
        result = work()
        took = time.process_time() - start
        best = (result, took) if best is None or took < best[1] else best
    return best


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grammar", default=str(Path(__file__).resolve().parent.parent / "grammars" / "disaster_rescue.bnf"))
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--cost-us", type=float, default=30.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    grammar, config = read_grammar(args.grammar), EvolutionConfig(seed=args.seed)

    fast, fast_s, fast_fit = measure(_Engine, grammar, config, args.cost_us * 1e-6, args.repeat)
    slow, slow_s, slow_fit = measure(PlainEngine, grammar, config, args.cost_us * 1e-6, args.repeat)
    same = same_individuals(fast, slow)
    individuals = config.population * (config.generations + 1)
    own, plain_own = fast_s - fast_fit, slow_s - slow_fit

    print(f"grammar            {args.grammar}")
    print(f"settings           population {config.population}, generations {config.generations}, "
          f"init {config.init} to depth {config.max_init_depth}, duplicates {config.duplicates}, seed {config.seed}")
    print(f"fitness            {args.cost_us:.0f} us per call; {fast.evaluations} calls, "
          f"{fast.cache_hits} cache hits; {individuals} individuals")
    print(f"same individuals as the baseline (every generation's record, the final population): {same}")
    print(f"{'CPU time':30} {'engine':>10} {'baseline':>10} {'ratio':>8}")
    rows = [("whole run (s)", fast_s, slow_s), ("fitness (s)", fast_fit, slow_fit),
            ("engine's own (s)", own, plain_own),
            ("engine's own per individual (us)", own / individuals * 1e6, plain_own / individuals * 1e6)]
    for name, a, b in rows:
        ratio = f"{b / a:7.1f}x" if same and a > 0 else "     n/a"
        print(f"{name:30} {a:10.3f} {b:10.3f} {ratio}")
    for name, a, b, agree in parts(grammar, config, fast, args.repeat):
        label = f"{name} (us)"
        print(f"{label:30} {a:10.1f} {b:10.1f} {f'{b / a:7.1f}x' if agree else ' differ!'}")
    print(f"target: engine's own time <= {TARGET_S} s per run: {'met' if own <= TARGET_S else 'MISSED'} ({own:.3f} s)")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
