"""What an auction produces: the rounds (a summary per sale, every bid on request), and the allocation of
tasks to robots in execution order.

Every order of :mod:`abte_dsl.command.auction` (the SSI orders and the insertion auction) returns an
:class:`Allocation`, which the appointment carries as task ids per robot (:meth:`Allocation.plan`) and
``abte auction --json`` prints (:meth:`Allocation.to_json`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

from .protocol import TaskSpec


class Bid(NamedTuple):
    """One robot's offer for one task (a tuple, not a dataclass: a large auction records ~10^5 of them)."""

    robot: str
    task: str
    value: float


@dataclass(frozen=True, slots=True)
class Round:
    """One sale, summarised: the task sold (or offered and unsold), its winner and the winning bid, the
    runner-up (the best bid of any other robot) and its bid, and how many robots bid; ``bids`` holds every
    bid only when the auction was asked to keep them (``--bids``): a large auction makes ~10^7.

    For ``priority``/``listed`` the bids are every robot's affordable bid on ``task``; for ``global`` and
    ``insertion`` they are each robot's best offer of the round, on whichever task that was.
    """

    task: TaskSpec
    winner: str | None
    price: float | None = None
    runner_up: str | None = None
    runner_up_bid: float | None = None
    bidders: int = 0
    bids: tuple[Bid, ...] = ()

    @property
    def margin(self) -> float | None:
        """How much the winner outbid the runner-up (None when nobody else bid)."""
        return None if self.price is None or self.runner_up_bid is None else self.price - self.runner_up_bid


def summarise(task: TaskSpec, winner: str | None, bids: Sequence[Bid], keep: bool = False) -> Round:
    """The :class:`Round` of a sale from its bids in team order (the runner-up: the first best of the others)."""
    price = next((b.value for b in bids if b.robot == winner and b.task == task.id), None)
    runner = None
    for b in bids:
        if b.robot != winner and (runner is None or b.value > runner.value):
            runner = b
    return Round(task, winner, price, runner and runner.robot, runner and runner.value, len(bids),
                 tuple(bids) if keep else ())


@dataclass(frozen=True)
class Assignment:
    robot: str
    type: str
    tasks: tuple[TaskSpec, ...]


@dataclass(frozen=True)
class Allocation:
    """The result: per robot (team order) its tasks in execution order, the unaffordable tasks, the rounds."""

    order: str
    assignments: tuple[Assignment, ...]
    unallocated: tuple[TaskSpec, ...] = ()
    rounds: tuple[Round, ...] = ()

    def tasks_of(self, robot: str) -> tuple[TaskSpec, ...]:
        return next((a.tasks for a in self.assignments if a.robot == robot), ())

    def plan(self) -> dict[str, tuple[str, ...]]:
        """Task ids per robot, the form the appointment carries."""
        return {a.robot: tuple(t.id for t in a.tasks) for a in self.assignments}

    def extended(self, more: Allocation) -> Allocation:
        """This allocation with ``more``'s tasks appended (a re-auction's result), dropping what it reallocated."""
        moved = {t.id for a in more.assignments for t in a.tasks} | {t.id for t in more.unallocated}
        extra = {a.robot: a.tasks for a in more.assignments}
        keep = tuple(Assignment(a.robot, a.type,
                                tuple(t for t in a.tasks if t.id not in moved) + extra.get(a.robot, ()))
                     for a in self.assignments)
        unallocated = tuple(t for t in self.unallocated if t.id not in moved) + more.unallocated
        return Allocation(self.order, keep, unallocated, self.rounds + more.rounds)

    def to_json(self, rounds: bool = True) -> dict:
        """SPEC's ``abte auction --json`` form, plus the unallocated tasks and (optionally) every round's
        summary, with its bids when the auction kept them."""
        out = {"order": self.order,
               "allocation": [{"robot": {"id": a.robot, "type": a.type}, "tasks": [_task_json(t) for t in a.tasks]}
                              for a in self.assignments],
               "unallocated": [_task_json(t) for t in self.unallocated]}
        if rounds:
            out["rounds"] = [_round_json(r) for r in self.rounds]
        return out


def _number_json(v: float) -> float | int:
    return int(v) if float(v).is_integer() else v


def _task_json(t: TaskSpec) -> dict:
    return {"id": t.id, "type": t.type, "x": _number_json(t.x), "y": _number_json(t.y)}


def _round_json(r: Round) -> dict:
    out = {"task": r.task.id, "winner": r.winner, "price": r.price, "runner_up": r.runner_up,
           "runner_up_bid": r.runner_up_bid, "margin": r.margin, "bidders": r.bidders}
    if r.bids:
        out["bids"] = [{"robot": b.robot, "task": b.task, "value": b.value} for b in r.bids]
    return out


def round_from_json(obj: dict, task: TaskSpec) -> Round:
    """A round of :meth:`Allocation.to_json` read back (``task``: its spec, looked up by the caller)."""
    bids = tuple(Bid(b["robot"], b["task"], b["value"]) for b in obj.get("bids", ()))
    return Round(task, obj["winner"], obj.get("price"), obj.get("runner_up"), obj.get("runner_up_bid"),
                 obj.get("bidders", len(bids)), bids)
