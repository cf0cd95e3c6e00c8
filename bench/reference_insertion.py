"""The insertion auction as first written: the reference that the fast one must equal, allocation for allocation.

``bench/auction.py`` times ``abte_dsl.command.auction``'s ``insertion`` order against it and checks that both
give the same winners, in the same order, at the same prices; ``tests/test_insertion.py`` checks the same on
random teams. It re-offers a stale offer by replaying the whole route position by position, and recomputes
every robot's best offer and bid each round.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence

from abte_dsl.command import cost
from abte_dsl.command.allocation import summarise
from abte_dsl.command.auction import Allocation, Assignment, Bid, Round
from abte_dsl.command.protocol import RobotState, TaskSpec


def insertion_auction(states: Sequence[RobotState], tasks: Sequence[TaskSpec]) -> Allocation:
    """``auction(states, tasks, "insertion")`` as first written."""
    team = [_Route(s) for s in states]
    rounds = _sell_by_insertion(team, list(tasks))
    sold = {t.id for r in team for t in r.won}
    return Allocation("insertion", tuple(Assignment(r.state.id, r.state.type, tuple(r.won)) for r in team),
                      tuple(t for t in tasks if t.id not in sold), tuple(rounds))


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
        rounds.append(summarise(tasks[index], team[best].state.id, bids, keep=True))
