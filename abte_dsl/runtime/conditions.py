"""Pre- and post-condition attributes (``_failureIf``, ``_successIf``, ``_skipIf``, ``_while``;
``_onSuccess``, ``_onFailure``, ``_post``, ``_onHalted``) as BT.CPP's ``TreeNode::executeTick`` and
``haltNode`` run them.

The order is BT.CPP's: from IDLE the preconditions are tried as listed above and the first that holds
(``_while``: that fails) gives the status without ticking the node; while RUNNING only ``_while`` is
tried, and a false one halts the node and skips it. After a SUCCESS or FAILURE, ``_onSuccess`` or
``_onFailure`` runs, then ``_post``. A halt runs ``_onHalted`` after the node's own halt; ``Tree.halt``
halts every node, so every ``_onHalted`` runs then, as in ``Tree::haltTree``.

Only a node that carries one of them is wrapped, so a tree without them ticks exactly as before. (A class
of its own per such node, derived from the node's class, was tried and measured slower: the node classes'
shared code then sees two types at the same attribute sites, and every node of that class pays.)
"""

from __future__ import annotations

from ..bt.xml import CONDITIONS
from . import numeric
from .actions import Code
from .controls import FOLDED
from .leaves import StatefulLeaf, _bad_result, _StatefulLeaf, _SyncLeaf
from .status import _LEAF_RESULT, FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS

PRE, POST = CONDITIONS[:4], CONDITIONS[4:]
_TAKES = {"_failureIf": FAILURE, "_successIf": SUCCESS, "_skipIf": SKIPPED}
_STATUSES = {"IDLE": IDLE, "RUNNING": RUNNING, "SKIPPED": SKIPPED}  # written into the leaves' ticks


def condition(built, scripts: dict[str, Code], fuse: bool = True):
    """``built`` (a compiled node) wrapped to run ``scripts`` around its tick and halt: by a wrapper whose
    tick does only what its scripts need when they are all preconditions or all post-conditions (a leaf
    with one precondition, when ``fuse``, as one node: :func:`_guarded_leaf`)."""
    if len(scripts) == 1 and next(iter(scripts)) in _TAKES:
        (name, code), = scripts.items()
        return (fuse and _guarded_leaf(built, code, _TAKES[name])) or _Guarded(built, scripts)
    if all(k in ("_onSuccess", "_onFailure", "_post") for k in scripts):
        if type(built) in FOLDED and built.after is None:
            built.after = _after(scripts)
            return built
        return _Posted(built, scripts)
    return _Conditioned(built, scripts)


def _after(scripts: dict[str, Code]) -> tuple:
    """``after[status]`` for a control that runs its post-conditions itself: after a SUCCESS
    ``_onSuccess``, after a FAILURE ``_onFailure``, then ``_post`` (``TreeNode::checkPostConditions``);
    None where there is nothing to run."""
    post = [scripts["_post"].run] if "_post" in scripts else []
    runs = ([scripts[k].run for k in (name,) if k in scripts] + post for name in ("_onSuccess", "_onFailure"))
    return (None, None, *(_in_turn(r) for r in runs))


def _in_turn(runs: list):
    """One call running ``runs`` in turn: the only one itself, None for none."""
    if len(runs) <= 1:
        return runs[0] if runs else None

    def run() -> None:
        for step in runs:
            step()
    return run


class _Conditioned:
    """A compiled node with its condition scripts; it stands in for the node everywhere. Its status is its
    own slot, a copy of the node's after every tick, halt and restart (a property would cost every parent's
    read); a parent only ever resets it to IDLE, which reaches the node when it is next ticked or halted."""

    __slots__ = ("inner", "node", "status", "pre", "loop", "after", "post", "on_halted")

    def __init__(self, inner, scripts: dict[str, Code]):
        self.inner, self.node, self.status = inner, inner.node, inner.status
        self.pre = tuple((scripts[k].truth, _TAKES.get(k)) for k in PRE if k in scripts)
        self.loop = scripts["_while"].truth if "_while" in scripts else None
        run = {k: code.run for k, code in scripts.items()}
        self.after = (None, None, run.get("_onSuccess"), run.get("_onFailure"))
        self.post, self.on_halted = run.get("_post"), run.get("_onHalted")

    def tick(self) -> int:
        inner = self.inner
        s, state = None, self.status
        if state == IDLE:
            inner.status = IDLE
            for holds, takes in self.pre:
                if holds():
                    if takes is not None:
                        s = takes
                        break
                elif takes is None:  # _while is false
                    s = SKIPPED
                    break
        elif state == RUNNING and self.loop is not None and not self.loop():
            self.halt()
            s = SKIPPED
        if s is None:
            s = inner.tick()
        if s == SUCCESS or s == FAILURE:
            after = self.after[s]
            if after is not None:
                after()
            if self.post is not None:
                self.post()
        if s != SKIPPED:
            inner.status = s
        self.status = inner.status
        return s

    def halt(self) -> None:
        inner = self.inner
        if self.status == IDLE:
            inner.status = IDLE
        inner.halt()
        self.status = inner.status
        if self.on_halted is not None:
            self.on_halted()

    def restart(self) -> None:
        inner = self.inner
        if self.status == IDLE:
            inner.status = IDLE
        inner.restart()
        self.status = inner.status


class _Guarded(_Conditioned):
    """One of ``_failureIf``, ``_successIf`` and ``_skipIf``: the general tick without ``_while`` or
    after-scripts."""

    __slots__ = ("holds", "takes")

    def __init__(self, inner, scripts: dict[str, Code]):
        super().__init__(inner, scripts)
        (self.holds, self.takes), = self.pre

    def tick(self) -> int:
        inner = self.inner
        if self.status == IDLE:
            inner.status = IDLE
            if self.holds():
                takes = self.takes
                if takes != SKIPPED:
                    self.status = inner.status = takes
                return takes
        s = inner.tick()
        if s != SKIPPED:
            inner.status = s
        self.status = inner.status
        return s


class _Posted(_Conditioned):
    """Only ``_onSuccess``, ``_onFailure`` and ``_post``: the general tick without preconditions."""

    __slots__ = ()

    def tick(self) -> int:
        inner = self.inner
        if self.status == IDLE:
            inner.status = IDLE
        s = inner.tick()
        if s == SUCCESS or s == FAILURE:
            after = self.after[s]
            if after is not None:
                after()
            if self.post is not None:
                self.post()
        if s != SKIPPED:
            inner.status = s
        self.status = inner.status
        return s


# ------------------------------------------------------------------------------------------ guarded leaves

class _GuardedStateful(_StatefulLeaf):
    """A StatefulLeaf with one of ``_failureIf``, ``_successIf``, ``_skipIf``, as one node: its ``tick`` is
    written at load with the condition inline (:func:`_guarded_leaf`); halts are the leaf's own."""

    __slots__ = ("tick",)


class _GuardedSync(_SyncLeaf):
    """A plain callable leaf with one precondition, as one node (see :class:`_GuardedStateful`)."""

    __slots__ = ("tick",)


def _guarded_leaf(built, code: Code, takes: int):
    """``built``, a leaf bound to Python, with its precondition as one node whose tick tests the condition
    on :mod:`.numeric`'s fast path inline, then runs the leaf as its class does; None for any other node or
    a condition without a fast path. The tick is :class:`_Guarded`'s around the leaf's, nothing more."""
    if code.fast is None or type(built) not in (_StatefulLeaf, _SyncLeaf):
        return None
    taken = ["return 4"] if takes == SKIPPED else [f"leaf.status = {takes}", f"return {takes}"]
    guard = "".join(f"            {line}\n" for line in _guard(code.fast, taken))
    if type(built) is _StatefulLeaf:
        leaf = _GuardedStateful(built.node, StatefulLeaf(built.on_start, built.on_running, built.on_halted))
        calls = (leaf.on_start, leaf.on_running)
        source = _STATEFUL_TICK.format(guard=guard, **_STATUSES)
    else:
        leaf = _GuardedSync(built.node, built.fn)
        calls = (leaf.fn, leaf.fn)
        source = _SYNC_TICK.format(guard=guard, **_STATUSES)
    bind = numeric.define(source)
    leaf.tick = bind(leaf, code.board._data, code.truth, *calls, _LEAF_RESULT, _bad_result)
    return leaf


def _guard(fast: numeric.Condition, taken: list[str]) -> list[str]:
    """The lines that run ``taken`` when the condition holds (``holds()``: its general test). An int entry
    against an int literal is compared at once; any other value of the entry (a double, a string, none)
    takes the general test, which gives the same answer or BT.CPP's error."""
    inner = [f"    {line}" for line in taken]
    if fast.exact is None:
        return [*fast.held("").splitlines(), "if held is None:", "    held = holds()", "if held:", *inner]
    (key, v), = fast.reads
    return ["try:", f"    {v} = data[{key!r}]", "except KeyError:", f"    {v} = None",
            f"if type({v}) is int:", f"    if {fast.exact}:", *(f"    {line}" for line in inner),
            "elif holds():", *inner]


# _StatefulLeaf.tick and _SyncLeaf.tick, with the precondition tested from IDLE (holds: the general test);
# the statuses are written in as numbers, as the ticks' globals are numeric's
_STATEFUL_TICK = """\
def bind(leaf, data, holds, start, running, results, bad):
    def tick():
        prev = leaf.status
        if prev == {IDLE}:
{guard}\
            r = start()
        elif prev == {RUNNING}:
            r = running()
        else:
            return prev
        try:
            s = results[r]
        except (KeyError, TypeError):
            raise bad(leaf.node, "on_start" if prev == {IDLE} else "on_running", r) from None
        if s != {SKIPPED}:
            leaf.status = s
        return s
    return tick
"""

_SYNC_TICK = """\
def bind(leaf, data, holds, fn, _fn, results, bad):
    def tick():
        if leaf.status == {IDLE}:
{guard}\
        r = fn()
        try:
            s = results[r]
        except (KeyError, TypeError):
            raise bad(leaf.node, "returned", r) from None
        if s != {SKIPPED}:
            leaf.status = s
        return s
    return tick
"""
