"""Execution-layer grammars: the BNF format of ``bnf.lark``, the checks a grammar must pass, and its analysis.

A grammar is the search space of grammatical evolution, so a mistake in it does not crash anything: it
silently makes the evolver useless (a rule that never terminates, a node the robot does not have, a
depth bound no tree can meet). Every such mistake is reported here, before a run starts, as
``path:line:col: message``. Grammars come in two dialects that mix freely: GE style with quoted
terminals (``"<Sequence>" <nodes> "</Sequence>"``, terminals that emit BT.CPP XML) and PonyGE2 style with
bare terminals (``<e> ::= <e> + <e> | x``), so grammars written for PonyGE2 or GEESE load unchanged.

:func:`parse_grammar` rejects what makes a grammar unusable by itself (syntax, duplicate or undefined
rules, rules without a finite derivation); :func:`check_grammar` then checks it against the limits of a
run and, for a *tree grammar* (one whose terminals hold XML tags), against the node palette.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from ..bt.nodes import Palette
from ..errors import AbteError, Position, did_you_mean

INFINITE = math.inf
MAX_TREE_DEPTH = 7          # Table 1: the behavior tree's depth (Node.depth() of the phenotype)
MAX_DERIVATION_DEPTH = 17   # the derivation tree's own bound, as in the authors' code

ESCAPES = {"n": "\n", "t": "\t", '"': '"', "'": "'", "\\": "\\"}
GE_RANGE = re.compile(r"GE_RANGE:(\d+)")
XML_TAG = re.compile(r"<(/?)([A-Za-z_][\w.:-]*)(?:\s[^<>]*?)?(/?)>")


@dataclass(frozen=True)
class Symbol:
    """A rule name (``rule`` true, ``text`` without the brackets) or a terminal's text."""

    text: str
    rule: bool
    pos: Position

    def __str__(self) -> str:
        return f"<{self.text}>" if self.rule else repr(self.text)


@dataclass(frozen=True)
class Rule:
    name: str
    alternatives: tuple[tuple[Symbol, ...], ...]
    pos: Position


@dataclass(frozen=True)
class Grammar:
    """A checked grammar: every rule defined once, every rule used is defined and can terminate.

    The first rule is the start rule. Analyses (minimum depths, tag structure) are computed on first use
    and kept, because the mapper and the initialisers ask for them constantly."""

    rules: tuple[Rule, ...]
    path: str = "<string>"

    @property
    def start(self) -> str:
        return self.rules[0].name

    @functools.cached_property
    def by_name(self) -> dict[str, Rule]:
        return {r.name: r for r in self.rules}

    def rule(self, name: str) -> Rule:
        return self.by_name[name]

    def terminals(self) -> Iterator[Symbol]:
        for rule in self.rules:
            for alt in rule.alternatives:
                yield from (s for s in alt if not s.rule)

    @functools.cached_property
    def min_depth(self) -> dict[str, float]:
        """Fewest expansions on the longest path of any derivation of each rule (a rule of terminals: 1)."""
        return _fixpoint(self, _depth_of_alternative)

    @functools.cached_property
    def is_tree(self) -> bool:
        """Whether the phenotypes are behavior trees: some terminal holds an XML tag."""
        return any(XML_TAG.search(t.text) for t in self.terminals())

    @functools.cached_property
    def min_tree_depth(self) -> dict[str, float]:
        """The shallowest behavior tree (XML nesting) each rule can derive; 0 for non-tree grammars."""
        return _fixpoint(self, lambda g, alt, table: alternative_levels(alt, table)[1])

    def alternative_depth(self, alt: tuple[Symbol, ...]) -> float:
        return _depth_of_alternative(self, alt, self.min_depth)

    def reachable(self) -> set[str]:
        seen, todo = {self.start}, [self.start]
        while todo:
            for alt in self.rule(todo.pop()).alternatives:
                for s in alt:
                    if s.rule and s.text not in seen:
                        seen.add(s.text)
                        todo.append(s.text)
        return seen


# --------------------------------------------------------------------------------------------- analysis

def _depth_of_alternative(grammar: Grammar, alt: tuple[Symbol, ...], table: dict[str, float]) -> float:
    return 1 + max((table[s.text] for s in alt if s.rule), default=0)


def _fixpoint(grammar: Grammar, measure) -> dict[str, float]:
    """Least ``min over alternatives of measure(alt)`` per rule, by iteration from infinity (Bellman-Ford
    style: a measure only ever decreases, and each pass settles at least one more level)."""
    table = {r.name: INFINITE for r in grammar.rules}
    changed = True
    while changed:
        changed = False
        for rule in grammar.rules:
            best = min(measure(grammar, alt, table) for alt in rule.alternatives)
            if best < table[rule.name]:
                table[rule.name], changed = best, True
    return table


def terminal_levels(text: str) -> tuple[int, int, int]:
    """``(net, peak, nodes)`` of a terminal's XML tags: the nesting change it leaves behind, the deepest
    level an element in it reaches (an element at the top is level 1), and how many elements it opens."""
    level = peak = nodes = 0
    for m in XML_TAG.finditer(text):
        closing, _, empty = m.groups()
        if closing:
            level -= 1
            continue
        nodes += 1
        peak = max(peak, level + 1)
        if not empty:
            level += 1
    return level, peak, nodes


def alternative_levels(alt: tuple[Symbol, ...], table: dict[str, float]) -> tuple[int, float]:
    """``(net, peak)`` of an alternative whose rules have the minimum tree depths in ``table``."""
    level, peak = 0, 0
    for s in alt:
        if s.rule:
            peak = max(peak, level + table[s.text])
        else:
            net, top, _ = terminal_levels(s.text)
            peak, level = max(peak, level + top), level + net
    return level, peak


# ---------------------------------------------------------------------------------------------- reading

@functools.cache
def _bnf_parser() -> Lark:
    return Lark(files(__package__).joinpath("bnf.lark").read_text(encoding="utf-8"), parser="lalr")


def read_grammar(path: str | Path) -> Grammar:
    """Read and check a BNF file (see :func:`parse_grammar`)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise AbteError(f"cannot read grammar: {err}", Position(str(path))) from None
    return parse_grammar(text, str(path))


def parse_grammar(text: str, path: str = "<string>") -> Grammar:
    """Parse BNF text; raise :class:`AbteError` on a syntax error, a duplicate or undefined rule, or a rule
    with no finite derivation."""
    try:
        tree = _bnf_parser().parse(text)
    except UnexpectedInput as err:
        raise _syntax_error(err, text, path) from None
    ponyge = any(t.type == "BARE" for t in tree.scan_values(lambda v: isinstance(v, Token)))
    rules = tuple(_rule(node, text, path, ponyge) for node in tree.children)
    if not rules:
        raise AbteError("grammar has no rules", Position(path, 1, 1), 'write one as <start> ::= "text" | <other>')
    _check_duplicates(rules)
    grammar = Grammar(rules, path)
    _check_undefined(grammar)
    _check_finite(grammar)
    return grammar


def _syntax_error(err: UnexpectedInput, text: str, path: str) -> AbteError:
    pos = Position(path, getattr(err, "line", 0) or 0, getattr(err, "column", 0) or 0)
    if isinstance(err, UnexpectedCharacters):
        char = text[err.pos_in_stream] if err.pos_in_stream < len(text) else ""
        if char in "\"'":
            return AbteError("unterminated string", pos, f"close it with {char} on the same line")
        return AbteError(f"unexpected character {char!r}", pos)
    if isinstance(err, UnexpectedToken) and err.token.type != "$END":
        found = str(err.token)
        if err.token.type == "NONTERMINAL":  # only unexpected where a rule must start
            return AbteError(f"expected '::=' after {found}", pos, f"a rule reads {found} ::= alternatives")
        return AbteError(f"expected a rule definition, found {found!r}", pos, "a rule reads <name> ::= alternatives")
    if isinstance(err, UnexpectedEOF):
        return AbteError("unexpected end of grammar", pos)
    return AbteError("syntax error", pos)


def _rule(node: Tree, text: str, path: str, ponyge: bool) -> Rule:
    define, alternatives = node.children
    name = define[1:define.index(">")]
    pos = Position(path, define.line, define.column)
    alts: list[tuple[Symbol, ...]] = []
    bars = [c for c in alternatives.children if isinstance(c, Token)]
    for i, alt in enumerate(c for c in alternatives.children if isinstance(c, Tree)):
        tokens = list(alt.children)
        if not tokens:
            at = bars[i] if i < len(bars) else (bars[i - 1] if bars else define)
            where = Position(path, at.line, at.column)
            raise AbteError(f"rule <{name}> has an empty alternative", where,
                            'write "" for the empty string, or remove the extra |')
        alts.extend(_alternatives(tokens, text, path, ponyge))
    return Rule(name, tuple(alts), pos)


def _alternatives(tokens: list[Token], text: str, path: str, ponyge: bool) -> list[tuple[Symbol, ...]]:
    """The symbols of one written alternative (PonyGE2's ``GE_RANGE:n`` stands for ``0 | 1 | … | n-1``).

    A grammar with bare terminals is read as PonyGE2 reads it: whitespace between two symbols on one line
    is text of the phenotype (``if <c>:``). A grammar of quoted terminals says all its text in quotes."""
    if len(tokens) == 1 and tokens[0].type == "BARE" and GE_RANGE.fullmatch(tokens[0]):
        pos = Position(path, tokens[0].line, tokens[0].column)
        return [(Symbol(str(k), False, pos),) for k in range(int(GE_RANGE.fullmatch(tokens[0])[1]))]
    symbols: list[Symbol] = []
    for before, token in zip([None, *tokens], tokens):
        if ponyge and before is not None:
            gap = text[before.end_pos:token.start_pos]
            if gap and "\n" not in gap:
                symbols.append(Symbol(gap, False, Position(path, before.end_line, before.end_column)))
        symbols.append(_symbol(token, path))
    return [tuple(symbols)]


def _symbol(token: Token, path: str) -> Symbol:
    pos = Position(path, token.line, token.column)
    if token.type == "NONTERMINAL":
        return Symbol(token[1:-1], True, pos)
    if token.type == "STRING":  # positioned at its text, inside the quote
        return Symbol(unescape(token[1:-1]), False, Position(path, token.line, token.column + 1))
    return Symbol(str(token), False, pos)


def unescape(body: str) -> str:
    r"""The text of a quoted terminal: ``\"``, ``\'``, ``\\``, ``\n``, ``\t``; other backslashes stay."""
    return re.sub(r"\\(.)", lambda m: ESCAPES.get(m[1], m[0]), body)


def _check_duplicates(rules: tuple[Rule, ...]) -> None:
    first: dict[str, Rule] = {}
    for rule in rules:
        if rule.name in first:
            raise AbteError(f"rule <{rule.name}> is defined twice", rule.pos,
                            f"first defined at line {first[rule.name].pos.line}; join the alternatives with |")
        first[rule.name] = rule


def _check_undefined(grammar: Grammar) -> None:
    for rule in grammar.rules:
        for alt in rule.alternatives:
            for s in alt:
                if s.rule and s.text not in grammar.by_name:
                    raise AbteError(f"rule <{s.text}> is used but never defined", s.pos,
                                    did_you_mean(s.text, grammar.by_name, lambda n: f"<{n}>"))


def _check_finite(grammar: Grammar) -> None:
    depth = grammar.min_depth
    for rule in grammar.rules:
        if depth[rule.name] < INFINITE:
            continue
        if all(any(s.rule and s.text == rule.name for s in alt) for alt in rule.alternatives):
            raise AbteError(f"rule <{rule.name}> never stops expanding: every alternative uses <{rule.name}> again",
                            rule.pos, f"add an alternative without <{rule.name}>")
        stuck = sorted({s.text for alt in rule.alternatives for s in alt if s.rule and depth[s.text] == INFINITE})
        names = ", ".join(f"<{n}>" for n in stuck)
        raise AbteError(f"rule <{rule.name}> has no finite derivation", rule.pos,
                        f"every alternative needs {names}, which never stops expanding" if len(stuck) == 1
                        else f"every alternative needs one of {names}, which never stop expanding")


# --------------------------------------------------------------------------------------------- checking

def check_grammar(grammar: Grammar, palette: Palette | None = None,
                  max_derivation_depth: int = MAX_DERIVATION_DEPTH, max_tree_depth: int = MAX_TREE_DEPTH) -> list[str]:
    """Check ``grammar`` against the depth limits of a run and, for a tree grammar, against ``palette``.

    Returns the warnings (unreachable rules) as ``path:line:col: warning: …`` lines; raises
    :class:`AbteError` on the first error."""
    _check_depths(grammar, max_derivation_depth, max_tree_depth)
    if grammar.is_tree:
        _check_tags(grammar, palette)
    used = grammar.reachable()
    return [f"{r.pos}: warning: rule <{r.name}> is never used (unreachable from <{grammar.start}>)"
            for r in grammar.rules if r.name not in used]


def check_file(path: str | Path, palette: Palette | None = None) -> list[str]:
    """``abte check`` for a grammar file: read it, check it with the default limits, return the warnings."""
    return check_grammar(read_grammar(path), palette)


def _check_depths(grammar: Grammar, max_derivation_depth: int, max_tree_depth: int) -> None:
    start = grammar.rule(grammar.start)
    need = grammar.min_depth[start.name]
    if need > max_derivation_depth:
        raise AbteError(f"rule <{start.name}> needs derivation depth {need}, more than the max derivation "
                        f"depth {max_derivation_depth}", start.pos,
                        "shorten the chain of rules or raise max_derivation_depth")
    tree = grammar.min_tree_depth[start.name]
    if grammar.is_tree and tree > max_tree_depth:
        raise AbteError(f"the shallowest tree <{start.name}> derives has depth {tree}, more than the max tree "
                        f"depth {max_tree_depth}", start.pos, "nest fewer control nodes or raise max_tree_depth")


def _check_tags(grammar: Grammar, palette: Palette | None) -> None:
    """Each alternative of a tree grammar is balanced XML (so every phenotype is), naming palette nodes."""
    for rule in grammar.rules:
        for alt in rule.alternatives:
            _check_balanced(rule, alt, palette)


def _check_balanced(rule: Rule, alt: tuple[Symbol, ...], palette: Palette | None) -> None:
    open_tags: list[tuple[str, Position]] = []
    for s in alt:
        if s.rule:
            continue
        for m in XML_TAG.finditer(s.text):
            closing, name, empty = m.groups()
            pos = Position(s.pos.path, s.pos.line, s.pos.col + m.start())
            if palette is not None and not closing:
                palette.require(name, pos)
            if closing:
                if not open_tags or open_tags[-1][0] != name:
                    opened = f"<{open_tags[-1][0]}>" if open_tags else "no open element"
                    raise AbteError(f"</{name}> closes {opened} in rule <{rule.name}>", pos,
                                    "in a tree grammar every alternative is balanced XML")
                open_tags.pop()
            elif not empty:
                open_tags.append((name, pos))
    if open_tags:
        name, pos = open_tags[-1]
        raise AbteError(f"<{name}> is not closed in the same alternative of rule <{rule.name}>", pos,
                        "in a tree grammar every alternative is balanced XML")
