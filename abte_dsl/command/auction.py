"""The sequential single-item (SSI) auction of Algorithm 1, over the states the bidders reported.

Each robot bids from its *virtual* state: where it would stand and how much energy it would have left after
the tasks it has already won, so a robot that wins a far or costly task bids less on the next one. The bid
and the 5 % reserve rule are :mod:`abte_dsl.command.cost`'s (Eq. 1-4). The highest bid wins; a tie goes to the robot
first in the team, so ``states`` must come in team order (explicit robots in file order, generated teams
group by group). Three orders decide which task is sold next:

- ``priority`` (default): priority descending, then as listed;
- ``listed``: as listed, which is what the authors' code did;
- ``global``: classic SSI -- each round sells the best (robot, task) pair over all unassigned tasks
  (ties: robot first in the team, then task first as listed);
- ``insertion``: an auction that knows the time windows -- each round sells the best (robot, task,
  position) over all unassigned tasks, a robot bidding on inserting the task into its route where that
  keeps the task and every timed task already on the route in time (see :func:`_sell_by_insertion`).

A task nobody can afford stays unallocated and is reported. Each robot executes its tasks in the order it
won them. The :class:`Allocation` keeps every round's bids so a table can show who won what and by how much.

Cost: ``priority``/``listed`` make one bid per robot per task, O(tasks x robots). ``global`` keeps, per robot,
a heap of its bids on the unassigned tasks; only the winner's bids change in a round (the others' states did
not move), so a round costs one heap rebuild for the winner plus a look at every robot's best offer:
O(tasks x (tasks + robots) log tasks) in all, instead of the naive O(tasks^2 x robots).

Size: over 400 lines, because the three SSI orders and the insertion order share the virtual robot
states and the bid records; an allocator of another family belongs in a module of its own.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import NamedTuple

from ..errors import AbteError, check_choice
from . import cost
from .protocol import RobotState, TaskSpec


class Order(StrEnum):
    """The order in which the auction offers tasks (see above)."""

    PRIORITY = "priority"
    LISTED = "listed"
    GLOBAL = "global"
    INSERTION = "insertion"


class Bid(NamedTuple):
    """One robot's offer for one task (a tuple, not a dataclass: a large auction records ~10^5 of them)."""

    robot: str
    task: str
    value: float


@dataclass(frozen=True)
class Round:
    """One sale: the task sold (or offered and unsold), its winner, and the bids made.

    For ``priority``/``listed`` the bids are every robot's affordable bid on ``task``; for ``global`` they are
    each robot's best offer of the round, on whichever task that was.
    """

    task: TaskSpec
    winner: str | None
    bids: tuple[Bid, ...]

    @property
    def price(self) -> float | None:
        """The winning bid."""
        return next((b.value for b in self.bids if b.robot == self.winner and b.task == self.task.id), None)

    @property
    def margin(self) -> float | None:
        """How much the winner outbid the next best robot (None when nobody else bid)."""
        others = [b.value for b in self.bids if b.robot != self.winner]
        return None if self.price is None or not others else self.price - max(others)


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

    def to_json(self, bids: bool = True) -> dict:
        """SPEC's ``abte auction --json`` form, plus the unallocated tasks and (optionally) every round."""
        out = {"order": self.order,
               "allocation": [{"robot": {"id": a.robot, "type": a.type}, "tasks": [_task_json(t) for t in a.tasks]}
                              for a in self.assignments],
               "unallocated": [_task_json(t) for t in self.unallocated]}
        if bids:
            out["rounds"] = [_round_json(r) for r in self.rounds]
        return out


def _number_json(v: float) -> float | int:
    return int(v) if float(v).is_integer() else v


def _task_json(t: TaskSpec) -> dict:
    return {"id": t.id, "type": t.type, "x": _number_json(t.x), "y": _number_json(t.y)}


def _round_json(r: Round) -> dict:
    return {"task": r.task.id, "winner": r.winner, "price": r.price, "margin": r.margin,
            "bids": [{"robot": b.robot, "task": b.task, "value": b.value} for b in r.bids]}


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

def auction(states: Sequence[RobotState], tasks: Sequence[TaskSpec], order: str = Order.PRIORITY) -> Allocation:
    """Sell ``tasks`` to the robots in ``states`` (team order) by SSI in the given order."""
    check_choice(order, Order, "auction order", str)
    _check_unique("robot", (s.id for s in states))
    _check_unique("task", (t.id for t in tasks))
    team = [(_Route if order == Order.INSERTION else _Virtual)(s) for s in states]
    if order == Order.INSERTION:
        rounds = _sell_by_insertion(team, list(tasks))
    elif order == Order.GLOBAL:
        rounds = _sell_globally(team, list(tasks))
    else:
        rounds = _sell_in_sequence(team, auction_sequence(tasks, order))
    sold = {t.id for v in team for t in v.won}
    return Allocation(order, tuple(Assignment(v.state.id, v.state.type, tuple(v.won)) for v in team),
                      tuple(t for t in tasks if t.id not in sold), tuple(rounds))


def auction_sequence(tasks: Sequence[TaskSpec], order: str) -> list[TaskSpec]:
    """The order in which ``priority``/``listed`` offer tasks (``sorted`` is stable: ties stay as listed)."""
    return sorted(tasks, key=lambda t: -t.priority) if order == Order.PRIORITY else list(tasks)


def reauction(tasks: Sequence[TaskSpec], states: Sequence[RobotState],
              pending: Mapping[str, Sequence[TaskSpec]] | None = None, order: str = Order.PRIORITY) -> Allocation:
    """Re-auction a dead robot's unfinished ``tasks`` among the live robots in ``states``.

    A live robot bids from where it will be once its own ``pending`` tasks are done, so the new tasks go
    after them; ``Allocation.extended`` appends the result to the first allocation.
    """
    pending = pending or {}
    return auction([advance(s, pending.get(s.id, ())) for s in states], tasks, order)


def _check_unique(what: str, ids: Iterable[str]) -> None:
    seen: set[str] = set()
    for one in ids:
        if one in seen:
            raise AbteError(f"{what} {one} appears twice in the auction")
        seen.add(one)


def _sell_in_sequence(team: list[_Virtual], sequence: Iterable[TaskSpec]) -> list[Round]:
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
        rounds.append(Round(task, None if best is None else best.state.id, tuple(bids)))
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


def _sell_globally(team: list[_Virtual], tasks: list[TaskSpec]) -> list[Round]:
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
        rounds.append(Round(tasks[index], team[best].state.id, bids))


# ------------------------------------------------------------------------------------ insertion auction

IN_TIME, UNTIMED, LATE = 0, 1, 2  # an insertion offer's class: better classes win whatever the bid


class _Route:
    """A robot's route during an insertion auction: its tasks in execution order, the points it stands
    at (its start, then each task), when each task starts (``starts[p]``: the finish of the one before),
    the energy left at the end, and each suffix's slack (how much later it may start and keep its timed
    tasks in time; a task already late sets no slack)."""

    __slots__ = ("state", "caps", "floor", "won", "points", "starts", "energy", "slack")

    def __init__(self, state: RobotState):
        self.state, self.caps, self.won = state, dict(state.capabilities), []
        self.floor = cost.RESERVE * state.initial_energy
        self._schedule()

    def _schedule(self) -> None:
        s = self.state
        x, y, clock, energy = s.x, s.y, 0.0, s.energy
        points, starts = [(x, y)], [0.0]
        for t in self.won:
            c, d = self.caps[t.type], cost.path_cost(x, y, t.x, t.y)
            clock += cost.task_time(d, s.speed, t.workload, c)
            energy -= cost.task_energy(d, s.energy_factor, t.energy_rate, t.workload, c)
            x, y = t.x, t.y
            points.append((x, y))
            starts.append(clock)
        slack = [math.inf] * len(points)
        for k in range(len(self.won) - 1, -1, -1):
            limit, finish = self.won[k].time_limit, starts[k + 1]
            slack[k] = min(slack[k + 1], limit - finish if limit is not None and finish <= limit else math.inf)
        self.points, self.starts, self.energy, self.slack = points, starts, energy, slack

    def offer(self, task: TaskSpec) -> tuple[int, float, float, int] | None:
        """(class, added time, added energy, position) of the best insertion of ``task``, or None if the
        robot cannot do it within the reserve; lower (class, added time) is better. A timed task goes
        where it and the route stay in time, at the position that adds the least time; failing that, and
        for an untimed task, at the end."""
        c = self.caps.get(task.type, 0.0)
        if c <= 0:
            return None
        speed, factor = self.state.speed, self.state.energy_factor
        work_t, work_e = task.workload / c, task.energy_rate * task.workload / c
        tx, ty, limit, points = task.x, task.y, task.time_limit, self.points
        last = len(points) - 1
        if limit is not None:
            best, best_dt, best_de, starts, slack = -1, 0.0, 0.0, self.starts, self.slack
            for p in range(last + 1):
                if starts[p] + work_t > limit:
                    break  # every later position starts later still
                px, py = points[p]
                d_in = abs(tx - px) + abs(ty - py)
                if starts[p] + d_in / speed + work_t > limit:
                    continue
                detour = d_in
                if p < last:
                    nx, ny = points[p + 1]
                    detour += abs(nx - tx) + abs(ny - ty) - abs(nx - px) - abs(ny - py)
                dt = detour / speed + work_t
                if dt <= slack[p] and (best < 0 or dt < best_dt) and self.energy - (factor * detour + work_e) >= self.floor:
                    best, best_dt, best_de = p, dt, factor * detour + work_e
            if best >= 0:
                return IN_TIME, best_dt, best_de, best
        x, y = points[last]
        d = abs(tx - x) + abs(ty - y)
        de = factor * d + work_e
        if self.energy - de < self.floor:
            return None
        return UNTIMED if limit is None else LATE, d / speed + work_t, de, last

    def bid(self, added_time: float, added_energy: float) -> float:
        """Eq. 4 on an insertion: the energy share left after it per unit of the time it adds."""
        return cost.bid(self.energy, added_energy, self.state.initial_energy, added_time)

    def win(self, task: TaskSpec, position: int) -> None:
        self.won.insert(position, task)
        self._schedule()


def _insertion_heap(route: _Route, tasks: list[TaskSpec], open_: list[bool]) -> list[tuple]:
    """The robot's offers on every open task, best first: ((class, added time), listed index, position,
    version, added energy); the version is the route's length when the offer was made."""
    heap = [entry for index, task in enumerate(tasks) if open_[index] and (entry := _entry(route, task, index))]
    heapq.heapify(heap)
    return heap


def _entry(route: _Route, task: TaskSpec, index: int) -> tuple | None:
    made = route.offer(task)
    return None if made is None else ((made[0], made[1]), index, made[3], len(route.won), made[2])


def _fresh_top(heap: list, route: _Route, tasks: list[TaskSpec], open_: list[bool]) -> tuple | None:
    """The heap's best offer made on the robot's current route: offers on sold tasks are dropped, offers
    made on an older route are made again and pushed back, until the best one is current."""
    while heap:
        top = heap[0]
        if not open_[top[1]]:
            heapq.heappop(heap)
        elif top[3] != len(route.won):
            again = _entry(route, tasks[top[1]], top[1])
            if again is None:
                heapq.heappop(heap)
            else:
                heapq.heapreplace(heap, again)
        else:
            return top
    return None


def _sell_by_insertion(team: list[_Route], tasks: list[TaskSpec]) -> list[Round]:
    """Each round sells the single best insertion over all robots and open tasks.

    heaps[i] = R_i's best insertion of every open task, keyed (class, -bid, listed index)
    while some robot can take an open task:
        tops = each R_i's best offer on its current route (lazily: a stale top is re-offered and pushed
               back until the top is current)
        (R_w, Tk_j, p) = the best of tops: in time (least added time first) before untimed before
                         late (highest bid first); ties: R_w first in the team
        insert Tk_j at p in R_w's route;  close Tk_j
        (the other routes did not change, so their offers still stand)

    Selling the cheapest in-time insertion first lets every robot fill its time window with the work it
    does fastest before anyone spends it on slower work; a timed task nobody can fit in time is sold
    last, to the end of a route, as SSI would. The lazy re-offer (a robot's offers go stale only when it
    wins, and mostly only get worse) keeps a round near O(robots log tasks) instead of re-offering every
    open task to the winner; an offer that improved below the top is taken when it surfaces.
    """
    open_ = [True] * len(tasks)
    heaps = [_insertion_heap(r, tasks, open_) for r in team]
    rounds = []
    while True:
        tops = [_fresh_top(h, r, tasks, open_) for h, r in zip(heaps, team)]
        best = min((i for i, t in enumerate(tops) if t is not None), key=lambda i: tops[i][0], default=None)
        if best is None:
            return rounds
        bids = tuple(Bid(r.state.id, tasks[t[1]].id, r.bid(t[0][1], t[4])) for r, t in zip(team, tops) if t is not None)
        _, index, position, _, _ = tops[best]
        open_[index] = False
        team[best].win(tasks[index], position)
        rounds.append(Round(tasks[index], team[best].state.id, bids))
