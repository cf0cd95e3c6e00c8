"""The methods a run or a sweep's cell can use, by name: ABTE and the baselines it is compared with
(:class:`Method`, which :mod:`abte_dsl.pipeline` runs), and the allocators the coverage-bound sweeps
compare (:data:`BOUND_METHODS`, :mod:`abte_dsl.bound`'s ``METHODS``).

Names alone, in a module of their own, so that the command line can offer them and the experiments can
name their methods without importing what runs them (the baselines import the GE, the world and the
runtime; the bound, OR-Tools).
"""

from __future__ import annotations

from enum import StrEnum


class Method(StrEnum):
    """ABTE and the methods it is compared with; every one gives the same outputs."""

    ABTE = "abte"
    GREEDY = "greedy"
    GEESE = "geese"
    TEAM_GE = "team-ge"
    RANDOM_SEARCH = "random-search"  # ABTE with random trees in the GE's place (abte_dsl.ge.search)
    GENERATION_0 = "generation-0"  # ABTE with the GE's initial population alone
    EXPERT = "expert"  # ABTE with a hand-written tree (trees/expert.xml) in the GE's place


BOUND_METHODS = ("bound", "ssi", "insertion")  # the proven ceiling, then the auctions it is set beside


def method_names(plugins) -> tuple[str, ...]:
    """Every method a run may name: the built-ins, then those of ``plugins`` (a
    :class:`~abte_dsl.plugins.Plugins`)."""
    return (*(str(m) for m in Method), *plugins.methods)
