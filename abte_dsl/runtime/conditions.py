"""Pre- and post-condition attributes (``_failureIf``, ``_successIf``, ``_skipIf``, ``_while``;
``_onSuccess``, ``_onFailure``, ``_post``, ``_onHalted``) as BT.CPP's ``TreeNode::executeTick`` and
``haltNode`` run them.

Only a node that carries one is wrapped, so a tree without them ticks exactly as before. The order is
BT.CPP's: from IDLE the preconditions are tried as listed above and the first that holds (``_while``: that
fails) gives the status without ticking the node; while RUNNING only ``_while`` is tried, and a false one
halts the node and skips it. After a SUCCESS or FAILURE, ``_onSuccess`` or ``_onFailure`` runs, then
``_post``. A halt runs ``_onHalted`` after the node's own halt; ``Tree.halt`` halts every node, so every
``_onHalted`` runs then, as in ``Tree::haltTree``.
"""

from __future__ import annotations

from ..bt.xml import CONDITIONS
from .actions import Code
from .status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS, _Wrapper

PRE, POST = CONDITIONS[:4], CONDITIONS[4:]
_TAKES = {"_failureIf": FAILURE, "_successIf": SUCCESS, "_skipIf": SKIPPED}


class _Conditioned(_Wrapper):
    """A compiled node with its condition scripts; it stands in for the node everywhere (status included)."""

    __slots__ = ("node", "pre", "loop", "on_success", "on_failure", "post", "on_halted")

    def __init__(self, inner, scripts: dict[str, Code]):
        self.inner, self.node = inner, inner.node
        self.pre = tuple((scripts[k], _TAKES.get(k)) for k in PRE if k in scripts)
        self.loop = scripts.get("_while")
        self.on_success, self.on_failure = scripts.get("_onSuccess"), scripts.get("_onFailure")
        self.post, self.on_halted = scripts.get("_post"), scripts.get("_onHalted")

    def tick(self) -> int:
        s = self._precondition()
        if s is None:
            s = self.inner.tick()
        if s == SUCCESS or s == FAILURE:
            after = self.on_success if s == SUCCESS else self.on_failure
            if after is not None:
                after()
            if self.post is not None:
                self.post()
        if s != SKIPPED:
            self.inner.status = s
        return s

    def _precondition(self) -> int | None:
        state = self.inner.status
        if state == IDLE:
            for code, takes in self.pre:
                holds = code.truth()
                if takes is None:
                    if not holds:
                        return SKIPPED
                elif holds:
                    return takes
        elif state == RUNNING and self.loop is not None and not self.loop.truth():
            self.halt()
            return SKIPPED
        return None

    def halt(self) -> None:
        self.inner.halt()
        if self.on_halted is not None:
            self.on_halted()

    def restart(self) -> None:
        self.inner.restart()
