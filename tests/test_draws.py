"""The engine's inline draws are the very numbers ``random.Random``'s own methods give, in the same order."""

from __future__ import annotations

import random

import pytest

from abte_dsl.ge.draws import Draws

SIZES = [1, 2, 3, 5, 6, 8, 64, 100, 12_500, 16_666, 100_000, 2**32 - 1, 2**32, 2**32 + 1, 10**30]


class Subclass(random.Random):
    """A generator that is not exactly ``random.Random``: asked through its own methods."""


@pytest.mark.parametrize("make", [random.Random, Subclass])
def test_each_draw_is_the_generators_own(make):
    draws, own = Draws(make(11)), make(11)
    seq = list(range(7))
    for n in SIZES * 20:
        assert draws.below(n) == own.randrange(n)
        assert draws.between(1, n) == own.randint(1, n)
        assert draws.choice(seq[: 1 + n % 7]) == own.choice(seq[: 1 + n % 7])
        assert draws.pick(seq) == own.choices(seq)[0]
        assert draws.random() == own.random()
    assert draws.rng.getstate() == own.getstate()
    assert draws.exact == (make is random.Random)
