"""Genome → phenotype: the properties every grammar's mapping keeps, and the conventions it follows."""

from __future__ import annotations

import hashlib
import random
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from abte_dsl.bt import xml as btxml
from abte_dsl.ge.grammar import parse_grammar, read_grammar
from abte_dsl.ge.mapping import Limits, Mapper, derive, encode, grow, grow_derivation, map_genome, sample, sample_genomes
from abte_dsl.ge.recogniser import check_phenotype, recogniser
from abte_dsl.ge.strategies import genomes, phenotypes

ROOT = Path(__file__).resolve().parent.parent
PAPER = read_grammar(ROOT / "grammars" / "disaster_rescue.bnf")
TEMPLATE = read_grammar(ROOT / "grammars" / "abte_template.bnf")
SYMBOLIC = read_grammar(ROOT / "tests" / "grammars" / "symbolic_regression.bnf")
TREES = [PAPER, TEMPLATE]
LIMITS = Limits()
MAPPERS = {id(g): Mapper(g) for g in (PAPER, TEMPLATE, SYMBOLIC)}
RECOGNISERS = {id(g): recogniser(g) for g in (PAPER, TEMPLATE, SYMBOLIC)}


def grammar_and_genome(grammars):
    return st.sampled_from(grammars).flatmap(lambda g: st.tuples(st.just(g), genomes(g)))


@settings(max_examples=150)
@given(case=grammar_and_genome(TREES))
def test_any_genome_maps_to_invalid_or_a_bounded_tree_the_grammar_and_btxml_accept(case, palette):
    grammar, genome = case
    phenotype, used, depth = MAPPERS[id(grammar)].map(genome)
    if phenotype is None:
        return
    assert RECOGNISERS[id(grammar)].accepts(phenotype)
    tree = btxml.parse_fragment(phenotype, palette)
    assert tree.depth() == depth <= LIMITS.max_tree_depth
    derivation = derive(grammar, genome)
    assert derivation is not None and derivation.depth() <= LIMITS.max_derivation_depth
    assert used == derivation.codons()


@settings(max_examples=100)
@given(grammar_and_genome([PAPER, TEMPLATE, SYMBOLIC]), st.integers(0, 3))
def test_mapping_is_deterministic_and_agrees_with_the_plain_derivation(case, wraps):
    grammar, genome = case
    limits = Limits(max_wraps=wraps)
    mapper = Mapper(grammar, limits)
    first = mapper.map(genome)
    assert mapper.map(list(genome)) == first == Mapper(grammar, limits).map(tuple(genome))
    plain = derive(grammar, genome, limits)
    assert first[0] == (plain.phenotype() if plain else None)


@settings(max_examples=50)
@given(grammar_and_genome([PAPER, SYMBOLIC]), st.integers(-2**70, 2**70))
def test_codons_of_any_size_or_sign_choose_as_python_does(case, shift):
    """Compiled, the mapper reads codons as machine ints; one beyond them maps through its residue."""
    grammar, genome = case
    huge = [c + shift for c in genome]
    plain = derive(grammar, huge)
    assert Mapper(grammar).map(huge)[0] == (plain.phenotype() if plain else None)


def expansions(tree, start: int, names: dict) -> list[tuple[int, int, int]]:
    """The plain derivation's expansions that read codons, as ``(rule number, first codon, end)``."""
    out, i = [], start + (tree.choice is not None)
    for child in tree.children:
        if not isinstance(child, str):
            out += expansions(child, i, names)
            i += child.codons()
    return out + ([(names[tree.rule], start, start + tree.codons())] if tree.codons() else [])


@settings(max_examples=100)
@given(grammar_and_genome([PAPER, TEMPLATE, SYMBOLIC]))
def test_subtrees_are_the_derivations_expansions_each_one_run_of_codons(case):
    """Subtree crossover swaps ``genome[first:end]`` of two expansions of a rule: that run of codons
    must be exactly what the plain derivation reads for that subtree."""
    grammar, genome = case
    mapper = MAPPERS[id(grammar)]
    plain = derive(grammar, genome)
    found = mapper.subtrees(genome)
    if plain is None:
        return
    names = {name: i for i, name in enumerate(mapper.tables.names)}
    assert found is not None and sorted(found) == sorted(expansions(plain, 0, names))


@settings(max_examples=80)
@given(case=st.sampled_from(TREES).flatmap(lambda g: st.tuples(st.just(g), phenotypes(g))))
def test_phenotypes_strategy_only_yields_sentences(case, palette):
    grammar, text = case
    assert check_phenotype(RECOGNISERS[id(grammar)], text, palette, LIMITS) is None


@settings(max_examples=40)
@given(phenotypes(SYMBOLIC))
def test_phenotypes_of_a_ponyge2_grammar_parse_back(text):
    assert RECOGNISERS[id(SYMBOLIC)].accepts(text)


@settings(max_examples=60)
@given(st.sampled_from(TREES), st.randoms(use_true_random=False), st.integers(3, 17),
       st.sampled_from(["grow", "full", "pi_grow"]))
def test_grown_derivations_encode_to_genomes_that_map_back(grammar, rng, target, method):
    mapper = MAPPERS[id(grammar)]
    choices = grow(mapper.tables, rng, target, LIMITS, method)
    if choices is None:
        return
    genome = encode(choices, rng)
    phenotype, used, _ = mapper.map(genome)
    assert phenotype is not None and used == len(choices)
    assert derive(grammar, genome).depth() <= max(target, int(grammar.min_depth[grammar.start]))
    assert RECOGNISERS[id(grammar)].choices(phenotype) is not None


class _OwnMethods(random.Random):
    """Not exactly random.Random, so growing and encoding draw through its methods, not inline."""


GRAMMARS = [PAPER, TEMPLATE, SYMBOLIC] + [read_grammar(p) for p in sorted((ROOT / "tests" / "grammars").glob("*.bnf"))]


@pytest.mark.parametrize("grammar", GRAMMARS, ids=lambda g: Path(g.path).stem)
@pytest.mark.parametrize("limits", [LIMITS, Limits(9, 4), Limits(6, 3)])
def test_a_grown_derivation_is_what_its_genome_maps_to_and_inline_draws_change_nothing(grammar, limits):
    """The engine takes a fresh individual's phenotype from growing, without mapping its genome."""
    mapper = Mapper(grammar, limits)
    low = int(grammar.min_depth[grammar.start])
    for seed, method in enumerate(["grow", "full", "pi_grow"] * 12):
        target = low + seed % max(1, limits.max_derivation_depth - low + 1)
        rng, own = random.Random(seed), _OwnMethods(seed)
        grown = grow_derivation(mapper.tables, rng, target, limits, method)
        assert grown == grow_derivation(Mapper(grammar, limits).tables, own, target, limits, method)
        if grown is None:
            continue
        genome = encode(grown[0], rng)
        assert genome == encode(grown[0], own) and rng.getstate() == own.getstate()
        phenotype, used, depth = mapper.map(genome)
        assert (phenotype, used) == (grown[1], len(grown[0])) and depth <= limits.max_tree_depth


def test_full_reaches_deeper_than_grow_on_average():
    tables, rng = Mapper(PAPER).tables, random.Random(5)
    depth = {m: sum(derive(PAPER, [c for c, _ in grow(tables, rng, 11, LIMITS, m)]).depth() for _ in range(30))
             for m in ("grow", "full")}
    assert depth["full"] > depth["grow"]


# ----------------------------------------------------------------------------- the conventions, by example

TOY = parse_grammar('<s> ::= <a> <b>\n<a> ::= "x" | "y" | "z"\n<b> ::= "1" | "2"\n')


@pytest.mark.parametrize("genome, wraps, expected, used", [
    ([0, 0], 0, "x1", 2),
    ([4, 3], 0, "y2", 2),          # codon % choices
    ([2, 1, 99], 0, "z2", 2),      # unused tail
    ([1], 0, None, 1),             # runs out, no wraps: invalid
    ([1], 1, "y2", 2),             # wraps to the start: the 1 is read again, 1 % 2 = 1
    ([], 3, None, 0),              # an empty genome never maps
])
def test_mapping_conventions(genome, wraps, expected, used):
    assert Mapper(TOY, Limits(max_wraps=wraps)).map(genome)[:2] == (expected, used)


def test_single_alternative_rules_take_no_codon():
    assert map_genome(TOY, [1, 0]) == "y1"  # <s> has one alternative: the first codon goes to <a>


def test_derivation_depth_bound_makes_deep_derivations_invalid():
    chain = parse_grammar('<n> ::= "d" <n> | "d"')
    assert map_genome(chain, [0] * 4 + [1], Limits(max_derivation_depth=5)) == "ddddd"
    assert map_genome(chain, [0] * 5 + [1], Limits(max_derivation_depth=5)) is None


def test_tree_depth_bound_is_the_behavior_trees(palette):
    nest = parse_grammar('<t> ::= "<Sequence>" <t> "</Sequence>" | "<GetTasks/>"')
    deep = [0] * 6 + [1]
    text = map_genome(nest, deep, Limits(max_tree_depth=7))
    assert btxml.parse_fragment(text, palette).depth() == 7
    assert map_genome(nest, [0] * 7 + [1], Limits(max_tree_depth=7)) is None


def test_paper_grammar_example():
    # sequence: alternative 1 (executions), executions: 1 (actions), actions: 1 (one action), action: 1
    assert map_genome(PAPER, [1, 1, 1, 1]) == "<Sequence><GetTasks/></Sequence>"


def test_sample_is_seeded_and_varied():
    first = sample(PAPER, 30, random.Random(2))
    assert first == sample(PAPER, 30, random.Random(2))
    assert len(set(first)) > 10


@pytest.mark.parametrize("grammar, digest", [(PAPER, "7698376023c50960"), (TEMPLATE, "31c597cf8ddfc4af"),
                                             (SYMBOLIC, "a5d55adc58d0e1ab")])
def test_grown_genomes_are_pinned(grammar, digest):
    """Growing and encoding draw the same random numbers in the same order as when they were made fast."""
    rng, tables, out = random.Random(7), Mapper(grammar).tables, []
    for i in range(60):
        choices = grow(tables, rng, 4 + i % 14, LIMITS, ("grow", "full", "pi_grow")[i % 3])
        out.append(choices and encode(choices, rng))
    out.append(sample_genomes(grammar, 30, rng))
    assert hashlib.sha256(repr(out).encode()).hexdigest()[:16] == digest
