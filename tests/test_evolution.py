"""The GE engine on toy problems: it improves, it is reproducible, and it spends fitness calls carefully."""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
import random
from concurrent.futures import ProcessPoolExecutor
from dataclasses import FrozenInstanceError, replace
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from abte_dsl.errors import AbteError
from abte_dsl.ge.draws import Draws
from abte_dsl.ge.evolution import (EvolutionConfig, Individual, _Engine, _individual, _tournament, evolve, stats_csv,
                                   stats_json, write_stats)
from abte_dsl.ge.grammar import read_grammar
from abte_dsl.ge.mapping import Mapper, derive
from abte_dsl.ge.recogniser import recogniser

ROOT = Path(__file__).resolve().parent.parent
NUMBER = read_grammar(ROOT / "tests" / "grammars" / "number.bnf")
STRING = read_grammar(ROOT / "tests" / "grammars" / "string_match.bnf")
PAPER = read_grammar(ROOT / "grammars" / "disaster_rescue.bnf")
SMALL = EvolutionConfig(population=30, generations=15, seed=3)


def distance_to_4242(phenotype: str) -> float:
    return abs(int(phenotype) - 4242)


def distance_to_hello(phenotype: str) -> float:
    target = "hello"
    return sum(a != b for a, b in zip(phenotype, target)) + abs(len(phenotype) - len(target))


def tree_shape(phenotype: str) -> float:
    """Eq. 14's size term with a penalty for trees that never execute a search."""
    nodes = phenotype.count("<") - phenotype.count("</")
    return nodes + (0 if "<ExecuteSearch/>" in phenotype else 20)


def comparable(run):
    return [replace(s, seconds=0.0) for s in run.history], run.population


@pytest.mark.parametrize("grammar, fitness, target", [
    (NUMBER, distance_to_4242, 4242),
    (STRING, distance_to_hello, "hello"),
])
def test_evolution_improves_on_toy_problems(grammar, fitness, target):
    """Over five seeds (one seed's run may stall: string match stops at 2 on some), every run improves,
    elitism keeps the best, and the runs end at most half as far from the target as they start."""
    runs = [evolve(grammar, fitness, EvolutionConfig(population=60, generations=40, seed=seed)) for seed in range(1, 6)]
    for run in runs:
        assert run.history[-1].best < run.history[0].best
        assert [s.best for s in run.history] == sorted((s.best for s in run.history), reverse=True)
    assert sum(r.history[-1].best for r in runs) <= sum(r.history[0].best for r in runs) / 2


def test_evolution_finds_a_small_tree_with_the_required_action():
    run = evolve(PAPER, tree_shape, EvolutionConfig(population=50, generations=25, seed=2))
    assert run.best.fitness == 2 and run.best.phenotype == "<Sequence><ExecuteSearch/></Sequence>"


@settings(max_examples=8)
@given(seed=st.integers(0, 2**32 - 1))
def test_same_seed_same_run(seed):
    config = replace(SMALL, seed=seed, generations=5)
    assert comparable(evolve(PAPER, tree_shape, config)) == comparable(evolve(PAPER, tree_shape, config))


def test_an_explicit_rng_is_the_seed():
    assert comparable(evolve(NUMBER, distance_to_4242, SMALL, rng=random.Random(SMALL.seed))) == \
        comparable(evolve(NUMBER, distance_to_4242, SMALL))
    assert comparable(evolve(NUMBER, distance_to_4242, replace(SMALL, seed=4))) != \
        comparable(evolve(NUMBER, distance_to_4242, SMALL))


def test_serial_and_process_executor_give_the_same_run():
    with ProcessPoolExecutor(max_workers=2) as pool:
        parallel = evolve(PAPER, tree_shape, SMALL, executor=pool)
    assert comparable(parallel) == comparable(evolve(PAPER, tree_shape, SMALL))


class Recorder:
    def __init__(self, fitness):
        self.fitness, self.calls = fitness, []

    def __call__(self, phenotype):
        assert phenotype is not None
        self.calls.append(phenotype)
        return self.fitness(phenotype)


@pytest.mark.parametrize("init", ["sensible", "pi_grow", "random"])
def test_each_phenotype_is_evaluated_once_and_invalids_never(init):
    record = Recorder(tree_shape)
    run = evolve(PAPER, record, replace(SMALL, init=init))
    assert len(record.calls) == len(set(record.calls)) == run.evaluations
    valid = sum(SMALL.population - s.invalids for s in run.history)
    assert run.evaluations + run.cache_hits == valid - SMALL.elite * SMALL.generations  # elites carry their score
    assert all(ind.fitness == math.inf for ind in run.population if ind.invalid)


def test_random_initialisation_has_invalids_and_sensible_has_none():
    random_run = evolve(PAPER, tree_shape, replace(SMALL, init="random", generations=0, genome_length=8))
    sensible = evolve(PAPER, tree_shape, replace(SMALL, generations=0))
    assert random_run.history[0].invalids > 0 and sensible.history[0].invalids == 0
    assert len({i.phenotype for i in sensible.population}) == SMALL.population  # unique phenotypes


@pytest.mark.parametrize("options", [
    {"crossover": "fixed_onepoint"},
    {"mutation": "int_flip_per_ind", "mutation_events": 2},
    {"replacement": "steady_state"},
    {"within_used": False, "max_wraps": 2},
    {"init": "pi_grow", "elite": 0, "tournament_size": 4},
])
def test_every_operator_choice_runs_and_keeps_the_bounds(options, palette):
    from abte_dsl.bt import xml as btxml

    config = replace(SMALL, **options)
    run = evolve(PAPER, tree_shape, config)
    recog = recogniser(PAPER)
    for ind in run.population:
        if not ind.invalid:
            assert recog.accepts(ind.phenotype)
            assert btxml.parse_fragment(ind.phenotype, palette).depth() <= config.max_tree_depth
            assert Mapper(PAPER, config.limits).phenotype(ind.genome) == ind.phenotype
    assert run.history[-1].best <= run.history[0].best


def test_seeds_enter_the_initial_population():
    reference = recogniser(PAPER).genome("<Sequence><ExecuteSearch/></Sequence>")
    run = evolve(PAPER, tree_shape, replace(SMALL, generations=0), seeds=[reference])
    assert run.best.phenotype == "<Sequence><ExecuteSearch/></Sequence>" and run.best.fitness == 2


def test_progress_and_records(tmp_path: Path):
    seen = []
    run = evolve(NUMBER, distance_to_4242, SMALL, progress=seen.append)
    assert [s.generation for s in seen] == list(range(SMALL.generations + 1)) and tuple(seen) == run.history
    write_stats(run.history, tmp_path / "stats.csv")
    write_stats(run.history, tmp_path / "stats.json")
    rows = list(csv.DictReader((tmp_path / "stats.csv").open()))
    assert len(rows) == SMALL.generations + 1 and float(rows[-1]["best"]) == run.history[-1].best
    assert json.loads((tmp_path / "stats.json").read_text())[-1]["best_phenotype"] == run.best.phenotype
    assert stats_csv(run.history).splitlines()[0].startswith("generation,best,mean,invalids,evaluations,cache_hits")
    assert json.loads(stats_json(run.history))[0]["generation"] == 0


def test_nan_fitness_is_the_worst():
    run = evolve(NUMBER, lambda p: math.nan if p.startswith("9") else float(len(p)), replace(SMALL, generations=3))
    assert all(i.fitness == math.inf for i in run.population if i.phenotype and i.phenotype.startswith("9"))


@pytest.mark.parametrize("options, message", [
    ({"init": "ramped"}, "unknown init 'ramped'"),
    ({"crossover": "two_point"}, "unknown crossover"),
    ({"population": 1}, "population must be at least 2"),
    ({"elite": 100}, "elite below the population"),
])
def test_bad_configuration_is_an_abte_error(options, message):
    with pytest.raises(AbteError, match=message):
        EvolutionConfig(**options)


def test_table_1_defaults():
    c = EvolutionConfig()
    assert (c.population, c.generations, c.max_tree_depth, c.crossover, c.crossover_probability,
            c.mutation, c.mutation_probability, c.max_derivation_depth, c.init) == \
        (100, 100, 7, "variable_onepoint", 0.75, "int_flip_per_codon", 0.01, 17, "sensible")
    assert Individual((1,), None, 1).invalid


def test_the_engines_individuals_are_the_dataclasss():
    built = _individual((1, 2), "<A/>", 2, 3.5)
    assert built == Individual((1, 2), "<A/>", 2, 3.5) and hash(built) == hash(Individual((1, 2), "<A/>", 2, 3.5))
    with pytest.raises(FrozenInstanceError):
        built.fitness = 1.0


def test_duplicates_replace_keeps_every_generation_distinct():
    keep = evolve(PAPER, tree_shape, replace(SMALL, duplicates="keep"))
    distinct = evolve(PAPER, tree_shape, SMALL)
    assert all(s.unique == SMALL.population and s.invalids == 0 for s in distinct.history)
    assert keep.history[-1].unique < SMALL.population / 2  # without it the population collapses
    assert stats_csv(distinct.history).splitlines()[0].endswith(",best_phenotype,unique")
    with pytest.raises(AbteError, match="unknown duplicates 'drop'"):
        EvolutionConfig(duplicates="drop")


def test_a_neighbour_is_the_repeat_with_one_used_codon_drawn_anew():
    engine = _Engine(PAPER, tree_shape, replace(SMALL, neighbours=1), random.Random(1), None)
    (genome, mapping), = engine.fresh(1, set(), 0, 12)
    seen = {mapping[0]}
    mutant, mapped = engine.neighbour(genome, mapping, seen)
    changed = [i for i, (a, b) in enumerate(zip(genome, mutant)) if a != b]
    assert len(mutant) == len(genome) and len(changed) == 1 and changed[0] < mapping[1]
    assert mapped == engine.mapper.map(mutant) and mapped[0] is not None and mapped[0] not in seen

    class Everything(set):
        def __contains__(self, item):
            return True

    assert engine.neighbour(genome, mapping, Everything()) == (genome, mapping)  # none new: the repeat itself


@pytest.mark.parametrize("share, replaced", [(1, [1, 2, 3, 4]), (0.5, [1, 3]), (0.25, [1]), (0, [])])
def test_neighbours_replace_their_share_of_the_repeats_spread_evenly(share, replaced):
    engine = _Engine(PAPER, tree_shape, replace(SMALL, neighbours=share), random.Random(1), None)
    grown = engine.fresh(1, set(), 0, 12)
    kept = engine.distinct(grown * 5, set())  # the first is new, the four after it repeats
    (genome, _), = grown

    def neighbour(other):  # one codon drawn anew; a new derivation is another genome altogether
        return len(other) == len(genome) and sum(a != b for a, b in zip(genome, other)) == 1

    assert sum(neighbour(g) for g, _ in kept) == len(replaced) and len(kept) == 5
    assert len({m[0] for _, m in kept}) == 5


def test_neighbours_keep_every_generation_distinct_and_find_what_new_derivations_miss():
    """String match, Table 1 at 50 generations, seeds 1-6: with every repeat replaced by a neighbour the
    runs reach 'hello' on 4 seeds and end 2 letters off in all; with new derivations alone on 1 seed,
    6 letters off (docs/evolution.md §7 has the same over 50 seeds with the full budget)."""
    runs = {share: [evolve(STRING, distance_to_hello, EvolutionConfig(generations=50, neighbours=share, seed=s))
                    for s in range(1, 7)] for share in (0, 1)}
    assert all(s.unique == 100 for s in runs[1][0].history[1:])
    solved = {share: sum(r.best.fitness == 0 for r in rs) for share, rs in runs.items()}
    off = {share: sum(r.best.fitness for r in rs) for share, rs in runs.items()}
    assert solved[1] >= 3 and solved[0] <= 1 and off[1] < off[0]


def test_neighbours_must_be_a_share_and_need_repeats_replaced():
    assert EvolutionConfig().neighbours == 0  # the default replaces every repeat by a new derivation
    with pytest.raises(AbteError, match="neighbours must be between 0 and 1, got 1.5"):
        EvolutionConfig(neighbours=1.5)
    with pytest.raises(AbteError, match="neighbours needs duplicates 'replace'") as err:
        EvolutionConfig(neighbours=0.5, duplicates="keep")
    assert "no repeat is replaced" in err.value.hint


def test_subtree_crossover_swaps_one_expansion_of_a_rule_between_the_parents():
    engine = _Engine(PAPER, tree_shape, replace(SMALL, crossover="subtree"), random.Random(2), None)
    parents = [Individual(g, m[0], m[1]) for g, m in engine.fresh(20, set(), 0, 12)]
    swapped = 0
    for a, b in itertools.pairwise(parents):
        (c, bound_c, _), (d, _, _) = engine._swap_subtrees(a, b)
        sa, sb = engine.mapper.subtrees(a.genome), engine.mapper.subtrees(b.genome)
        swaps = [(x, y) for x in sa for y in sb if x[0] == y[0]
                 and c == a.genome[:x[1]] + b.genome[y[1]:y[2]] + a.genome[x[2]:]
                 and d == b.genome[:y[1]] + a.genome[x[1]:x[2]] + b.genome[y[2]:]]
        assert swaps, "each child is one parent with one of its subtrees replaced by the other's"
        (rule, a0, _), (_, b0, b1) = swaps[0]
        if engine.mapper.map(c)[0] is not None:  # the swapped codons are read as that rule's subtree
            assert (rule, a0, a0 + b1 - b0) in engine.mapper.subtrees(c) and engine.mapper.map(c)[1] == bound_c
        swapped += c != a.genome
    assert swapped >= 15


def test_repeats_are_replaced_from_the_ramp_up_to_max_replace_depth():
    """The ramp the replacing derivations are drawn over stops at ``max_replace_depth``; the initial
    population's still reaches ``max_init_depth``."""
    engine = _Engine(PAPER, tree_shape, replace(SMALL, max_replace_depth=9), random.Random(1), None)
    depth = lambda grown: max(derive(PAPER, genome).depth() for genome, _ in grown)  # noqa: E731
    assert depth(engine.fresh(60, set(), 0, engine.config.max_replace_depth)) <= 9 < depth(engine.fresh(60, set()))
    invalid = [((0,), (None, 1, 0))] * 60  # invalid children, each replaced by a new derivation
    assert depth(engine.distinct(invalid, set())) <= 9
    deeper = _Engine(PAPER, tree_shape, replace(SMALL, max_replace_depth=17), random.Random(1), None)
    assert depth(deeper.distinct(invalid, set())) > 9


def test_replacing_repeats_grows_where_full_cannot_fit():
    """A grammar whose every recursive alternative splits in two (Koza's quartic) passes the node bound
    long before a full derivation reaches depth 17, so a repeat replaced at that depth is grown instead.
    Without the fallback the run stopped with "no derivation fits depth 17" on 7 of seeds 1-10."""
    quartic = read_grammar(ROOT / "tests" / "grammars" / "quartic.bnf")
    for seed in (1, 2):
        run = evolve(quartic, len, EvolutionConfig(generations=30, seed=seed))
        assert len(run.history) == 31


# ------------------------------------------------------------------------- the paper's grammar, for real
# The allocation of scenarios/disaster_rescue.xml and of paper_tasks.xml at 120 tasks, as the auction
# gives it (it does not depend on the GE). R2-3's five Communication tasks begin behind an obstacle, so
# only a tree that detours executes anything; R3-1 holds one Excavation task and nine Transportation ones.
# The engine before the fix (initialisation ramp to derivation depth 10, repeated phenotypes kept) found
# neither within this budget on these seeds: it collapsed onto <Sequence><GetTasks/></Sequence> and
# <Sequence><GetTasks/><MoveToTask/><ExecuteExcavation/></Sequence>.
HARD_ROBOTS = {
    "walled": ("disaster_rescue.xml", {}, "R2-3", ("T10", "T17", "T22", "T38", "T54")),
    "mixed": ("paper_tasks.xml", {"tasks": 120}, "R3-1",
              ("T104", "T2", "T14", "T22", "T44", "T47", "T61", "T68", "T87", "T118")),
}
BUDGET = EvolutionConfig(generations=20)  # Table 1 but 20 generations, so that each test takes about a second
BEFORE = replace(BUDGET, max_init_depth=10, duplicates="keep")


def hard_fitness(case: str):
    from abte_dsl.world.fitness import Fitness
    from abte_dsl.world.scenario import read_scenario

    name, overrides, robot, tasks = HARD_ROBOTS[case]
    return Fitness(read_scenario(ROOT / "scenarios" / name, **overrides), robot, tasks), len(tasks)


@pytest.mark.parametrize("seed", [2, 3, 4])
@pytest.mark.parametrize("case", sorted(HARD_ROBOTS))
def test_paper_grammar_evolves_a_tree_that_executes_every_task(case, seed):
    fitness, tasks = hard_fitness(case)
    run = evolve(PAPER, fitness, BUDGET, rng=random.Random(seed))
    assert fitness.evaluate_phenotype(run.best.phenotype).finished == tasks


@pytest.mark.parametrize("case", sorted(HARD_ROBOTS))
def test_the_engine_before_the_fix_misses_tasks_there(case):
    fitness, tasks = hard_fitness(case)
    missed = [fitness.evaluate_phenotype(evolve(PAPER, fitness, BEFORE, rng=random.Random(s)).best.phenotype).finished
              < tasks for s in (2, 3, 4)]
    assert all(missed)


def test_docs_evolution_example_runs_and_prints_what_it_says(monkeypatch, capsys):
    import re

    (example,) = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "evolution.md").read_text(), re.S)
    monkeypatch.chdir(ROOT)
    exec(compile(example, "docs/evolution.md", "exec"), {})
    shown = [line[2:] for line in example.splitlines() if line.startswith("# ")]
    assert capsys.readouterr().out.split() == shown


@pytest.mark.parametrize("size", [1, 2, 3, 7])
def test_the_tournament_picks_what_the_generators_choices_would(size):
    """The first of the fittest among ``size`` picks, as ``min(rng.choices(population, k=size))``; ties kept."""
    rng, own = random.Random(5), random.Random(5)
    population = [Individual((i,), "x", 1, float(i % 4)) for i in range(30)]
    with Draws(rng) as draws:
        picked = [_tournament(draws, population, size) for _ in range(200)]
    assert picked == [min(own.choices(population, k=size), key=lambda i: i.fitness) for _ in range(200)]
    assert rng.getstate() == own.getstate()


def test_the_scenario_selects_the_engine_variant(tmp_path):
    import re

    from abte_dsl.world.scenario import read_scenario

    text = (ROOT / "scenarios" / "disaster_rescue.xml").read_text()
    text = re.sub(r'grammar="[^"]*"', f'grammar="{ROOT / "grammars" / "disaster_rescue.bnf"}"', text)
    (tmp_path / "old.xml").write_text(text.replace("<evolution ", '<evolution duplicates="keep" max_init_depth="10" '))
    assert read_scenario(tmp_path / "old.xml").evolution == replace(EvolutionConfig(), max_init_depth=10,
                                                                     duplicates="keep")
    (tmp_path / "shallow.xml").write_text(text.replace("<evolution ", '<evolution max_replace_depth="10" '))
    assert read_scenario(tmp_path / "shallow.xml").evolution == replace(EvolutionConfig(), max_replace_depth=10)
    (tmp_path / "subtree.xml").write_text(text.replace('crossover="variable_onepoint"', 'crossover="subtree"'))
    assert read_scenario(tmp_path / "subtree.xml").evolution == replace(EvolutionConfig(), crossover="subtree")
    (tmp_path / "near.xml").write_text(text.replace("<evolution ", '<evolution neighbours="0.5" '))
    assert read_scenario(tmp_path / "near.xml").evolution == replace(EvolutionConfig(), neighbours=0.5)
    (tmp_path / "far.xml").write_text(text.replace("<evolution ", '<evolution neighbours="2" '))
    with pytest.raises(AbteError, match="neighbours") as err:
        read_scenario(tmp_path / "far.xml")
    assert err.value.pos.line > 1
    (tmp_path / "bad.xml").write_text(text.replace("<evolution ", '<evolution duplicates="drop" '))
    with pytest.raises(AbteError, match="unknown duplicates 'drop'") as err:
        read_scenario(tmp_path / "bad.xml")
    assert err.value.pos.line > 1


# ------------------------------------------------------------------------- the random stream, pinned
# Each engine variant's run on PAPER as it was when the engine was made fast: every generation's best,
# mean, fitness calls and distinct phenotypes, and a digest of the final population. A change that draws
# one random number more, fewer or in another order changes these; if it is meant, say so and re-pin.
PINNED = [
    ({}, "6939681221e7dfa9", [(3.0, 39.866667, 30, 30), (2.0, 25.633333, 18, 30), (2.0, 28.533333, 18, 30),
                              (2.0, 17.733333, 20, 30), (2.0, 17.633333, 20, 30), (2.0, 25.333333, 25, 30),
                              (2.0, 19.233333, 18, 30)]),
    ({"init": "pi_grow", "elite": 0, "tournament_size": 3}, "c36f2aaba6cd803b",  # PonyGE2's PI grow
     [(3.0, 45.9, 30, 30), (2.0, 21.033333, 21, 30), (2.0, 25.5, 19, 30), (2.0, 18.966667, 23, 30),
      (2.0, 15.533333, 23, 30), (2.0, 23.833333, 21, 30), (2.0, 18.4, 21, 30)]),
    ({"init": "random", "duplicates": "keep", "crossover": "fixed_onepoint", "mutation": "int_flip_per_ind"},
     "3a71e665df56dbd5", [(2.0, 21.521739, 23, 23), (2.0, 20.607143, 22, 27), (2.0, 11.482759, 15, 22),
                          (2.0, 15.428571, 12, 20), (2.0, 18.166667, 13, 22), (2.0, 17.466667, 11, 20),
                          (2.0, 14.4, 12, 21)]),
    ({"neighbours": 1}, "188d6022c6b317ff",  # repeats replaced by neighbours (docs/evolution.md §5)
     [(3.0, 39.866667, 30, 30), (2.0, 24.3, 18, 30), (2.0, 21.666667, 20, 30), (2.0, 19.333333, 18, 30),
      (2.0, 17.433333, 18, 30), (2.0, 17.4, 16, 30), (2.0, 18.9, 14, 30)]),
    ({"crossover": "subtree"}, "28dd5226831defd0",  # subtree crossover (docs/evolution.md §5)
     [(3.0, 39.866667, 30, 30), (2.0, 20.066667, 19, 30), (2.0, 15.233333, 18, 30), (2.0, 19.633333, 18, 30),
      (2.0, 19.866667, 14, 30), (2.0, 22.3, 14, 30), (2.0, 14.4, 13, 30)]),
    ({"replacement": "steady_state"}, "e71ad8c06f7b9f14",
     [(3.0, 39.866667, 30, 30), (2.0, 13.733333, 12, 17), (2.0, 5.866667, 14, 17), (2.0, 2.966667, 7, 8),
      (2.0, 2.166667, 4, 3), (2.0, 2.0, 0, 1), (2.0, 2.0, 0, 1)]),
]


@pytest.mark.parametrize("options, digest, generations", PINNED)
def test_the_random_stream_is_pinned(options, digest, generations):
    run = evolve(PAPER, tree_shape, replace(SMALL, generations=6, **options))
    assert [(s.best, round(s.mean, 6), s.evaluations, s.unique) for s in run.history] == generations
    population = repr([(i.genome, i.phenotype, i.used, i.fitness) for i in run.population])
    assert hashlib.sha256(population.encode()).hexdigest()[:16] == digest
