"""A memoryless tree fused into closures: the GE's fitness runs thousands of small trees a second.

When every leaf completes in the tick that calls it (returns SUCCESS or FAILURE, never RUNNING) — the
Disaster Rescue world's leaves do — a tree of Sequences, Fallbacks, Inverters, ForceSuccess/ForceFailure
and constants keeps no state between ticks, and one tick is a boolean expression over its leaves:
``Sequence`` is ``and``, ``Fallback`` is ``or``, each short-circuiting where BT.CPP's node returns. A
:class:`Fuser` folds a compact phenotype (:func:`~abte_dsl.bt.phenotype.fold_compact`) straight into
nested closures, one per node, with no node objects and no statuses to reset, and a tick is one call of
the root's closure. What it cannot fuse (another node, an attribute, a leaf it was not given) it
declines, and the caller compiles the tree as usual (:class:`~abte_dsl.runtime.compiler.Loader`); a
property test (``tests/test_fast_paths.py``) holds the two to the same statuses, leaf calls and world.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from ..bt.nodes import Palette
from ..bt.phenotype import Shape, compact_tokens, fold_compact
from .status import Status

S, F = Status.SUCCESS, Status.FAILURE
Tick = Callable[[], Status]


class Fused:
    """A fused tree, ticked like :class:`~abte_dsl.runtime.tree.Tree` (``tick_once``), with nothing to
    reset between runs."""

    __slots__ = ("tick_once",)
    memoryless = True

    def __init__(self, tick_once: Tick):
        self.tick_once = tick_once

    def reset(self) -> None:
        """Nothing to do: a fused tree keeps no state."""


class Fuser:
    """``Fuser(leaves, palette)(text) -> (Fused, shape) | None`` for ``leaves`` that only ever return
    SUCCESS or FAILURE (the caller's promise), bound by palette name."""

    def __init__(self, leaves: Mapping[str, Tick], palette: Palette):
        known = {**CONSTANTS, **leaves}
        self.tokens = compact_tokens(palette, known.get, CONTROLS.get, lambda tag: tag in known or tag in CONTROLS)

    def __call__(self, text: str) -> tuple[Fused, Shape] | None:
        folded = fold_compact(text, self.tokens)
        if folded is None:
            return None
        root, shape = folded
        return Fused(root), shape


# Each builder takes the node's children's ticks as a list (the fold's own), so a node costs one call.

# -- Sequence: and ------------------------------------------------------------------------------------

def _sequence(kids: list[Tick]) -> Tick:
    if len(kids) == 1:
        return kids[0]
    if len(kids) == 2:
        a, b = kids
        return lambda: S if a() is S and b() is S else F
    if len(kids) == 3:
        a, b, c = kids
        return lambda: S if a() is S and b() is S and c() is S else F
    if len(kids) == 4:
        a, b, c, d = kids
        return lambda: S if a() is S and b() is S and c() is S and d() is S else F
    kids = tuple(kids)

    def tick() -> Status:
        for kid in kids:
            if kid() is not S:
                return F
        return S
    return tick


# -- Fallback: or (Sequence's mirror image: written out, as a shared helper would cost a call per tick) ---

def _fallback(kids: list[Tick]) -> Tick:
    if len(kids) == 1:
        return kids[0]
    if len(kids) == 2:
        a, b = kids
        return lambda: S if a() is S or b() is S else F
    if len(kids) == 3:
        a, b, c = kids
        return lambda: S if a() is S or b() is S or c() is S else F
    if len(kids) == 4:
        a, b, c, d = kids
        return lambda: S if a() is S or b() is S or c() is S or d() is S else F
    kids = tuple(kids)

    def tick() -> Status:
        for kid in kids:
            if kid() is S:
                return S
        return F
    return tick


# -- decorators and constants -------------------------------------------------------------------------

def _inverter(kids: list[Tick]) -> Tick:
    (a,) = kids
    return lambda: F if a() is S else S


def _force(value: Status) -> Callable[[list[Tick]], Tick]:
    def force(kids: list[Tick]) -> Tick:
        (a,) = kids

        def tick() -> Status:
            a()
            return value
        return tick
    return force


CONTROLS: dict[str, Callable[[list[Tick]], Tick]] = {
    "Sequence": _sequence, "Fallback": _fallback, "Inverter": _inverter,
    "ForceSuccess": _force(S), "ForceFailure": _force(F)}
CONSTANTS: dict[str, Tick] = {"AlwaysSuccess": lambda: S, "AlwaysFailure": lambda: F}
