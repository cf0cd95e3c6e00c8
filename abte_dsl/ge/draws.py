"""The engine's random draws, each the very number ``random.Random``'s own method would give.

A run makes some 10^5 draws (a choice per grown expansion, a codon per encoded one, the operators'),
and ``rng.choice``/``rng.randrange``/``rng.randint`` each cost three Python calls around one
``getrandbits``. :class:`Draws` makes the same ``getrandbits`` calls itself, so the stream, and with it
every seeded run, is unchanged: ``below(n)`` is ``randrange(n)``, ``between(a, b)`` is ``randint``,
``choice(seq)`` is ``choice``, ``pick(seq)`` is one element of ``choices(seq)``, ``random()`` is
``random``. Only an exact ``random.Random`` is drawn from this way; any other generator (a subclass,
Hypothesis's) is asked through its own methods.

Compiled (:mod:`abte_dsl.compiled`), a :class:`Draws` goes one step further: it *holds* the generator
(``with Draws(rng) as draws``) and runs its Mersenne Twister itself, on the state ``rng.getstate()``
gives, word for word as CPython's ``_random`` module does, so a draw is a few machine instructions, not
a Python call; leaving the ``with`` hands the state back (``rng.setstate``), so ``rng`` then stands
exactly where the same draws made through it would have left it. Plain Python asks ``rng`` each time.
"""

from __future__ import annotations

import random
from collections.abc import Sequence

# MT19937 as CPython's Modules/_randommodule.c runs it: state words, shift, masks, tempering
N, M = 624, 397
MATRIX_A, UPPER, LOWER = 0x9908B0DF, 0x80000000, 0x7FFFFFFF
TEMPER_B, TEMPER_C = 0x9D2C5680, 0xEFC60000


COMPILED = not __file__.endswith(".py")  # this module, as the process imported it


class Draws:
    """Draws from ``rng`` (see the module docstring), used as ``with Draws(rng) as draws``; the
    ``with`` blocks may nest, and the outermost one holds the generator."""

    def __init__(self, rng: random.Random):
        self.rng = rng
        self.exact = type(rng) is random.Random
        self.getrandbits = rng.getrandbits
        self.held = False  # compiled only: then the state is ``mt`` (N words, a C array) at ``index``
        self.index = N
        self.state = ()
        self.depth = 0  # the ``with`` blocks open

    @staticmethod
    def over(source: random.Random | Draws) -> Draws:
        """``source`` if it is a :class:`Draws` already, else one drawing from it."""
        return source if isinstance(source, Draws) else Draws(source)

    def __enter__(self) -> Draws:
        """Hold the generator, when compiled (otherwise every draw asks ``rng``)."""
        self.depth += 1
        if self.exact and COMPILED and not self.held:
            self.state = self.rng.getstate()
            words = self.state[1]
            for i in range(N):
                self.mt[i] = words[i]
            self.index = words[N]
            self.held = True
        return self

    def __exit__(self, *exc) -> None:
        """Hand the generator's state back to ``rng`` as the outermost block closes."""
        self.depth -= 1
        if self.held and not self.depth:
            version, _, gauss = self.state
            self.rng.setstate((version, tuple([self.mt[i] for i in range(N)]) + (self.index,), gauss))
            self.held = False

    def word(self) -> int:
        """The generator's next 32-bit output (``genrand_uint32``), held."""
        if self.index >= N:
            self._twist()
        y = self.mt[self.index]
        self.index += 1
        y ^= y >> 11
        y ^= (y << 7) & TEMPER_B
        y ^= (y << 15) & TEMPER_C
        return y ^ (y >> 18)

    def _twist(self) -> None:
        """The next N state words, in place (CPython's three loops are this one, read modulo N)."""
        after, ahead = 1, M  # k + 1 and k + M, modulo N
        for k in range(N):
            y = (self.mt[k] & UPPER) | (self.mt[after] & LOWER)
            self.mt[k] = self.mt[ahead] ^ (y >> 1) ^ (MATRIX_A if y & 1 else 0)
            after = after + 1 if after < N - 1 else 0
            ahead = ahead + 1 if ahead < N - 1 else 0
        self.index = 0

    def bits(self, k: int) -> int:
        """``rng.getrandbits(k)``, held, for ``1 <= k <= 64``: the first word is the low 32 bits, the
        top ``k - 32`` bits of the second the rest."""
        if k <= 32:
            return self.word() >> (32 - k)
        low = self.word()
        high = self.word() >> (64 - k)
        return low | high << 32

    def below(self, n: int) -> int:
        """A uniform integer in ``[0, n)``, ``0 < n < 2**63``: ``rng.randrange(n)``."""
        if self.held:
            k, m = 1, n  # k = n.bit_length(), by halves
            if m >> 32:
                k, m = k + 32, m >> 32
            if m >> 16:
                k, m = k + 16, m >> 16
            if m >> 8:
                k, m = k + 8, m >> 8
            if m >> 4:
                k, m = k + 4, m >> 4
            if m >> 2:
                k, m = k + 2, m >> 2
            if m >> 1:
                k += 1
            r = self.bits(k)
            while r >= n:
                r = self.bits(k)
            return r
        if not self.exact:
            return self.rng.randrange(n)
        getrandbits, k = self.getrandbits, n.bit_length()
        r = getrandbits(k)
        while r >= n:
            r = getrandbits(k)
        return r

    def random(self) -> float:
        """``rng.random()``: 53 random bits from two words."""
        if not self.held:
            return self.rng.random()
        a, b = self.word() >> 5, self.word() >> 6
        return (a * 67108864.0 + b) * (1.0 / 9007199254740992.0)

    def between(self, a: int, b: int) -> int:
        """``rng.randint(a, b)``."""
        return a + self.below(b - a + 1) if self.exact else self.rng.randint(a, b)

    def choice(self, seq: Sequence):
        return seq[self.below(len(seq))] if self.exact else self.rng.choice(seq)

    def pick(self, seq: Sequence):
        """``rng.choices(seq)[0]``: one uniform element, drawn from ``random()``."""
        return seq[int(self.random() * len(seq))] if self.exact else self.rng.choices(seq)[0]
