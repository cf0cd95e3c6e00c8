"""Genome → derivation → phenotype: the GE mapping (the growing of random derivations, which
initialisation and property tests start from, is in :mod:`.growth`, and the grammar's tables both read
in :mod:`.tables`; both are re-exported here).

The mapping is the evolver's inner loop (population × generations calls), so :class:`Mapper` compiles a
grammar into flat tables of ints and strings and maps with one explicit stack, no recursion and no object
per codon. The tables are per *state* (:class:`Expansions`: a rule at a derivation depth and XML level,
built as the mapper first reaches it), so the depth and nesting checks are looked up, not counted.
:func:`derive` is the same mapping written plainly, building the derivation tree; tests hold the two to
each other. The phenotype of a tree grammar is BT.CPP XML, so the mapper also follows the XML nesting and
rejects a phenotype deeper than the behavior tree's bound as it goes.

Conventions (PonyGE2's): depth-first leftmost expansion; a rule with one alternative takes no codon;
``codon % alternatives`` picks the alternative; when the genome runs out it wraps to its start at most
``max_wraps`` times, after which the individual is *invalid* (``None``). The derivation depth counts rule
expansions on the longest root-to-leaf path (a rule of terminals alone has depth 1).
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass

from .draws import Draws
from .grammar import Grammar, terminal_levels
from .growth import CODON_SIZE, CODON_SIZE_LIMIT, MAX_GROWN, encode, grow, grow_derivation
from .moves import Moves, grown, ints
from .tables import Limits, Tables, merged

__all__ = ["CODON_SIZE", "CODON_SIZE_LIMIT", "MAX_GROWN", "Derivation", "Limits", "Mapper", "Tables", "derive", "encode", "grow",
           "grow_derivation", "map_genome", "merged", "sample", "sample_genomes"]

Genome = Sequence[int]


class Expansions:
    """The mapping's states ``(rule, derivation depth, XML level)``, numbered as they are first reached,
    and per state, laid out on first use, what each alternative does (:class:`~.moves.Moves`), so that
    the mapper's loop reads no Python object but the terminals' texts.

    Per state ``s``: ``counts[s]`` alternatives and ``first[s]``, the move of its alternative 0 (-1 until
    laid out; alternative ``k``'s is ``first[s] + k``). The depth and level a symbol sits at follow from
    its parent's, so they are baked in: a rule entry is a state id (from 2), a terminal entry is ``~t``
    for terminal ``t`` (``texts[t]``, whose tags reach ``reach[t]`` deep), and a rule at the derivation
    bound is the state :data:`TOO_DEEP`, whose zero alternatives make the genome invalid where the
    mapper meets it, as a depth counter would. ``stack`` is the mapper's, grown as a map needs."""

    TOO_DEEP = 1

    def __init__(self, tables: Tables, limits: Limits):
        self.tables, self.limits = tables, limits
        self.ids: dict[tuple[int, int, int], int] = {}
        self.place: list[tuple[int, int, int]] = []
        self.terminal_ids: dict[tuple[int, int], int] = {}
        self.texts: list[str] = []
        self.moves = Moves()
        self.states = 0
        self.counts, self.first, self.reach, self.stack = ints(16), ints(16), ints(16), ints(16)
        self._add((-1, 0, 0), 0)  # 0: no rule
        self._add((-1, 0, 0), 0)  # TOO_DEEP
        self.root = self.state(tables.start, 0, 0)

    def state(self, rule: int, depth: int, level: int) -> int:
        if depth >= self.limits.max_derivation_depth:
            return self.TOO_DEEP
        key = (rule, depth, level)
        if key not in self.ids:
            self.ids[key] = self.states
            self._add(key, self.tables.counts[rule])
        return self.ids[key]

    def _add(self, place: tuple[int, int, int], count: int) -> None:
        if self.states == len(self.counts):
            self.counts, self.first = grown(self.counts), grown(self.first)
        self.place.append(place)
        self.counts[self.states], self.first[self.states] = count, -1
        self.states += 1

    def terminal(self, code: int, level: int) -> int:
        key = (code, level)
        if key not in self.terminal_ids:
            t = self.terminal_ids[key] = len(self.texts)
            if t == len(self.reach):
                self.reach = grown(self.reach)
            self.texts.append(self.tables.texts[code])
            self.reach[t] = level + self.tables.peaks[code]
        return ~self.terminal_ids[key]

    def build(self, s: int) -> None:
        """Lay out state ``s``'s moves."""
        t, (r, depth, level) = self.tables, self.place[s]
        rules, first = t.rules, self.moves.size
        for codes, offsets in zip(t.alt_symbols[r], t.offsets[r]):
            self.moves.lay_out([self.state(c, depth + 1, level + off) if c < rules else self.terminal(c, level + off)
                                for c, off in zip(reversed(codes), reversed(offsets))])
        self.first[s] = first

    def room(self, size: int) -> None:
        """A stack of ``size`` entries at least (what it holds is kept)."""
        while len(self.stack) < size:
            self.stack = grown(self.stack)

    def children(self, s: int, k: int) -> tuple[int, ...]:
        """The rule states alternative ``k`` of state ``s`` expands into, to be pushed (leftmost last)."""
        if self.first[s] < 0:
            self.build(s)
        m = self.first[s] + k
        then = self.moves.then[m]
        return tuple(e for e in self.moves.pushed(m) if e > 0) + ((then,) if then else ())


class Mapper:
    """Maps genomes of one grammar under fixed limits; build it once per run."""

    def __init__(self, grammar: Grammar, limits: Limits = Limits()):
        self.grammar = grammar
        self.limits = limits
        self.tables = Tables(grammar)
        self.expansions = Expansions(self.tables, limits)
        self.children: dict[int, tuple[int, ...]] = {}  # for subtrees, by state · wide + alternative
        self.wide = max(self.tables.counts, default=0) + 1
        self.period = math.lcm(*self.tables.counts)  # every choice is the same for codon c and c % period

    def phenotype(self, genome: Genome) -> str | None:
        return self.map(genome)[0]

    def map(self, genome: Genome) -> tuple[str | None, int, int]:
        """``(phenotype or None if invalid, codons used, behavior-tree depth)``.

        stack ← [start]; i ← 0
        while stack is not empty:
            s ← pop(stack)
            if s is a terminal:  emit text(s); how deep its tags reach > max tree depth ⇒ invalid
            else (a rule):       at the max derivation depth ⇒ invalid
                                 one alternative: take it, no codon
                                 else: i = |genome| ⇒ wrap (i ← 0) or, out of wraps, invalid
                                       alternative ← genome[i] mod choices; i ← i + 1
                                 emit its leading terminal as above; push the rest right to left
        (Depths and levels are in the states, see :class:`Expansions`; a rule that comes first in an
        alternative is expanded at once, not pushed and popped.)
        """
        genome = genome if type(genome) is tuple else tuple(genome)
        try:
            return _map(self.expansions, genome, self.limits.max_tree_depth, self.limits.max_wraps)
        except OverflowError:  # compiled, a codon beyond a machine int: the same choices, from small codons
            return _map(self.expansions, tuple([c % self.period for c in genome]), self.limits.max_tree_depth,
                        self.limits.max_wraps)

    def subtrees(self, genome: Genome) -> list[tuple[int, int, int]] | None:
        """Each rule expansion that reads codons as ``(rule, first codon, end)``: its subtree's codons are
        ``genome[first:end]``, as depth-first leftmost mapping reads a subtree's codons in one run.
        ``None`` if the derivation does not complete within the genome and the derivation bound (a
        wrapped genome's subtrees are not one run of codons). In the order their subtrees end: the
        mapping's loop over rules alone, each expansion closed by a mark ``~(first · rules + rule)``
        pushed below its children."""
        x, rules, children, wide = self.expansions, self.tables.rules, self.children, self.wide
        counts, place = x.counts, x.place
        stack, out, n, i = [x.root], [], len(genome), 0
        pop, push, extend, get = stack.pop, stack.append, stack.extend, children.get
        while stack:
            s = pop()
            if s < 0:
                first, rule = divmod(~s, rules)
                if i > first:
                    out.append((rule, first, i))
                continue
            k = counts[s]
            if not k or (k > 1 and i == n):
                return None
            push(~(i * rules + place[s][0]))
            if k > 1:
                k, i = genome[i] % k, i + 1
            else:
                k = 0
            kids = get(s * wide + k)
            if kids is None:
                kids = children[s * wide + k] = x.children(s, k)
                counts = x.counts  # laying out may have grown it
            extend(kids)
        return out


def _map(x: Expansions, genome: tuple[int, ...], max_tree: int, wraps_left: int) -> tuple[str | None, int, int]:
    """:meth:`Mapper.map`'s loop (a function of its own, which the compiled core types). A state not
    yet laid out is laid out, and a stack too small grown, and the map starts again."""
    texts, counts, first, reach, stack, moves = x.texts, x.counts, x.first, x.reach, x.stack, x.moves
    lead, then, rest, rest_from, rest_to = moves.lead, moves.then, moves.rest, moves.rest_from, moves.rest_to
    out: list[str] = []
    top = i = wraps = 0
    n = len(genome)
    stack[0], size = x.root, 1
    while size:
        size -= 1
        s = stack[size]
        if s < 0:
            out.append(texts[~s])
            if reach[~s] > top:
                top = reach[~s]
                if top > max_tree:
                    return None, i + wraps * n, top
            continue
        while s:
            k = counts[s]
            if k == 1:
                k = 0
            elif k:
                if i == n:
                    if wraps == wraps_left or not n:
                        return None, i + wraps * n, top
                    wraps, i = wraps + 1, 0
                codon = genome[i]
                k = codon % k
                i += 1
            else:  # TOO_DEEP
                return None, i + wraps * n, top
            m = first[s]
            if m < 0:
                x.build(s)
                return _map(x, genome, max_tree, wraps_left)
            m += k
            t = lead[m]
            if t >= 0:
                out.append(texts[t])
                if reach[t] > top:
                    top = reach[t]
                    if top > max_tree:
                        return None, i + wraps * n, top
            s = then[m]
            a, b = rest_from[m], rest_to[m]
            if size + b - a > len(stack):
                x.room(size + b - a)
                return _map(x, genome, max_tree, wraps_left)
            while a < b:
                stack[size] = rest[a]
                size += 1
                a += 1
    return "".join(out), i + wraps * n, top


def map_genome(grammar: Grammar, genome: Genome, limits: Limits = Limits()) -> str | None:
    """The phenotype of ``genome``, or ``None`` if it is invalid (for one-off use; a run keeps a Mapper)."""
    return Mapper(grammar, limits).phenotype(genome)


# ------------------------------------------------------------------------------------ derivation trees

@dataclass(frozen=True)
class Derivation:
    """One rule expansion: which alternative was chosen (``None``: the rule has one, no codon taken) and
    what it expanded into."""

    rule: str
    choice: int | None
    children: tuple[Derivation | str, ...]

    def phenotype(self) -> str:
        return "".join(c if isinstance(c, str) else c.phenotype() for c in self.children)

    def depth(self) -> int:
        return 1 + max((c.depth() for c in self.children if isinstance(c, Derivation)), default=0)

    def codons(self) -> int:
        """Codons the mapping read for this subtree."""
        return (self.choice is not None) + sum(c.codons() for c in self.children if isinstance(c, Derivation))


def derive(grammar: Grammar, genome: Genome, limits: Limits = Limits()) -> Derivation | None:
    """The derivation tree of ``genome``, or ``None`` if it is invalid: the mapping written plainly."""
    state = {"i": 0, "wraps": 0}

    def codon() -> int:
        if state["i"] == len(genome):
            if state["wraps"] == limits.max_wraps or not genome:
                raise _Invalid
            state["i"], state["wraps"] = 0, state["wraps"] + 1
        state["i"] += 1
        return genome[state["i"] - 1]

    def expand(name: str, depth: int) -> Derivation:
        if depth > limits.max_derivation_depth:
            raise _Invalid
        alts = grammar.rule(name).alternatives
        k = None if len(alts) == 1 else codon() % len(alts)
        kids = tuple(expand(s.text, depth + 1) if s.rule else s.text for s in alts[k or 0])
        return Derivation(name, k, kids)

    try:
        tree = expand(grammar.start, 1)
    except _Invalid:
        return None
    return tree if terminal_levels(tree.phenotype())[1] <= limits.max_tree_depth else None


class _Invalid(Exception):
    """The genome ran out (or a bound was crossed) before the derivation was complete."""


# ------------------------------------------------------------------------------------------ sampling

def sample(grammar: Grammar, count: int, rng: random.Random, limits: Limits = Limits()) -> list[str]:
    """``count`` random phenotypes (see :func:`sample_genomes`)."""
    mapper = Mapper(grammar, limits)
    return [mapper.phenotype(g) for g in sample_genomes(grammar, count, rng, limits)]


def sample_genomes(grammar: Grammar, count: int, rng: random.Random, limits: Limits = Limits(),
                   max_nodes: int = MAX_GROWN) -> list[list[int]]:
    """``count`` genomes of valid individuals: grow, full and PI grow in turn over a ramp of derivation depths
    from the start rule's minimum to the limit, so that shallow and deep corners of the grammar both show
    (a method that finds nothing within its attempts gives way to grow); at most ``max_nodes`` expansions.""" 
    tables = Mapper(grammar, limits).tables
    low = int(grammar.min_depth[grammar.start])
    ramp = list(range(low, max(low, limits.max_derivation_depth) + 1))
    out = []
    with Draws(rng) as draws:
        for i in range(count):
            target = ramp[(i // 3) % len(ramp)]
            for attempt in range(20):
                method = ("grow", "full", "pi_grow")[i % 3] if attempt < 10 else "grow"
                choices = grow(tables, draws, target, limits, method, max_nodes=max_nodes)
                if choices is not None:
                    out.append([alt for alt, _ in choices])
                    break
    return out
