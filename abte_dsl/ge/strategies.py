"""Hypothesis strategies for grammars, for this project's tests and for users' own.

``genomes(grammar)`` draws integer genomes: half arbitrary codon lists (most of them map to invalid
individuals or small trees, which is what exercises the mapper's edges), half genomes grown from the
grammar as sensible initialisation grows them (valid, deep, with a random tail). ``phenotypes(grammar)``
draws sentences directly, choosing each alternative among those that still fit the limits, so that a
failing example shrinks towards the first alternatives and the shallowest tree.

Hypothesis is a test extra: only this module imports it.
"""

from __future__ import annotations

from hypothesis import reject
from hypothesis import strategies as st

from .grammar import Grammar
from .mapping import CODON_SIZE, Limits, Mapper, encode, grow


def genomes(grammar: Grammar, *, limits: Limits = Limits(), max_size: int = 120,
            codon_size: int = CODON_SIZE) -> st.SearchStrategy[list[int]]:
    arbitrary = st.lists(st.integers(0, codon_size - 1), max_size=max_size)
    return st.one_of(arbitrary, _grown(grammar, limits, codon_size))


def _grown(grammar: Grammar, limits: Limits, codon_size: int) -> st.SearchStrategy[list[int]]:
    tables = Mapper(grammar, limits).tables
    low = int(grammar.min_depth[grammar.start])

    @st.composite
    def grown(draw) -> list[int]:
        rng = draw(st.randoms(use_true_random=False))
        target = draw(st.integers(low, max(low, limits.max_derivation_depth)))
        method = draw(st.sampled_from(("grow", "full", "pi_grow")))
        choices = grow(tables, rng, target, limits, method)
        return encode(choices, rng, codon_size) if choices is not None else []

    return grown()


def phenotypes(grammar: Grammar, *, limits: Limits = Limits()) -> st.SearchStrategy[str]:
    mapper = Mapper(grammar, limits)
    top = limits.max_derivation_depth

    @st.composite
    def phenotype(draw) -> str:
        choices = grow(mapper.tables, None, top, limits, "grow", pick=lambda fits: draw(st.sampled_from(fits)))
        if choices is None:
            reject()
        return mapper.phenotype([alt for alt, _ in choices])

    return phenotype()
