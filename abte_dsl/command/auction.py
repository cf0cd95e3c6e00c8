"""The sequential single-item (SSI) auction of Algorithm 1, over the states the bidders reported.

Each robot bids from its *virtual* state: where it would stand and how much energy it would have left after
the tasks it has already won, so a robot that wins a far or costly task bids less on the next one. The bid
and the 5 % reserve rule are :mod:`abte_dsl.command.cost`'s (Eq. 1-4). The highest bid wins; a tie goes to the robot
first in the team, so ``states`` must come in team order (explicit robots in file order, generated teams
group by group). Four orders decide which task is sold next:

- ``priority`` (default): priority descending, then as listed;
- ``listed``: as listed, which is what the authors' code did;
- ``global``: classic SSI -- each round sells the best (robot, task) pair over all unassigned tasks
  (ties: robot first in the team, then task first as listed);
- ``insertion``: an auction that knows the time windows -- each round sells the best (robot, task,
  position) over all unassigned tasks, a robot bidding on inserting the task into its route where that
  keeps the task and every timed task already on the route in time (:mod:`abte_dsl.command.insertion`).

A task nobody can afford stays unallocated and is reported. Each robot executes its tasks in the order it
won them (the insertion order: in route order). The :class:`~abte_dsl.command.allocation.Allocation` keeps
a summary of every round (winner, price, runner-up, how many bid) so a table can show who won what and by
how much; every bid only when asked (``bids=True``, ``--bids``), since they are robots x tasks.

Cost: ``priority``/``listed`` make one bid per able robot per task; ``global`` keeps each robot's best
offer between rounds and makes offers again only for the winner and for the robots whose best offer was
the task just sold. A small auction (robots x tasks below :data:`ARRAYS_FROM`) does so robot by robot
below, ``global`` with a heap of each robot's offers; a large one as array passes over the robots that can
still afford something (:mod:`abte_dsl.command.virtual`), in O(robots + tasks) memory. Both give the same
bids, bit for bit, and so the same allocations (``tests/test_auction.py`` runs both on the same inputs).
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Mapping, Sequence
from enum import StrEnum

from ..errors import AbteError, check_choice
from . import cost
from .allocation import Allocation, Assignment, Bid, Round, summarise
from .insertion import sell_by_insertion
from .protocol import RobotState, TaskSpec

__all__ = ["Allocation", "Assignment", "Bid", "Order", "Round", "advance", "auction", "auction_sequence", "offer",
           "reauction"]


ARRAYS_FROM = 50_000  # robots x tasks from which the offers are made as arrays (numpy's import costs ~0.1 s)


class Order(StrEnum):
    """The order in which the auction offers tasks (see above)."""

    PRIORITY = "priority"
    LISTED = "listed"
    GLOBAL = "global"
    INSERTION = "insertion"


# ------------------------------------------------------------------------------------------- bidding

class _Virtual:
    """A robot's virtual state during one auction: mutable, private to the loop that owns it."""

    __slots__ = ("state", "caps", "x", "y", "energy", "won")

    def __init__(self, state: RobotState):
        self.state = state
        self.caps = dict(state.capabilities)
        self.x, self.y, self.energy = state.x, state.y, state.energy
        self.won: list[TaskSpec] = []

    def offer(self, task: TaskSpec) -> tuple[float, float] | None:
        """(bid, energy cost) for ``task`` from here, or None if it cannot do it within the reserve."""
        capability = self.caps.get(task.type, 0.0)
        if capability <= 0:
            return None
        s = self.state
        distance = cost.path_cost(self.x, self.y, task.x, task.y)
        energy = cost.task_energy(distance, s.energy_factor, task.energy_rate, task.workload, capability)
        if not cost.affordable(self.energy, energy, s.initial_energy):
            return None
        time = cost.task_time(distance, s.speed, task.workload, capability)
        return cost.bid(self.energy, energy, s.initial_energy, time), energy

    def win(self, task: TaskSpec, energy: float) -> None:
        """Advance to the state after ``task``: at its location, ``energy`` poorer."""
        self.x, self.y, self.energy = task.x, task.y, self.energy - energy
        self.won.append(task)


def offer(state: RobotState, task: TaskSpec) -> float | None:
    """The bid of a robot in ``state`` for ``task`` (None: cannot do it, or it would break the reserve)."""
    made = _Virtual(state).offer(task)
    return None if made is None else made[0]


def advance(state: RobotState, tasks: Iterable[TaskSpec]) -> RobotState:
    """The state after executing ``tasks`` in order: what a busy robot reports when bidding in a re-auction."""
    virtual = _Virtual(state)
    for task in tasks:
        capability = virtual.caps.get(task.type, 0.0)
        if capability <= 0:
            raise AbteError(f"robot {state.id} cannot execute {task.type} task {task.id}")
        distance = cost.path_cost(virtual.x, virtual.y, task.x, task.y)
        virtual.win(task, cost.task_energy(distance, state.energy_factor, task.energy_rate, task.workload,
                                           capability))
    return RobotState(state.id, state.type, state.speed, state.capabilities, virtual.x, virtual.y,
                      max(0.0, virtual.energy), state.initial_energy, state.energy_factor)


# ------------------------------------------------------------------------------------------- auction

def auction(states: Sequence[RobotState], tasks: Sequence[TaskSpec], order: str = Order.PRIORITY,
            bids: bool = False) -> Allocation:
    """Sell ``tasks`` to the robots in ``states`` (team order) by SSI in the given order; each round keeps
    its summary, and every bid only with ``bids``."""
    check_choice(order, Order, "auction order", str)
    _check_unique("robot", (s.id for s in states))
    _check_unique("task", (t.id for t in tasks))
    if order == Order.INSERTION:
        routes, rounds = sell_by_insertion(states, tasks, bids)
    elif len(states) * len(tasks) < ARRAYS_FROM:
        team = [_Virtual(s) for s in states]
        rounds = (_sell_globally(team, list(tasks), bids) if order == Order.GLOBAL
                  else _sell_in_sequence(team, auction_sequence(tasks, order), bids))
        routes = [v.won for v in team]
    else:
        from .virtual import VirtualTeam, sell_globally, sell_in_sequence  # numpy: only for a large auction

        team = VirtualTeam(states, tasks)
        rounds = (sell_globally(team, tasks, bids) if order == Order.GLOBAL
                  else sell_in_sequence(team, auction_sequence(tasks, order), bids))
        routes = team.won
    sold = {t.id for route in routes for t in route}
    return Allocation(order, tuple(Assignment(s.id, s.type, tuple(r)) for s, r in zip(states, routes)),
                      tuple(t for t in tasks if t.id not in sold), tuple(rounds))


def auction_sequence(tasks: Sequence[TaskSpec], order: str) -> list[TaskSpec]:
    """The order in which ``priority``/``listed`` offer tasks (``sorted`` is stable: ties stay as listed)."""
    return sorted(tasks, key=lambda t: -t.priority) if order == Order.PRIORITY else list(tasks)


def reauction(tasks: Sequence[TaskSpec], states: Sequence[RobotState],
              pending: Mapping[str, Sequence[TaskSpec]] | None = None, order: str = Order.PRIORITY,
              bids: bool = False) -> Allocation:
    """Re-auction a dead robot's unfinished ``tasks`` among the live robots in ``states``.

    A live robot bids from where it will be once its own ``pending`` tasks are done, so the new tasks go
    after them; ``Allocation.extended`` appends the result to the first allocation.
    """
    pending = pending or {}
    return auction([advance(s, pending.get(s.id, ())) for s in states], tasks, order, bids)


def _check_unique(what: str, ids: Iterable[str]) -> None:
    seen: set[str] = set()
    for one in ids:
        if one in seen:
            raise AbteError(f"{what} {one} appears twice in the auction")
        seen.add(one)


def _sell_in_sequence(team: list[_Virtual], sequence: Iterable[TaskSpec], keep: bool) -> list[Round]:
    """Algorithm 1's loop, one task at a time.

    for Tk_j in sequence:
        for R_i in team (in team order):  B_ij = CalculateBid(virtual R_i, Tk_j), if affordable
        winner = first R_i with the highest B_ij   (none: Tk_j stays unallocated)
        Tk_{winner} += Tk_j;  virtual winner moves to Tk_j, pays its energy
    """
    rounds = []
    for task in sequence:
        bids, best, best_energy, best_value = [], None, 0.0, 0.0
        for virtual in team:
            made = virtual.offer(task)
            if made is None:
                continue
            bids.append(Bid(virtual.state.id, task.id, made[0]))
            if best is None or made[0] > best_value:
                best, best_value, best_energy = virtual, made[0], made[1]
        if best is not None:
            best.win(task, best_energy)
        rounds.append(summarise(task, None if best is None else best.state.id, bids, keep))
    return rounds


def _heap_of(virtual: _Virtual, tasks: list[TaskSpec], open_: list[bool]) -> list[tuple[float, int, float]]:
    """The robot's offers on every open task as a heap keyed (-bid, listed index): best first, ties as listed."""
    heap = []
    for index, task in enumerate(tasks):
        if open_[index] and (made := virtual.offer(task)) is not None:
            heap.append((-made[0], index, made[1]))
    heapq.heapify(heap)
    return heap


def _top(heap: list, open_: list[bool]) -> tuple[float, int, float] | None:
    """The heap's best offer on a still open task, discarding offers on tasks sold meanwhile."""
    while heap and not open_[heap[0][1]]:
        heapq.heappop(heap)
    return heap[0] if heap else None


def _sell_globally(team: list[_Virtual], tasks: list[TaskSpec], keep: bool) -> list[Round]:
    """Classic SSI: each round sells the single best (robot, task) pair.

    heaps[i] = R_i's offers on the open tasks
    while some robot can afford an open task:
        offers = each R_i's best open offer (top of heaps[i])
        (R_w, Tk_j) = the highest offer; ties: R_w first in team, then Tk_j first as listed
        Tk_{R_w} += Tk_j;  close Tk_j;  virtual R_w advances;  heaps[w] = rebuilt from R_w's new state
        (the other robots did not move, so their offers still stand)
    """
    open_ = [True] * len(tasks)
    heaps = [_heap_of(v, tasks, open_) for v in team]
    rounds = []
    while True:
        tops = [_top(h, open_) for h in heaps]
        bids = tuple(Bid(v.state.id, tasks[t[1]].id, -t[0]) for v, t in zip(team, tops) if t is not None)
        best = max((i for i, t in enumerate(tops) if t is not None), key=lambda i: -tops[i][0], default=None)
        if best is None:
            return rounds
        _, index, energy = tops[best]
        open_[index] = False
        team[best].win(tasks[index], energy)
        heaps[best] = _heap_of(team[best], tasks, open_)
        rounds.append(summarise(tasks[index], team[best].state.id, bids, keep))
