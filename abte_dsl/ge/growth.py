"""Growing random derivations: sensible and PI grow initialisation, the fresh individuals that replace
duplicates, and the genomes property tests start from.

A grown derivation is the ``(choice, count)`` of each codon-taking expansion in mapping order, which
:func:`encode` turns into a genome. Which alternatives an expansion may choose depends only on its rule,
the derivation depth left and the behavior-tree depth left; :class:`Growth` works that out once per such
*state* (the fitting alternatives shallowest first, the recursive ones among them, what each pushes), so
growing is a loop over ints with one random draw per expansion and no object per node. ``grow`` and
``full`` expand depth first, leftmost — mapping order — so they also write the phenotype as they go and
the engine need not map the genome again; ``pi_grow`` expands in random order and builds the tree.
"""

from __future__ import annotations

import random
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import dataclass, field

from .draws import Draws
from .moves import Moves, grown, ints
from .tables import Limits, Tables

CODON_SIZE = 100_000
CODON_SIZE_LIMIT = 2**31 - 1  # the largest codon size a user may set: codons are drawn as machine ints
MAX_GROWN = 5_000  # rule expansions in one grown derivation
Grown = tuple[list[tuple[int, int]], str]  # the choices and the phenotype
Source = random.Random | Draws  # what the growers draw from: a generator, or Draws holding one


class Growth:
    """States ``(rule, derivation depth left, tree depth left)`` numbered as they are first reached; per
    state, filled on first expansion: ``fits`` (alternatives that can still complete, shallowest first,
    so that a drawn 0 is the smallest tree, which Hypothesis shrinks towards), ``deep`` (the recursive
    ones among them, or all of them if none is) and ``pushes[k]`` (what alternative k puts on the stack,
    right to left: child states, and terminals as ``~code``). The depth-first loop reads the same laid
    out as :class:`~.moves.Moves`: per slot ``2·s + deep``, ``count`` options (-1 until laid out) from
    move ``first``, each option's ``(choice, count)`` in ``pairs`` (``None``: the rule takes no codon).
    State 0 stands for "no rule", so states are true ints."""

    def __init__(self, tables: Tables):
        self.tables = tables
        self.ids: dict[tuple[int, float, float], int] = {}
        self.rule: list[int] = []
        self.room: list[tuple[float, float]] = []
        self.fits: list[list[int] | None] = []
        self.deep: list[list[int] | None] = []
        self.pushes: list[list[tuple[int, ...] | None]] = []
        self.moves, self.pairs = Moves(), []
        self.count, self.first = ints(16), ints(16)
        self.states = 0
        self._add(-1, 0, 0)  # state 0 is no state: "no rule comes next"
        self.fits[0], self.deep[0], self.count[0], self.count[1] = [], [], 0, 0
        self.order = [sorted(range(len(d)), key=lambda k, d=d, p=p: (d[k], p[k]))
                      for d, p in zip(tables.alt_depth, tables.alt_peak)]

    def state(self, rule: int, depth_left: float, tree_left: float) -> int:
        key = (rule, depth_left, tree_left)
        if key not in self.ids:
            self.ids[key] = self.states
            self._add(rule, depth_left, tree_left)
        return self.ids[key]

    def _add(self, rule: int, depth_left: float, tree_left: float) -> None:
        if 2 * self.states + 1 >= len(self.count):
            self.count, self.first = grown(self.count), grown(self.first)
        self.rule.append(rule)
        self.room.append((depth_left, tree_left))
        self.fits.append(None)
        self.deep.append(None)
        self.pushes.append([])
        self.count[2 * self.states] = self.count[2 * self.states + 1] = -1
        self.states += 1

    def root(self, target: int, limits: Limits) -> int:
        return self.state(self.tables.start, min(target, limits.max_derivation_depth), limits.max_tree_depth)

    def build(self, s: int) -> None:
        t, r, (depth_left, tree_left) = self.tables, self.rule[s], self.room[s]
        fits = [k for k in self.order[r] if t.alt_depth[r][k] <= depth_left and t.alt_peak[r][k] <= tree_left]
        count = t.counts[r]
        pushes: list[tuple[int, ...] | None] = [None] * count
        for k in fits:
            pushes[k] = tuple(self.state(c, depth_left - 1, tree_left - off) if c < t.rules else ~c
                              for c, off in zip(reversed(t.alt_symbols[r][k]), reversed(t.offsets[r][k])))
        self.pushes[s] = pushes
        self.deep[s] = [k for k in fits if t.recursive[r][k]] or fits
        self.fits[s] = fits
        for deep, options in ((0, fits), (1, self.deep[s])):
            self.count[2 * s + deep], self.first[2 * s + deep] = len(options), self.moves.size
            for k in options:
                self.moves.lay_out(pushes[k])
                self.pairs.append((k, count) if count > 1 else None)

    def options(self, s: int, deep: bool) -> list[int]:
        if self.fits[s] is None:
            self.build(s)
        return self.deep[s] if deep else self.fits[s]


def growth_of(tables: Tables) -> Growth:
    """The growers' states over ``tables``: made by the first grow and kept with the tables, so that a
    run works each state out once, however many derivations it grows."""
    if tables.growth is None:
        tables.growth = Growth(tables)
    return tables.growth


def grow(tables: Tables, rng: Source | None, target: int, limits: Limits, method: str = "grow",
         pick: Callable[[list[int]], int] | None = None, max_nodes: int = MAX_GROWN) -> list[tuple[int, int]] | None:
    """A random derivation no deeper than ``target`` (and within ``limits``) as its choices (see
    :func:`grow_derivation`)."""
    grown = grow_derivation(tables, rng, target, limits, method, pick, max_nodes)
    return None if grown is None else grown[0]


def grow_derivation(tables: Tables, rng: Source | None, target: int, limits: Limits, method: str = "grow",
                    pick: Callable[[list[int]], int] | None = None, max_nodes: int = MAX_GROWN) -> Grown | None:
    """A random derivation no deeper than ``target`` (and within ``limits``): its ``(choice, count)`` for
    every codon-taking expansion in mapping order, and its phenotype; ``None`` if no derivation fits, or if
    it passes ``max_nodes`` expansions (a full binary grammar at depth 17 would have 65,536 leaves).

    ``grow`` picks any alternative that still fits; ``full`` prefers recursive alternatives so that every
    branch reaches ``target``; ``pi_grow`` expands the frontier in random order (position independent) and
    takes recursive alternatives everywhere until one branch reaches ``target`` (PonyGE2's PI grow).
    ``pick`` chooses among the fitting alternatives instead of ``rng`` (property tests draw them, so that
    failures shrink); ``rng`` may be a :class:`~.draws.Draws` (a caller growing many holds one)."""
    growth = growth_of(tables)
    root = growth.root(target, limits)
    with Draws.over(rng) if rng is not None else nullcontext() as draws:
        if method == "pi_grow":
            return _position_independent(growth, draws, pick, root, target, max_nodes)
        return _depth_first(growth, draws, pick, root, method == "full", max_nodes)


def _depth_first(growth: Growth, draws: Draws | None, pick, root: int, full: bool, max_nodes: int) -> Grown | None:
    """Expand the leftmost open rule each time, writing its terminals as they come."""
    texts, pairs, moves = growth.tables.texts, growth.pairs, growth.moves
    exact = pick is None and draws is not None and draws.exact
    stack, choices, out = [root], [], []
    expanded = 0
    while stack:
        s = stack.pop()
        if s < 0:
            out.append(texts[~s])
            continue
        while s:  # a rule first in its alternative is expanded at once, not pushed and popped
            expanded += 1
            if expanded > max_nodes:
                return None
            slot = 2 * s + full
            if growth.count[slot] < 0:
                growth.build(s)
            n = growth.count[slot]
            if not n:
                return None
            if exact:  # j = index of draws.choice(options)
                j = draws.below(n)
            else:
                options = growth.options(s, full)
                j = options.index(pick(options) if pick is not None else draws.choice(options))
            m = growth.first[slot] + j
            if pairs[m] is not None:
                choices.append(pairs[m])
            t = moves.lead[m]
            if t >= 0:
                out.append(texts[t])
            s = moves.then[m]
            a, b = moves.rest_from[m], moves.rest_to[m]
            while a < b:
                stack.append(moves.rest[a])
                a += 1
    return choices, "".join(out)


@dataclass
class _Grown:
    state: int
    depth: int
    choice: int = -1
    children: list[_Grown] = field(default_factory=list)


def _position_independent(growth: Growth, draws: Draws | None, pick, root: int, target: int,
                          max_nodes: int) -> Grown | None:
    """PI grow, as PonyGE2's ``pi_grow``: expand a random open rule each time; while no branch of the tree
    has reached ``target``, and whenever no other open rule could recurse, the rule takes a recursive
    alternative that fits (any that fits otherwise). So every branch grows until one is deep enough."""
    tree = _Grown(root, 1)
    frontier, deepest, expanded = [tree], 1, 0
    recursive = [any(r) for r in growth.tables.recursive]
    while frontier:
        expanded += 1
        if expanded > max_nodes:
            return None
        node = frontier.pop(draws.below(len(frontier)))
        if not growth.options(node.state, False):
            return None
        want_deep = deepest < target or not any(recursive[growth.rule[f.state]] for f in frontier)
        node.choice = (pick or draws.choice)(growth.options(node.state, want_deep))
        node.children = [_Grown(e, node.depth + 1) for e in reversed(growth.pushes[node.state][node.choice])
                         if e >= 0]
        if node.children:
            deepest = max(deepest, node.depth + 1)
        frontier.extend(reversed(node.children))
    return _read(growth, tree)


def _read(growth: Growth, tree: _Grown) -> Grown:
    """A grown tree's choices and phenotype, in mapping order."""
    texts, counts = growth.tables.texts, growth.tables.counts
    choices, out, stack = [], [], [tree]
    while stack:
        item = stack.pop()
        if isinstance(item, str):
            out.append(item)
            continue
        if counts[growth.rule[item.state]] > 1:
            choices.append((item.choice, counts[growth.rule[item.state]]))
        kids = reversed(item.children)  # pushes run right to left
        stack.extend(texts[~e] if e < 0 else next(kids) for e in growth.pushes[item.state][item.choice])
    return choices, "".join(out)


def encode(choices: list[tuple[int, int]], rng: Source, codon_size: int = CODON_SIZE,
           tail: float = 0.5) -> list[int]:
    """A genome that maps to the given choices: each codon is ``choice + count·m`` for a random m, so codons
    are spread over ``[0, codon_size)`` as random ones are, then a random tail of ``tail`` × used codons."""
    with Draws.over(rng) as draws:
        genome = [c + n * draws.below(codon_size // n or 1) for c, n in choices]
        return genome + [draws.below(codon_size) for _ in range(int(len(genome) * tail))]
