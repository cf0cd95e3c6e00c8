"""The baselines of the search itself: what the GE's operators add over drawing trees at random.

:func:`random_search` draws as many trees as Table 1's GE scores, (generations + 1) × population, the way
the initial population is drawn (ramped half-and-half over the grammar, each phenotype new to the run),
scores each once and keeps the best; :func:`generation_zero` is the GE's initial population alone, its
best kept; :func:`hand_written` searches nothing and scores the one tree it is given (the ``expert``
method's hand-written tree). Each takes what :func:`~abte_dsl.ge.evolution.evolve` takes and returns
its :class:`Run`, so the pipeline runs them in its place (``abte run --method random-search``,
``generation-0``, ``expert``).
"""

from __future__ import annotations

import random
import time
from dataclasses import replace

from .evolution import EvolutionConfig, Fitness, GenerationStats, Run, _Engine, _individual, _key, evolve
from .grammar import Grammar


def random_search(grammar: Grammar, fitness: Fitness, config: EvolutionConfig = EvolutionConfig(), *,
                  rng: random.Random | None = None, executor=None, progress=None, seeds=()) -> Run:
    """``config.generations + 1`` batches of ``config.population`` random trees; the best of them all."""
    engine = _RandomSearch(grammar, fitness, config, rng or random.Random(config.seed), executor)
    with engine.draws:
        return engine.run(progress, seeds)


def generation_zero(grammar: Grammar, fitness: Fitness, config: EvolutionConfig = EvolutionConfig(), *,
                    rng: random.Random | None = None, executor=None, progress=None, seeds=()) -> Run:
    """The GE's initial population alone (no generation bred), its best kept."""
    return evolve(grammar, fitness, replace(config, generations=0), rng=rng, executor=executor, progress=progress,
                  seeds=seeds)


def hand_written(grammar: Grammar, fitness: Fitness, config: EvolutionConfig = EvolutionConfig(), *,
                 rng: random.Random | None = None, executor=None, progress=None, seeds=(), phenotype: str) -> Run:
    """No search: the tree ``phenotype`` (one written by hand), scored once, as the run's one individual."""
    start = time.perf_counter()
    value = fitness(phenotype)
    best = _individual((), phenotype, 0, value)
    size = phenotype.count("<") - phenotype.count("</")
    stats = GenerationStats(0, value, value, 0, 1, 0, 0.0, 0.0, size, time.perf_counter() - start, phenotype, 1)
    if progress:
        progress(stats)
    return Run(best, (best,), (stats,))


class _RandomSearch(_Engine):
    def run(self, progress, seeds) -> Run:
        """best ← none; for each of generations + 1 batches: draw population trees as the initial
        population is (phenotypes new to the run), score them, best ← the best so far"""
        cfg, seen, best, history = self.config, set(), None, []
        for generation in range(cfg.generations + 1):
            clock = time.perf_counter()
            if generation == 0 or cfg.init == "random":
                drawn = self.initial(seeds if generation == 0 else ())
            else:
                drawn = self.fresh(cfg.population, seen, generation * cfg.population)
            seen.update(m[0] for _, m in drawn if m is not None)
            batch = self.evaluate(drawn)
            top = min(batch, key=_key)
            best = top if best is None or top.fitness < best.fitness else best
            stats = self.record(generation, batch, clock)
            history.append(replace(stats, best=best.fitness, best_phenotype=best.phenotype or ""))
            if progress:
                progress(history[-1])
        return Run(best, tuple(batch), tuple(history))
