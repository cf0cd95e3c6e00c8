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

Size: over 400 lines, because the parser, the static checks and the analyses the mapper reads (derivation
levels, cyclic rules) share one rule table; the checks against a run's limits are the next seam.
"""

from __future__ import annotations

import functools
import math
import re
from collections import Counter, deque
from collections.abc import Iterator
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from ..bt.nodes import Palette
from ..errors import AbteError, Errors, GrammarError, Position, did_you_mean, excerpt, raise_all, raises

INFINITE = math.inf
MAX_TREE_DEPTH = 7          # Table 1: the behavior tree's depth (Node.depth() of the phenotype)
MAX_DERIVATION_DEPTH = 17   # the derivation tree's own bound, as in the authors' code
DERIVATION_DEPTH_LIMIT = 250  # the largest bound a user may set: derivations are expanded recursively
TREE_DEPTH_LIMIT = 200        # the largest tree depth bound: XML nesting stops at 256 (xmlsafe)

MAX_GRAMMAR_BYTES = 1024 * 1024  # a grammar file, read no further
MAX_RULES = 5000
MAX_ALTERNATIVES = 100_000  # over all rules, GE_RANGE:n counting n
MAX_RANGE = 10_000  # the n of GE_RANGE:n

ESCAPES = {"n": "\n", "t": "\t", '"': '"', "'": "'", "\\": "\\"}
GE_RANGE = re.compile(r"GE_RANGE:(\d+)")
# Not XML 1.0 text (outside its Char production: controls but tab and newlines, surrogates, U+FFFE/FFFF),
# written as the few code points it is rather than the negation of the many it is not, whose set the
# regex compiler would build over the whole of Unicode at every start (a tenth of abte check's).
NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")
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

    @functools.cached_property
    def cyclic(self) -> frozenset[str]:
        """The rules that can derive themselves again (on a cycle of rule uses), in linear time."""
        uses = {r.name: sorted({s.text for alt in r.alternatives for s in alt if s.rule and s.text in self.by_name})
                for r in self.rules}
        return frozenset(n for group in _components(uses) for n in group
                         if len(group) > 1 or n in uses[n])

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


def _components(graph: dict[str, list[str]]) -> list[list[str]]:
    """The strongly connected components of ``graph`` (Tarjan's algorithm, iterative so that a chain of
    thousands of rules needs no deep recursion)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    groups: list[list[str]] = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(graph[root]))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, edges = work[-1]
            nxt = next(edges, None)
            if nxt is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    group = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        group.append(member)
                        if member == node:
                            break
                    groups.append(group)
            elif nxt not in index:
                index[nxt] = low[nxt] = len(index)
                stack.append(nxt)
                on_stack.add(nxt)
                work.append((nxt, iter(graph[nxt])))
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
    return groups


def _fixpoint(grammar: Grammar, measure) -> dict[str, float]:
    """Least ``min over alternatives of measure(alt)`` per rule, by chaotic iteration from infinity: a rule
    is measured again only when a rule it uses got smaller (a worklist), so a chain of rules settles in
    one sweep, in time linear in the grammar's size, where repeated passes over every rule take quadratic
    time. Measures only ever decrease and are integers, so it ends; the result is Bellman-Ford's."""
    table = {r.name: INFINITE for r in grammar.rules}
    users: dict[str, set[str]] = {r.name: set() for r in grammar.rules}
    for rule in grammar.rules:
        for alt in rule.alternatives:
            for s in alt:
                if s.rule and s.text in users:
                    users[s.text].add(rule.name)
    todo = deque(reversed([r.name for r in grammar.rules]))  # rules of terminals tend to come last
    queued = set(todo)
    while todo:
        name = todo.popleft()
        queued.discard(name)
        best = min((measure(grammar, alt, table) for alt in grammar.rule(name).alternatives), default=INFINITE)
        if best < table[name]:
            table[name] = best
            fresh = users[name] - queued
            todo.extend(sorted(fresh))
            queued |= fresh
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


@raises(GrammarError)
def read_grammar(path: str | Path) -> Grammar:
    """Read and check a BNF file (see :func:`parse_grammar`): a regular UTF-8 file (a byte-order mark is
    skipped) of at most :data:`MAX_GRAMMAR_BYTES`."""
    from ..atomic import read_bytes

    data = read_bytes(path, MAX_GRAMMAR_BYTES)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line, col = data.count(b"\n", 0, err.start) + 1, err.start - data.rfind(b"\n", 0, err.start)
        raise GrammarError("grammar is not UTF-8 text", Position(str(path), line, col), "save it as UTF-8") from None
    return parse_grammar(text, str(path))


def parse_grammar(text: str, path: str = "<string>") -> Grammar:
    """Parse BNF text; raise :class:`GrammarError` on a syntax error, a duplicate or undefined rule, or a rule
    with no finite derivation."""
    tree = _parse_bnf(text, path)
    ponyge = any(t.type == "BARE" for t in tree.scan_values(lambda v: isinstance(v, Token)))
    if len(tree.children) > MAX_RULES:
        raise GrammarError(f"grammar has {len(tree.children)} rules, over the limit of {MAX_RULES}",
                           Position(path, 1, 1))
    errors = Errors()
    rules = [rule for node in tree.children if (rule := errors.attempt(_rule, node, text, path, ponyge))]
    errors.raise_all()
    if not rules:
        raise GrammarError("grammar has no rules", Position(path, 1, 1), 'write one as <start> ::= "text" | <other>')
    if sum(len(r.alternatives) for r in rules) > MAX_ALTERNATIVES:
        raise GrammarError(f"grammar has more than {MAX_ALTERNATIVES} alternatives", Position(path, 1, 1))
    raise_all(_duplicates(rules))
    grammar = Grammar(tuple(rules), path)
    raise_all(_undefined(grammar))
    raise_all(_infinite(grammar))
    return grammar


def _parse_bnf(text: str, path: str) -> Tree:
    """The parse tree of BNF text, or every syntax error in it. Lark's LALR parser calls ``recover`` at each
    error and goes on: the lexer skips the rest of a line it cannot read (an unterminated string is the
    one such line, as no token spans lines), and the parser drops a token no rule can start with. Text
    before the first rule is one error, however many tokens it holds."""
    errors: list[UnexpectedInput] = []

    def recover(err: UnexpectedInput) -> bool:
        if isinstance(err, UnexpectedCharacters):
            state = err.interactive_parser.lexer_thread.state
            start = state.line_ctr.char_pos
            end = text.find("\n", start)
            state.line_ctr.feed(text[start:end if end >= 0 else len(text)] or text[start:start + 1])
        if not (isinstance(err, UnexpectedToken) and any(isinstance(e, UnexpectedToken) for e in errors)):
            errors.append(err)
        return True

    tree = _bnf_parser().parse(text, on_error=recover)
    raise_all(_syntax_error(err, text, path) for err in errors)
    return tree


def _syntax_error(err: UnexpectedInput, text: str, path: str) -> GrammarError:
    pos = Position(path, getattr(err, "line", 0) or 0, getattr(err, "column", 0) or 0)
    if isinstance(err, UnexpectedCharacters):
        char = text[err.pos_in_stream] if err.pos_in_stream < len(text) else ""
        if char in "\"'":
            return GrammarError("unterminated string", pos, f"close it with {char} on the same line")
        return GrammarError(f"unexpected character {char!r}", pos)
    if isinstance(err, UnexpectedToken) and err.token.type != "$END":
        found = str(err.token)
        if err.token.type == "NONTERMINAL":  # only unexpected where a rule must start
            return GrammarError(f"expected '::=' after {found}", pos, f"a rule reads {found} ::= alternatives")
        return GrammarError(f"expected a rule definition, found {excerpt(found)}", pos, "a rule reads <name> ::= alternatives")
    if isinstance(err, UnexpectedEOF):
        return GrammarError("unexpected end of grammar", pos)
    return GrammarError("syntax error", pos)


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
            raise GrammarError(f"rule <{name}> has an empty alternative", where,
                               'write "" for the empty string, or remove the extra |')
        alts.extend(_alternatives(tokens, text, path, ponyge))
    return Rule(name, tuple(alts), pos)


def _alternatives(tokens: list[Token], text: str, path: str, ponyge: bool) -> list[tuple[Symbol, ...]]:
    """The symbols of one written alternative (PonyGE2's ``GE_RANGE:n`` stands for ``0 | 1 | … | n-1``).

    A grammar with bare terminals is read as PonyGE2 reads it: whitespace between two symbols on one line
    is text of the phenotype (``if <c>:``). A grammar of quoted terminals says all its text in quotes."""
    if len(tokens) == 1 and tokens[0].type == "BARE" and GE_RANGE.fullmatch(tokens[0]):
        pos = Position(path, tokens[0].line, tokens[0].column)
        digits = GE_RANGE.fullmatch(tokens[0])[1]
        n = int(digits) if len(digits) <= len(str(MAX_RANGE)) else MAX_RANGE + 1
        if not 1 <= n <= MAX_RANGE:
            shown = digits if len(digits) <= 12 else f"{digits[:9]}…"
            raise GrammarError(f"GE_RANGE:{shown} must give 1 to {MAX_RANGE} alternatives", pos,
                               "the limits are listed in docs/limits.md")
        return [(Symbol(str(k), False, pos),) for k in range(n)]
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


def _duplicates(rules: list[Rule]) -> Iterator[GrammarError]:
    first: dict[str, Rule] = {}
    for rule in rules:
        if rule.name in first:
            yield GrammarError(f"rule <{rule.name}> is defined twice", rule.pos,
                               f"first defined at line {first[rule.name].pos.line}; join the alternatives with |")
        first.setdefault(rule.name, rule)


def _undefined(grammar: Grammar) -> Iterator[GrammarError]:
    for rule in grammar.rules:
        for alt in rule.alternatives:
            for s in alt:
                if s.rule and s.text not in grammar.by_name:
                    yield GrammarError(f"rule <{s.text}> is used but never defined", s.pos,
                                       did_you_mean(s.text, grammar.by_name, lambda n: f"<{n}>"))


def _infinite(grammar: Grammar) -> Iterator[GrammarError]:
    depth = grammar.min_depth
    for rule in grammar.rules:
        if depth[rule.name] < INFINITE:
            continue
        if all(any(s.rule and s.text == rule.name for s in alt) for alt in rule.alternatives):
            yield GrammarError(f"rule <{rule.name}> never stops expanding: every alternative uses <{rule.name}> again",
                               rule.pos, f"add an alternative without <{rule.name}>")
            continue
        stuck = sorted({s.text for alt in rule.alternatives for s in alt if s.rule and depth[s.text] == INFINITE})
        names = ", ".join(f"<{n}>" for n in stuck)
        yield GrammarError(f"rule <{rule.name}> has no finite derivation", rule.pos,
                           f"every alternative needs {names}, which never stops expanding" if len(stuck) == 1
                           else f"every alternative needs one of {names}, which never stop expanding")


# --------------------------------------------------------------------------------------------- checking

@raises(GrammarError)
def check_grammar(grammar: Grammar, palette: Palette | None = None,
                  max_derivation_depth: int = MAX_DERIVATION_DEPTH, max_tree_depth: int = MAX_TREE_DEPTH) -> list[str]:
    """Check ``grammar`` against the depth limits of a run and, for a tree grammar, against ``palette``.

    Returns the warnings (unreachable rules, alternatives written more than once) as
    ``path:line:col: warning: …`` lines; raises :class:`GrammarError` with every error found."""
    errors = list(_depth_errors(grammar, max_derivation_depth, max_tree_depth))
    if grammar.is_tree:
        errors += _tag_errors(grammar, palette)
    start = grammar.rule(grammar.start)
    if _fixpoint(grammar, _silence)[start.name]:
        errors.append(GrammarError(f"every phenotype of <{start.name}> is empty", start.pos,
                                   "a phenotype is the text of the terminals derived; give it a non-empty one"))
    raise_all(errors)
    used = grammar.reachable()
    return [*(f"{r.pos}: warning: rule <{r.name}> is never used (unreachable from <{grammar.start}>)"
              for r in grammar.rules if r.name not in used), *_repeated_alternatives(grammar)]


def _repeated_alternatives(grammar: Grammar) -> Iterator[str]:
    """An alternative written k times in one rule is chosen k times as often as one written once. PonyGE2's
    grammars weight alternatives so (``Keijzer6.bnf``: ``x[:, 0]`` four times), and the mapping does the
    same, but in a grammar of distinct alternatives a copy is more likely a slip: say so."""
    for rule in grammar.rules:
        keys = [tuple((s.text, s.rule) for s in alt) for alt in rule.alternatives]
        times, seen = Counter(keys), Counter()
        for alt, key in zip(rule.alternatives, keys):
            seen[key] += 1
            if seen[key] == 2:  # at the first copy
                yield (f"{alt[0].pos}: warning: rule <{rule.name}> has the alternative {' '.join(map(str, alt))} "
                       f"{times[key]} times, so it is chosen {times[key]} times as often as one written once "
                       "(remove the copies unless that weight is meant)")


def check_file(path: str | Path, palette: Palette | None = None) -> list[str]:
    """``abte check`` for a grammar file: read it, check it with the default limits, return the warnings."""
    return check_grammar(read_grammar(path), palette)


def _silence(grammar: Grammar, alt: tuple[Symbol, ...], table: dict[str, float]) -> int:
    """0 when ``alt`` can derive some text, 1 when it derives only the empty string (for :func:`_fixpoint`)."""
    return 0 if any(table[s.text] == 0 if s.rule else s.text for s in alt) else 1


def _depth_errors(grammar: Grammar, max_derivation_depth: int, max_tree_depth: int) -> Iterator[GrammarError]:
    start = grammar.rule(grammar.start)
    need = grammar.min_depth[start.name]
    if need > max_derivation_depth:
        yield GrammarError(f"rule <{start.name}> needs derivation depth {need}, more than the max derivation "
                           f"depth {max_derivation_depth}", start.pos,
                           "shorten the chain of rules or raise max_derivation_depth")
    tree = grammar.min_tree_depth[start.name]
    if grammar.is_tree and tree > max_tree_depth:
        yield GrammarError(f"the shallowest tree <{start.name}> derives has depth {tree}, more than the max tree "
                           f"depth {max_tree_depth}", start.pos, "nest fewer control nodes or raise max_tree_depth")


def _tag_errors(grammar: Grammar, palette: Palette | None) -> list[AbteError]:
    """Each alternative of a tree grammar is balanced XML (so every phenotype is), naming palette nodes."""
    errors = Errors()
    for rule in grammar.rules:
        for alt in rule.alternatives:
            errors.attempt(_check_balanced, rule, alt, palette)
    return errors


def _check_balanced(rule: Rule, alt: tuple[Symbol, ...], palette: Palette | None) -> None:
    open_tags: list[tuple[str, Position]] = []
    for s in alt:
        if s.rule:
            continue
        stray = re.search(r"[^ \t\r\n]", XML_TAG.sub("", s.text)) or NOT_XML.search(s.text)
        if stray:
            raise GrammarError(f"terminal {excerpt(s.text)} of rule <{rule.name}> holds {stray[0]!r} outside a whole XML tag",
                               s.pos, "in a tree grammar a terminal holds whole tags, such as \"<Sequence>\", "
                               "and spaces between them")
        for m in XML_TAG.finditer(s.text):
            closing, name, empty = m.groups()
            pos = Position(s.pos.path, s.pos.line, s.pos.col + m.start())
            if palette is not None and not closing:
                palette.require(name, pos)
            if closing:
                if not open_tags or open_tags[-1][0] != name:
                    opened = f"<{open_tags[-1][0]}>" if open_tags else "no open element"
                    raise GrammarError(f"</{name}> closes {opened} in rule <{rule.name}>", pos,
                                       "in a tree grammar every alternative is balanced XML")
                open_tags.pop()
            elif not empty:
                open_tags.append((name, pos))
    if open_tags:
        name, pos = open_tags[-1]
        raise GrammarError(f"<{name}> is not closed in the same alternative of rule <{rule.name}>", pos,
                           "in a tree grammar every alternative is balanced XML")
