"""The moves of a grammar's alternatives, laid out in flat arrays of ints for the mapper's and the
grower's loops (:mod:`.mapping`, :mod:`.growth`), which then read no Python object per expansion.

A *move* is what expanding one alternative in one state does, as a loop over a stack of entries runs
it: the terminal it begins with, the rule state it expands next at once (not pushed and popped), and
the entries after those, pushed right to left (a rule state as its id, from 1; a terminal ``t`` as
``~t``). Each user numbers its own states and terminals; moves are laid out as the states are first
reached, and the arrays grow as they fill.
"""

from __future__ import annotations

from array import array
from collections.abc import Sequence

COMPILED = not __file__.endswith(".py")  # this module, as the process imported it


class Moves:
    """Move ``m`` begins with terminal ``lead[m]`` (-1: none), then expands state ``then[m]`` (0: none),
    and pushes ``rest[rest_from[m]:rest_to[m]]``; ``size`` moves are laid out."""

    def __init__(self):
        self.lead, self.then, self.rest_from, self.rest_to = ints(16), ints(16), ints(16), ints(16)
        self.rest = ints(64)
        self.size = self.entries = 0

    def lay_out(self, pushes: Sequence[int]) -> int:
        """The move of an alternative whose entries, pushed right to left, are ``pushes``: its leftmost
        terminal leads, the rule after it is expanded at once; the move's number."""
        rest = list(pushes)
        lead = ~rest.pop() if rest and rest[-1] < 0 else -1
        then = rest.pop() if rest and rest[-1] > 0 else 0
        return self.add(lead, then, rest)

    def add(self, lead: int, then: int, rest: Sequence[int]) -> int:
        """Lay out one move; its number."""
        m = self.size
        if m == len(self.lead):
            self.lead, self.then = grown(self.lead), grown(self.then)
            self.rest_from, self.rest_to = grown(self.rest_from), grown(self.rest_to)
        while self.entries + len(rest) > len(self.rest):
            self.rest = grown(self.rest)
        self.lead[m], self.then[m], self.rest_from[m] = lead, then, self.entries
        for e in rest:
            self.rest[self.entries] = e
            self.entries += 1
        self.rest_to[m] = self.entries
        self.size += 1
        return m

    def pushed(self, m: int) -> list[int]:
        """The entries move ``m`` pushes, right to left."""
        return [self.rest[j] for j in range(self.rest_from[m], self.rest_to[m])]


def ints(size: int) -> array | list[int]:
    """``size`` zero ints: C ints when compiled (the ids and counts of a grammar's tables fit), read as
    typed views; plain Python reads a list faster."""
    return array("i", bytes(4 * size)) if COMPILED else [0] * size


def grown(values) -> array | list[int]:
    """A copy of :func:`ints` (or a view of them) with twice the room."""
    if not COMPILED:
        return list(values) + [0] * len(values)
    out = ints(2 * len(values))
    memoryview(out)[:len(values)] = memoryview(values)
    return out
