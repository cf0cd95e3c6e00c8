"""The engine's inline draws are the very numbers ``random.Random``'s own methods give, in the same order,
whether the draws ask the generator each time or (compiled) hold it and run its Mersenne Twister."""

from __future__ import annotations

import random

import pytest

from abte_dsl.ge.draws import COMPILED, Draws

SIZES = sorted({1, 3, 5, 6, 100, 12_500, 16_666, 100_000, 2**40 + 3, 2**63 - 2}
               | {2**k + d for k in range(1, 63) for d in (-1, 0, 1)})  # every bit length; n below 2**63


class Subclass(random.Random):
    """A generator that is not exactly ``random.Random``: asked through its own methods."""


def _stream(draws, seq, rounds=4):
    out = []
    for n in SIZES * rounds:
        out += [draws.below(n), draws.between(1, n), draws.choice(seq[: 1 + n % 7]), draws.pick(seq), draws.random()]
    return out


def _own(rng, seq, rounds=4):
    out = []
    for n in SIZES * rounds:
        out += [rng.randrange(n), rng.randint(1, n), rng.choice(seq[: 1 + n % 7]), rng.choices(seq)[0], rng.random()]
    return out


@pytest.mark.parametrize("make", [random.Random, Subclass])
@pytest.mark.parametrize("held", [False, True])
def test_each_draw_is_the_generators_own(make, held):
    """Enough rounds to run the twister through its 624 words several times."""
    rng, own, seq = make(11), make(11), list(range(7))
    draws = Draws(rng)
    if held:
        with draws:
            assert draws.held == (COMPILED and make is random.Random)
            values = _stream(draws, seq)
    else:
        values = _stream(draws, seq)
    assert values == _own(own, seq)
    assert not draws.held and rng.getstate() == own.getstate()
    assert rng.random() == own.random()
    assert draws.exact == (make is random.Random)


def test_nested_blocks_hand_the_state_back_once_and_on_errors():
    rng, own = random.Random(5), random.Random(5)
    draws = Draws(rng)
    with pytest.raises(ZeroDivisionError):
        with draws:
            with Draws.over(draws) as inner:
                assert inner is draws
                inner.below(10)
            assert draws.held == COMPILED  # the outer block still holds it
            draws.below(10)
            1 / 0
    own.randrange(10), own.randrange(10)
    assert not draws.held and rng.getstate() == own.getstate()
    rng.gauss(0, 1), own.gauss(0, 1)
    with draws:  # gauss's spare value goes back with the state
        draws.random()
    own.random()
    assert rng.getstate() == own.getstate()
