"""Pre- and post-condition attributes (``_failureIf``, ``_successIf``, ``_skipIf``, ``_while``;
``_onSuccess``, ``_onFailure``, ``_post``, ``_onHalted``) as BT.CPP's ``TreeNode::executeTick`` and
``haltNode`` run them.

The order is BT.CPP's: from IDLE the preconditions are tried as listed above and the first that holds
(``_while``: that fails) gives the status without ticking the node; while RUNNING only ``_while`` is
tried, and a false one halts the node and skips it. After a SUCCESS or FAILURE, ``_onSuccess`` or
``_onFailure`` runs, then ``_post``. A halt runs ``_onHalted`` after the node's own halt; ``Tree.halt``
halts every node, so every ``_onHalted`` runs then, as in ``Tree::haltTree``.

Only a node that carries one of them changes, so a tree without them ticks exactly as before. That node
gets a class of its own, derived from its class, whose ``tick`` and ``halt`` run its scripts around the
inherited ones: its parent reads and resets its status as any other node's, with no wrapper between.
"""

from __future__ import annotations

from ..bt.xml import CONDITIONS
from .actions import Code
from .status import FAILURE, IDLE, RUNNING, SKIPPED, SUCCESS

PRE, POST = CONDITIONS[:4], CONDITIONS[4:]
_TAKES = {"_failureIf": FAILURE, "_successIf": SUCCESS, "_skipIf": SKIPPED}


def condition(built, scripts: dict[str, Code]):
    """``built`` (a compiled node) running ``scripts`` around its tick and halt."""
    base = type(built)
    base_tick, base_halt = base.tick, base.halt
    pre = tuple((scripts[k].truth, _TAKES.get(k)) for k in PRE if k in scripts)
    loop = scripts["_while"].truth if "_while" in scripts else None
    after = {SUCCESS: scripts.get("_onSuccess"), FAILURE: scripts.get("_onFailure")}
    post, on_halted = scripts.get("_post"), scripts.get("_onHalted")

    def halt(self) -> None:
        base_halt(self)
        if on_halted is not None:
            on_halted()

    def tick(self) -> int:
        s, state = None, self.status
        if state == IDLE:
            for holds, takes in pre:
                if holds():
                    if takes is not None:
                        s = takes
                        break
                elif takes is None:  # _while is false
                    s = SKIPPED
                    break
        elif state == RUNNING and loop is not None and not loop():
            halt(self)
            s = SKIPPED
        if s is None:
            s = base_tick(self)
        if s == SUCCESS or s == FAILURE:
            if after[s] is not None:
                after[s]()
            if post is not None:
                post()
        if s != SKIPPED:
            self.status = s
        return s

    built.__class__ = type(f"Conditioned{base.__name__.lstrip('_')}", (base,),
                           {"__slots__": (), "tick": tick, "halt": halt, "__doc__": base.__doc__})
    return built
