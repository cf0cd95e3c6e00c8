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
from .actions import Code
from .status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, _Wrapper

PRE, POST = CONDITIONS[:4], CONDITIONS[4:]
_TAKES = {"_failureIf": FAILURE, "_successIf": SUCCESS, "_skipIf": SKIPPED}


def condition(built, scripts: dict[str, Code]):
    """``built`` (a compiled node) wrapped to run ``scripts`` around its tick and halt."""
    return _Conditioned(built, scripts)


class _Conditioned(_Wrapper):
    """A compiled node with its condition scripts; it stands in for the node everywhere (status included)."""

    __slots__ = ("node", "pre", "loop", "after", "post", "on_halted")

    def __init__(self, inner, scripts: dict[str, Code]):
        self.inner, self.node = inner, inner.node
        self.pre = tuple((scripts[k].truth, _TAKES.get(k)) for k in PRE if k in scripts)
        self.loop = scripts["_while"].truth if "_while" in scripts else None
        self.after = (None, None, scripts.get("_onSuccess"), scripts.get("_onFailure"))
        self.post, self.on_halted = scripts.get("_post"), scripts.get("_onHalted")

    def tick(self) -> int:
        inner = self.inner
        s, state = None, inner.status
        if state == IDLE:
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
        return s

    def halt(self) -> None:
        self.inner.halt()
        if self.on_halted is not None:
            self.on_halted()

    def restart(self) -> None:
        self.inner.restart()
