"""GE engine benchmark: Table 1 settings (population 100, 100 generations) on grammars/disaster_rescue.bnf.

The fitness is a toy behavior-tree score that costs about 30 µs, the shape of the real one (Eq. 14's
width² + depth², plus a penalty per required node the tree lacks) with a calibrated busy wait standing
in for the simulation. The baseline, measured in the same run, is the straightforward engine: the same
operators and the same random choices, but mapping through the plain derivation-tree builder and calling
the fitness for every valid individual of every generation (no cache, no reuse of unchanged genomes).
Target: the whole run under 0.3 s.

    python bench/ge.py [--grammar FILE] [--seed S] [--cost-us 30]
"""

from __future__ import annotations

import argparse
import math
import random
import re
import sys
import time
from pathlib import Path

from abte_dsl.ge.evolution import EvolutionConfig, Individual, _Engine, evolve
from abte_dsl.ge.grammar import read_grammar
from abte_dsl.ge.mapping import Mapper, derive, sample_genomes

TAG = re.compile(r"<(/?)(\w+)(/?)>")
REQUIRED = ("GetTasks", "MoveToTask", "ExecuteExcavation", "ExecuteSearch")
COST_S = 30e-6


def toy_fitness(phenotype: str) -> float:
    """width² + depth² + 10 per missing required node, after ~30 µs of busy work (a stand-in simulation)."""
    end = time.perf_counter() + COST_S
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
    return max(per_level.values()) ** 2 + depth ** 2 + 10 * sum(n not in names for n in REQUIRED)


class NaiveEngine(_Engine):
    """The baseline: the same loop, evaluating every individual through the derivation-tree mapper."""

    def evaluate(self, children):
        out = []
        for genome, _ in children:
            tree = derive(self.mapper.grammar, genome, self.config.limits)
            phenotype = tree.phenotype() if tree else None
            used = tree.codons() if tree else len(genome)
            fitness = self.fitness(phenotype) if phenotype is not None else math.inf
            self.evaluations += phenotype is not None
            out.append(Individual(tuple(genome), phenotype, used, fitness))
        return out


def maps_per_second(mapper: Mapper, genomes, plain: bool) -> float:
    start = time.perf_counter()
    for g in genomes:
        if plain:
            tree = derive(mapper.grammar, g, mapper.limits)
            tree and tree.phenotype()
        else:
            mapper.map(g)
    return len(genomes) / (time.perf_counter() - start)


def timed_run(engine_run):
    start = time.perf_counter()
    run = engine_run()
    return run, time.perf_counter() - start


def main(argv=None) -> int:
    global COST_S
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grammar", default=str(Path(__file__).resolve().parent.parent / "grammars" / "disaster_rescue.bnf"))
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--cost-us", type=float, default=30.0)
    args = parser.parse_args(argv)
    COST_S = args.cost_us * 1e-6
    grammar = read_grammar(args.grammar)
    config = EvolutionConfig(seed=args.seed)

    cost = timeit_fitness()
    fast, fast_s = timed_run(lambda: evolve(grammar, toy_fitness, config))
    naive_engine = NaiveEngine(grammar, toy_fitness, config, random.Random(config.seed), None)
    naive, naive_s = timed_run(lambda: naive_engine.run(None, ()))

    mapper = Mapper(grammar, config.limits)
    evolved = [ind.genome for ind in fast.population] * 20
    grown = sample_genomes(grammar, 2000, random.Random(0), config.limits)
    maps = {name: (maps_per_second(mapper, gs, False), maps_per_second(mapper, gs, True))
            for name, gs in (("evolved", evolved), ("grown", grown))}

    print(f"grammar            {args.grammar}")
    print(f"settings           population {config.population}, generations {config.generations}, seed {config.seed}")
    print(f"fitness cost       {cost * 1e6:.1f} us per evaluation")
    print(f"{'':18} {'engine':>12} {'baseline':>12} {'ratio':>8}")
    print(f"{'wall time (s)':18} {fast_s:12.3f} {naive_s:12.3f} {naive_s / fast_s:7.1f}x")
    print(f"{'fitness calls':18} {fast.evaluations:12d} {naive.evaluations:12d} {naive.evaluations / max(1, fast.evaluations):7.1f}x")
    print(f"{'cache hits':18} {fast.cache_hits:12d} {0:12d}")
    for name, (fast_maps, plain_maps) in maps.items():
        label = f"maps/s ({name})"
        print(f"{label:18} {fast_maps:12.0f} {plain_maps:12.0f} {fast_maps / plain_maps:7.1f}x")
    print("                   (evolved: the final population; grown: ramped derivations of depth 5..17)")
    print(f"{'best fitness':18} {fast.best.fitness:12.1f} {naive.best.fitness:12.1f}")
    print(f"best phenotype     {fast.best.phenotype}")
    same = fast.best.phenotype == naive.best.phenotype and fast.best.fitness == naive.best.fitness
    print(f"same best as baseline: {same}")
    print(f"target 0.3 s: {'met' if fast_s < 0.3 else 'MISSED'} ({fast_s:.3f} s)")
    return 0


def timeit_fitness(samples: int = 2000) -> float:
    text = "<Sequence><GetTasks/><MoveToTask/><ExecuteSearch/></Sequence>"
    start = time.perf_counter()
    for _ in range(samples):
        toy_fitness(text)
    return (time.perf_counter() - start) / samples


if __name__ == "__main__":
    sys.exit(main())
