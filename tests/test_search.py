"""The baselines of the search (abte_dsl.ge.search): random search with the GE's budget of trees, and the GE's
initial population alone; and the methods that run them in the GE's place."""

from __future__ import annotations

import random
from dataclasses import replace
from pathlib import Path

import pytest
from click.testing import CliRunner

import abte_dsl as abte
from abte_dsl.cli import main
from abte_dsl.ge.evolution import EvolutionConfig, evolve
from abte_dsl.ge.grammar import read_grammar
from abte_dsl.ge.search import generation_zero, random_search

ROOT = Path(__file__).resolve().parent.parent
PAPER = read_grammar(ROOT / "grammars" / "disaster_rescue.bnf")
SMALL = EvolutionConfig(population=20, generations=6, seed=3)


class Counting:
    """A fitness that records every phenotype it is asked for (size of the tree, smaller is better)."""

    def __init__(self):
        self.asked: list[str] = []

    def __call__(self, phenotype: str) -> float:
        self.asked.append(phenotype)
        return phenotype.count("<") - phenotype.count("</") + (0 if "<ExecuteSearch/>" in phenotype else 20)


def test_random_search_scores_the_ge_s_budget_of_distinct_trees_and_keeps_the_best():
    fitness = Counting()
    run = random_search(PAPER, fitness, SMALL, rng=random.Random(5))
    assert len(run.history) == SMALL.generations + 1
    assert len(fitness.asked) == len(set(fitness.asked)) == run.evaluations  # each tree scored once
    assert run.evaluations + run.cache_hits == SMALL.population * (SMALL.generations + 1)
    assert run.best.fitness == min(map(fitness, list(fitness.asked)))
    bests = [s.best for s in run.history]
    assert bests == sorted(bests, reverse=True) and bests[-1] == run.best.fitness
    assert run.history[-1].best_phenotype == run.best.phenotype


def test_random_search_draws_as_the_initial_population_does():
    """Its first batch is the GE's initial population, tree for tree."""
    ge, rs = Counting(), Counting()
    evolve(PAPER, ge, replace(SMALL, generations=0), rng=random.Random(9))
    random_search(PAPER, rs, replace(SMALL, generations=0), rng=random.Random(9))
    assert ge.asked == rs.asked


def test_the_search_baselines_are_seeded():
    runs = [[search(PAPER, Counting(), SMALL, rng=random.Random(seed)).best.phenotype for seed in (1, 1, 2)]
            for search in (random_search, generation_zero)]
    for same, again, other in runs:
        assert same == again


def test_generation_zero_is_the_initial_population_alone():
    fitness = Counting()
    run = generation_zero(PAPER, fitness, SMALL, rng=random.Random(4))
    assert len(run.history) == 1 and run.evaluations == len(fitness.asked) <= SMALL.population
    assert run.best.fitness == min(map(fitness, list(fitness.asked)))


@pytest.mark.parametrize("method", ["random-search", "generation-0"])
def test_the_search_baselines_run_as_methods(method, tmp_path):
    """ABTE with another search in the GE's place: the same auction, a tree per robot, the same outputs;
    one worker or two give the same trees."""
    scenario = abte.read_scenario(ROOT / "scenarios" / "tiny.xml")
    project = abte.read_project((str(ROOT / "trees" / "nodes.xml"),), str(ROOT / "trees" / "command.xml"))
    abte_run = abte.run(scenario, project, abte.RunOptions(abte.Method.ABTE))
    serial = abte.run(scenario, project, abte.RunOptions(method))
    parallel = abte.run(scenario, project, abte.RunOptions(method, workers=2))
    assert serial.method == method and serial.allocation == abte_run.allocation
    assert {r: e.phenotype for r, e in serial.evolved.items()} == {r: e.phenotype for r, e in parallel.evolved.items()}
    result = CliRunner().invoke(main, ["run", str(ROOT / "scenarios" / "tiny.xml"), "--method", method, "--no-images",
                                       "--out", str(tmp_path / "o")])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "o" / "evolution.csv").is_file()
