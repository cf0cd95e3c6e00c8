"""A grammar as the mapper and the growers read it: its rules and terminals as tables of ints
(:class:`Tables`), and the bounds every phenotype keeps (:class:`Limits`).

Both :mod:`.mapping` (genome to phenotype) and :mod:`.growth` (random derivations) work over these tables,
so they live here, below both: neither of the two imports the other for them.
"""

from __future__ import annotations

from dataclasses import dataclass

from .grammar import MAX_DERIVATION_DEPTH, MAX_TREE_DEPTH, Grammar, Symbol, alternative_levels, terminal_levels


@dataclass(frozen=True)
class Limits:
    """Bounds every phenotype keeps. ``max_tree_depth`` is the behavior tree's (``Node.depth()``: a leaf is 1)."""

    max_derivation_depth: int = MAX_DERIVATION_DEPTH
    max_tree_depth: int = MAX_TREE_DEPTH
    max_wraps: int = 0


def merged(alt: tuple[Symbol, ...]) -> list[str | Symbol]:
    """An alternative with runs of terminals joined into one string; rule symbols stay."""
    out: list[str | Symbol] = []
    for s in alt:
        if s.rule:
            out.append(s)
        elif out and isinstance(out[-1], str):
            out[-1] += s.text
        elif s.text:
            out.append(s.text)
    return out


class Tables:
    """A grammar compiled to lists indexed by rule number and symbol code.

    Symbol codes: rules ``0..R-1``, terminals ``R..``; ``alt_symbols[r][k]`` is alternative ``k`` of rule
    ``r`` as codes (runs of terminals merged), ``offsets[r][k]`` the XML level of each relative to the
    alternative, ``counts[r]`` how many alternatives ``r`` has. ``texts``, ``nets`` and ``peaks`` are
    indexed by terminal code; ``alt_depth``/``alt_peak``/``recursive`` serve the growers."""

    def __init__(self, grammar: Grammar):
        self.names = [r.name for r in grammar.rules]
        index = {n: i for i, n in enumerate(self.names)}
        self.rules = len(self.names)
        self.texts: list[str] = [""] * self.rules
        self.nets: list[int] = [0] * self.rules
        self.peaks: list[int] = [0] * self.rules
        terminal_code: dict[str, int] = {}
        self.alt_depth, self.alt_peak, self.offsets = [], [], []
        self.alt_symbols: list[list[list[int]]] = []
        for rule in grammar.rules:
            alts = [merged(a) for a in rule.alternatives]
            codes = [[index[s.text] if isinstance(s, Symbol) else self._terminal(s, terminal_code) for s in a]
                     for a in alts]
            self.alt_symbols.append(codes)
            self.alt_depth.append([grammar.alternative_depth(a) for a in rule.alternatives])
            self.alt_peak.append([alternative_levels(a, grammar.min_tree_depth)[1] for a in rule.alternatives])
            self.offsets.append([self._offsets(c) for c in codes])
        self.counts = [len(c) for c in self.alt_symbols]
        self.start = index[grammar.start]
        self.cyclic = grammar.cyclic
        self.recursive = self._recursive()
        self.growth = None  # the growers' states over these tables (growth.Growth), made by the first grow

    def _terminal(self, text: str, known: dict[str, int]) -> int:
        if text not in known:
            known[text] = len(self.texts)
            net, peak, _ = terminal_levels(text)
            self.texts.append(text)
            self.nets.append(net)
            self.peaks.append(peak)
        return known[text]

    def _offsets(self, codes: list[int]) -> list[int]:
        """The XML nesting level, relative to the alternative, at each of its symbols."""
        level, out = 0, []
        for c in codes:
            out.append(level)
            level += self.nets[c] if c >= self.rules else 0
        return out

    def _recursive(self) -> list[list[bool]]:
        """``recursive[r][k]``: alternative k of rule r uses a rule that can derive itself again."""
        cyclic = [name in self.cyclic for name in self.names]
        return [[any(c < self.rules and cyclic[c] for c in alt) for alt in alts] for alts in self.alt_symbols]
