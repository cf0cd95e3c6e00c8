"""The engine's random draws, each the very number ``random.Random``'s own method would give.

A run makes some 10^5 draws (a choice per grown expansion, a codon per encoded one, the operators'),
and ``rng.choice``/``rng.randrange``/``rng.randint`` each cost three Python calls around one
``getrandbits``. :class:`Draws` makes the same ``getrandbits`` calls itself, so the stream, and with it
every seeded run, is unchanged: ``below(n)`` is ``randrange(n)``, ``between(a, b)`` is ``randint``,
``choice(seq)`` is ``choice``,
``pick(seq)`` is one element of ``choices(seq)``. Only an exact ``random.Random`` is drawn from this way;
any other generator (a subclass, Hypothesis's) is asked through its own methods.
"""

from __future__ import annotations

import random
from collections.abc import Sequence


class Draws:
    """Draws from ``rng`` (see the module docstring); ``bits(n)`` is the width ``below(n)`` asks for."""

    def __init__(self, rng: random.Random):
        self.rng = rng
        self.exact = type(rng) is random.Random
        self.getrandbits = rng.getrandbits
        self.random = rng.random

    def below(self, n: int) -> int:
        """A uniform integer in ``[0, n)``, ``n > 0``: ``rng.randrange(n)``."""
        if not self.exact:
            return self.rng.randrange(n)
        getrandbits, k = self.getrandbits, n.bit_length()
        r = getrandbits(k)
        while r >= n:
            r = getrandbits(k)
        return r

    def between(self, a: int, b: int) -> int:
        """``rng.randint(a, b)``."""
        return a + self.below(b - a + 1) if self.exact else self.rng.randint(a, b)

    def choice(self, seq: Sequence):
        return seq[self.below(len(seq))] if self.exact else self.rng.choice(seq)

    def pick(self, seq: Sequence):
        """``rng.choices(seq)[0]``: one uniform element, drawn from ``random()``."""
        return seq[int(self.random() * len(seq))] if self.exact else self.rng.choices(seq)[0]
