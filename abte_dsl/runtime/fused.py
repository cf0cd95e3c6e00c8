"""A memoryless tree run as a flat program: the GE's fitness runs thousands of small trees a second.

When every leaf completes in the tick that calls it (returns SUCCESS or FAILURE, never RUNNING) — the
Disaster Rescue world's leaves do — a tree of Sequences, Fallbacks, Inverters, ForceSuccess/ForceFailure,
RetryUntilSuccessful and constants keeps no state between ticks, and one tick is a boolean expression
over its leaves: ``Sequence`` is ``and``, ``Fallback`` is ``or``, each short-circuiting where BT.CPP's
node returns, and a retry of N attempts is its child until it succeeds, N times at most. (BT.CPP's retry
returns RUNNING after each failed attempt and wakes the tree, which ticks its root again at once; a
Sequence or Fallback resumes at the running child, so the tick goes on where it stood, as the loop does.) A
:class:`Fuser` flattens a compact phenotype (:func:`~abte_dsl.bt.phenotype.flatten`: its nodes in
preorder, and where each subtree ends) and runs that as it stands: a :class:`Program` is the list of
each node's operation beside the list of subtree ends, with no object per node and no statuses to
reset, and a tick evaluates it from the root, hopping over the subtrees that short-circuit skips. What
it cannot fuse (another node, an attribute, a leaf it was not given) it declines, and the caller
compiles the tree as usual (:class:`~abte_dsl.runtime.compiler.Loader`); a property test
(``tests/test_fast_paths.py``) holds the two to the same statuses, leaf calls and world.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from ..bt.nodes import Palette
from ..bt.phenotype import Shape, Tokens, flatten
from .status import Status

S, F = Status.SUCCESS, Status.FAILURE
Tick = Callable[[], Status]

# The operations of a program; RETRY + k is a RetryUntilSuccessful of k + 1 attempts, a leaf is LEAF + its
# index among the program's leaves.
SEQUENCE, FALLBACK, INVERTER, FORCE_SUCCESS, FORCE_FAILURE, ALWAYS_SUCCESS, ALWAYS_FAILURE, RETRY = range(8)
MAX_ATTEMPTS = 9  # the retries fused: num_attempts="1" to "9"; others are compiled node by node
LEAF = RETRY + MAX_ATTEMPTS
OPERATIONS = {"Sequence": SEQUENCE, "Fallback": FALLBACK, "Inverter": INVERTER, "ForceSuccess": FORCE_SUCCESS,
              "ForceFailure": FORCE_FAILURE, "AlwaysSuccess": ALWAYS_SUCCESS, "AlwaysFailure": ALWAYS_FAILURE}
RETRIES = tuple(("RetryUntilSuccessful", f' num_attempts="{k + 1}"', RETRY + k) for k in range(MAX_ATTEMPTS))


class Program:
    """A fused tree, ticked like :class:`~abte_dsl.runtime.tree.Tree` (``tick_once``), with nothing to
    reset between runs: the flat tree (:func:`~abte_dsl.bt.phenotype.flatten`), whose codes are the
    nodes' operations, and the leaves' ticks."""

    memoryless = True

    def __init__(self, ops: list[int], ends: list[int], leaves: tuple[Tick, ...]):
        self.ops, self.ends, self.leaves = ops, ends, leaves

    def tick_once(self) -> Status:
        return S if self.run(0) else F

    def reset(self) -> None:
        """Nothing to do: a fused tree keeps no state."""

    def run(self, i: int) -> bool:
        """Tick node ``i``: whether it succeeded."""
        op = self.ops[i]
        if op >= LEAF:
            return self.leaves[op - LEAF]() is S
        if op <= FALLBACK:  # the children in turn, until one fails (Sequence) or succeeds (Fallback)
            want, j, end = op == FALLBACK, i + 1, self.ends[i]
            while j < end:
                op = self.ops[j]  # most children are leaves: called here, not through run
                if (self.leaves[op - LEAF]() is S if op >= LEAF else self.run(j)) == want:
                    return want
                j = self.ends[j]
            return not want
        if op == INVERTER:
            return not self.run(i + 1)
        if op <= FORCE_FAILURE:
            self.run(i + 1)
            return op == FORCE_SUCCESS
        if op >= RETRY:  # the child until it succeeds, op - RETRY + 1 attempts at most
            for _ in range(op - RETRY + 1):
                if self.run(i + 1):
                    return True
            return False
        return op == ALWAYS_SUCCESS


class Fuser:
    """``Fuser(leaves, palette)(text) -> (Program, shape) | None`` for ``leaves`` that only ever return
    SUCCESS or FAILURE (the caller's promise), bound by palette name."""

    def __init__(self, leaves: Mapping[str, Tick], palette: Palette):
        named = [tag for tag in palette if tag in leaves and tag not in OPERATIONS]
        self.leaves = tuple(leaves[tag] for tag in named)
        ops = {**{tag: LEAF + k for k, tag in enumerate(named)}, **OPERATIONS}
        forms = RETRIES if "RetryUntilSuccessful" in palette else ()
        self.tokens = Tokens(palette, ops.get, forms)  # each node's code is its operation

    def __call__(self, text: str) -> tuple[Program, Shape] | None:
        flat = flatten(text, self.tokens)
        if flat is None:
            return None
        ops, ends, shape = flat
        return Program(ops, ends, self.leaves), shape
