"""Grammar analysis benchmark: chains of N rules (``<r0> ::= <r1> | "a" <r1>`` … ``<rN> ::= "x"``), the worst
case for repeated passes, analysed by the worklist fixpoint and Tarjan's components of
:mod:`abte_dsl.ge.grammar` against the baseline measured in the same run: the previous algorithms, one pass
over every rule until nothing changes (Bellman-Ford) for the minimum depths, and a closure from every rule
for the recursive ones. Both must give the same tables before a ratio is printed.

    python bench/grammar.py [--sizes 300,600,1200]
"""

from __future__ import annotations

import argparse
import time

from abte_dsl.ge import grammar as ge

INFINITE = float("inf")


def chain(n: int) -> str:
    return "".join(f'<r{i}> ::= <r{i + 1}> | "a" <r{i + 1}>\n' for i in range(n)) + f'<r{n}> ::= "x"\n'


def passes(g: ge.Grammar) -> dict[str, float]:
    """The baseline minimum depths: every rule, again and again, until a pass changes nothing."""
    table = {r.name: INFINITE for r in g.rules}
    changed = True
    while changed:
        changed = False
        for rule in g.rules:
            best = min(ge._depth_of_alternative(g, alt, table) for alt in rule.alternatives)
            if best < table[rule.name]:
                table[rule.name], changed = best, True
    return table


def closures(g: ge.Grammar) -> frozenset[str]:
    """The baseline recursive rules: a rule is recursive when the closure of its uses reaches it."""
    uses = {r.name: {s.text for alt in r.alternatives for s in alt if s.rule} for r in g.rules}
    found = set()
    for name in uses:
        seen, todo = set(uses[name]), list(uses[name])
        while todo:
            for nxt in uses[todo.pop()] - seen:
                seen.add(nxt)
                todo.append(nxt)
        if name in seen:
            found.add(name)
    return frozenset(found)


def timed(work):
    start = time.perf_counter()
    result = work()
    return result, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="300,600,1200")
    sizes = [int(n) for n in parser.parse_args().sizes.split(",")]
    print(f"{'rules':>6} {'baseline s':>11} {'ours s':>9} {'ratio':>7}")
    for n in sizes:
        g = ge.parse_grammar(chain(n))
        (old_depth, old_cyclic), baseline = timed(lambda: (passes(g), closures(g)))
        (new_depth, new_cyclic), ours = timed(lambda: (ge._fixpoint(g, ge._depth_of_alternative), g.cyclic))
        assert new_depth == old_depth and new_cyclic == old_cyclic, "the two analyses disagree"
        print(f"{n + 1:>6} {baseline:>11.3f} {ours:>9.4f} {baseline / ours:>6.0f}x")


if __name__ == "__main__":
    main()
