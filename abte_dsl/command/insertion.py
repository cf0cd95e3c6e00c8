"""The insertion auction: an order that knows the time windows (``--order insertion``).

Each round sells the single best offer over all robots and open tasks, where a robot offers to *insert*
the task into its route: a timed task goes at the position that adds the least time among those where it
and every timed task already on the route stay in time; failing that, and for an untimed task, at the
end. An offer's class ranks first (in time, then untimed, then late), then the time it adds; ties go to
the robot first in the team. The reserve rule holds for the whole route, and distances are Manhattan, as
the auctioneer knows no map (:mod:`abte_dsl.command.cost`).

Cost. Only the winner's route changes in a round, so only its offers go stale: each robot keeps heaps of
its offers, and a stale one is made again only when it reaches the top (lazily). Which offer a round sells
is the lazy heaps' -- an offer that improved below the top is taken when it surfaces -- and the speed-ups
below keep every sale, position and price as they are (``tests/test_insertion.py`` pins them against the
first implementation, kept in ``bench/reference_insertion.py``, which ``bench/auction.py`` times):

- each robot's top offer and its bid are kept between rounds and made again only for the winner and for
  the robots whose top was the task just sold, so a round reads O(robots) list entries, not O(robots)
  offers;
- a win updates the route from the inserted task on (the same sums as a replay of the whole route), and
  the route binds its points, legs, start times and each suffix's slack (how much later it may start and
  keep its timed tasks in time) into its ``offer`` once; an offer looks only at the positions whose slack
  can hold the task's work time (slack never decreases along the route: one bisection), up to the first
  that starts too late to finish in time;
- one heap per class, so heap entries compare by a float first;
- the work per task kind is computed once per set of capabilities, and the first heaps (on the empty
  route) once per starting state: robots of one type that start together make the same offers;
- a route whose window has closed (not even the quickest task fits anywhere by the latest limit) makes
  every timed offer at its end without scanning, and moves its in-time offers to the late heap at once;
  a robot too poor for even the cheapest task drops its heaps (all its offers would be None).
"""

from __future__ import annotations

import math
from bisect import bisect_left
from collections.abc import Callable, Sequence
from heapq import heapify, heappop, heappush, heapreplace
from itertools import accumulate

from . import cost
from .allocation import Bid, Round, summarise
from .protocol import RobotState, TaskSpec

IN_TIME, UNTIMED, LATE = 0, 1, 2  # an offer's class: better classes win whatever the added time
_NOBODY = (LATE + 1, math.inf)  # the key of a robot left without an offer: after every class
_ROUNDING = 1e-9  # relative: how far rounding may take an added time below the work time (a detour is >= 0)


def sell_by_insertion(states: Sequence[RobotState], tasks: Sequence[TaskSpec],
                      keep: bool = False) -> tuple[list[list[TaskSpec]], list[Round]]:
    """Each round sells the single best insertion over all robots and open tasks; returns each robot's
    route (team order) and the rounds (their bids only with ``keep``).

    heaps[i] = R_i's best insertion of every open task, keyed (class, added time, listed index): one heap
               per class, keyed (added time, listed index)
    tops[i]  = the top of heaps[i] made on R_i's current route (lazily: a stale top is made again and
               pushed back until the top is current), with its bid
    while some robot has an offer:
        (R_w, Tk_j, p) = the best of tops; ties: R_w first in the team;  the round's bids: every top's
        insert Tk_j at p in R_w's route;  close Tk_j
        refresh tops[w], and tops[i] of every R_i whose top was Tk_j (the others did not change)

    Selling the cheapest in-time insertion first lets every robot fill its time window with the work it
    does fastest before anyone spends it on slower work; a timed task nobody can fit in time is sold last,
    to the end of a route, as SSI would.
    """
    board = _Board(list(tasks), states)
    tops = [_Top(_Route(s, board), board) for s in states]
    keys, tasks_on_top, bids = [t.key for t in tops], [t.task for t in tops], [t.bid for t in tops]
    rounds = []
    while tops and keys[best := min(range(len(tops)), key=keys.__getitem__)] != _NOBODY:
        j, position = tops[best].entry[1:3]
        rounds.append(summarise(board.tasks[j], states[best].id, list(filter(None, bids)), keep))
        board.is_open[j] = False
        tops[best].route.win(board.tasks[j], position)
        for i in [i for i, k in enumerate(tasks_on_top) if k == j]:  # the winner's top was j too
            top = tops[i]
            keys[i], tasks_on_top[i], bids[i] = top.refresh(), top.task, top.bid
    return [top.route.won for top in tops], rounds


class _Board:
    """What every robot of one auction reads: the tasks by listed index (coordinates, limits, still open),
    the largest coordinate (for rounding), and the work and first offers computed once and shared."""

    def __init__(self, tasks: list[TaskSpec], states: Sequence[RobotState]):
        self.tasks, self.is_open = tasks, [True] * len(tasks)
        self.tx, self.ty, self.limits = [t.x for t in tasks], [t.y for t in tasks], [t.time_limit for t in tasks]
        self.reach = max(map(abs, self.tx + self.ty + [s.x for s in states] + [s.y for s in states]), default=0.0)
        self.latest = max((limit for limit in self.limits if limit is not None), default=-math.inf)
        kinds: dict[tuple, int] = {}  # (type, workload, energy rate): the work differs by nothing else
        self.kind_of = [kinds.setdefault((t.type, t.workload, t.energy_rate), len(kinds)) for t in tasks]
        self.kinds = list(kinds)
        self._work: dict[tuple, tuple[list, list, float, float]] = {}
        self._first: dict[tuple, list[list[tuple]]] = {}

    def work(self, state: RobotState) -> tuple[list[float | None], list[float | None], float, float]:
        """The robot's time and energy to execute each task (None: it cannot), and the least of each, per
        set of capabilities."""
        if state.capabilities not in self._work:
            caps = dict(state.capabilities)
            c = [caps.get(kind, 0.0) for kind, _, _ in self.kinds]
            time = [cost.execution_time(w, k) if k > 0 else None for (_, w, _), k in zip(self.kinds, c)]
            energy = [cost.execution_energy(r, w, k) if k > 0 else None for (_, w, r), k in zip(self.kinds, c)]
            self._work[state.capabilities] = ([time[k] for k in self.kind_of], [energy[k] for k in self.kind_of],
                                              min((t for t in time if t is not None), default=math.inf),
                                              min((e for e in energy if e is not None), default=math.inf))
        return self._work[state.capabilities]

    def first_heaps(self, route: _Route) -> list[list[tuple]]:
        """A copy of the heaps of offers on ``route`` while it is empty, made once per starting state."""
        s = route.state
        key = (s.speed, s.capabilities, s.x, s.y, s.energy, s.initial_energy, s.energy_factor)
        if key not in self._first:
            self._first[key] = _first_offers(route, self)
        return [list(heap) for heap in self._first[key]]


class _Route:
    """A robot's route during the auction: its tasks in execution order; the points it stands at (its
    start, then each task) and the legs between them, per axis; when each task starts (``starts[p]``: the
    finish of the one before) and the energy left before it (``left[p]``); each suffix's slack: how much
    later it may start and keep its timed tasks in time (a task already late sets no slack); and
    ``offer``, the best insertion of a task into the route as it stands until the next win (see
    :func:`_offers`). A win updates the lists from the inserted task on, with the same sums as a replay of
    the whole route."""

    __slots__ = ("state", "caps", "board", "work_time", "work_energy", "quickest", "cheapest", "margin", "won",
                 "xs", "ys", "legx", "legy", "starts", "left", "own", "slack", "energy", "offer", "closed", "spent")

    def __init__(self, state: RobotState, board: _Board):
        self.state, self.caps, self.board, self.won = state, dict(state.capabilities), board, []
        self.work_time, self.work_energy, self.quickest, self.cheapest = board.work(state)
        self.margin = _ROUNDING * (1.0 + 4.0 * board.reach / state.speed)
        self.xs, self.ys, self.legx, self.legy = [state.x], [state.y], [], []
        self.starts, self.left, self.own = [0.0], [state.energy], []
        self._update(0)

    def win(self, task: TaskSpec, position: int) -> None:
        """Insert ``task`` after the route's point ``position``: its two legs replace the one it splits."""
        self.won.insert(position, task)
        xs, ys = self.xs, self.ys
        xs.insert(position + 1, task.x)
        ys.insert(position + 1, task.y)
        legs = range(position, min(position + 2, len(self.won)))
        self.legx[position:position + 1] = [abs(xs[p + 1] - xs[p]) for p in legs]
        self.legy[position:position + 1] = [abs(ys[p + 1] - ys[p]) for p in legs]
        self._update(position)

    def _update(self, first: int) -> None:
        """The start times and energies from task ``first`` on, the slack, the offers, and whether spent or
        closed."""
        s, won, starts, left, own = self.state, self.won, self.starts, self.left, self.own
        del starts[first + 1:], left[first + 1:], own[first:]
        for k in range(first, len(won)):
            t, d = won[k], self.legx[k] + self.legy[k]
            c, limit = self.caps[t.type], t.time_limit
            starts.append(starts[k] + cost.task_time(d, s.speed, t.workload, c))
            left.append(left[k] - cost.task_energy(d, s.energy_factor, t.energy_rate, t.workload, c))
            own.append(limit - starts[-1] if limit is not None and starts[-1] <= limit else math.inf)
        self.slack = list(accumulate(reversed(own), min, initial=math.inf))[::-1]
        self.energy = left[-1]
        # Closed: even the quickest task could not be in time anywhere, not even by the latest limit (the
        # first position whose slack holds it starts too late), so every timed offer is at the end.
        quick = bisect_left(self.slack, self.quickest * (1.0 - _ROUNDING) - self.margin)
        self.closed = quick > len(won) or starts[quick] + self.quickest > self.board.latest
        self.offer = _offers(self)
        # Spent: even the cheapest task, with no travel, would break the reserve (up to rounding, as a
        # detour is >= 0), so every offer would be None.
        tolerance = _ROUNDING * (1.0 + abs(self.energy) + 4.0 * s.energy_factor * self.board.reach)
        self.spent = self.energy - self.cheapest < cost.RESERVE * s.initial_energy - tolerance

    def bid(self, entry: tuple) -> Bid:
        """Eq. 4 on an offer: the energy share left after the insertion per unit of the time it adds."""
        value = cost.bid(self.energy, entry[4], self.state.initial_energy, entry[0])
        return Bid(self.state.id, self.board.tasks[entry[1]].id, value)


def _offers(route: _Route) -> Callable[[int], tuple | None]:
    """``offer(j)``: the heap entry of the best insertion of task ``j`` into ``route`` as it stands --
    (added time, j, position, version, added energy, class), the version being the route's length -- or
    None if the robot cannot do it within the reserve. What ``offer`` reads is bound here once: the winner
    makes many offers on one route.

    timed task j, for p where slack[p] >= work (a suffix: slack never decreases along the route), until
    the task would start too late to finish in time:
        skip unless starts[p] + d(P_p, task) / V + work <= limit
        added = (d(P_p, task) + d(task, P_p+1) - d(P_p, P_p+1)) / V + work
        keep the least added <= slack[p] (the first such p on ties) whose energy keeps the reserve
    no such p, or an untimed task, or a closed route: at the end, late or untimed
    """
    s, board, work_time, work_energy = route.state, route.board, route.work_time, route.work_energy
    tx, ty, limits, speed, factor, energy = board.tx, board.ty, board.limits, s.speed, s.energy_factor, route.energy
    xs, ys, legx, legy, starts, slack = route.xs, route.ys, route.legx, route.legy, route.starts, route.slack
    floor, version, last = cost.RESERVE * s.initial_energy, len(route.won), len(route.won)
    margin, closed = route.margin, route.closed

    def offer(j: int) -> tuple | None:
        work, limit, x, y = work_time[j], limits[j], tx[j], ty[j]
        if work is None:
            return None
        if limit is not None and not closed:
            best, best_dt, best_de = -1, 0.0, 0.0
            for p in range(bisect_left(slack, work * (1.0 - _ROUNDING) - margin), last + 1):
                start = starts[p]
                if start + work > limit:
                    break  # every later position starts later still
                d_in = abs(x - xs[p]) + abs(y - ys[p])
                if start + d_in / speed + work > limit:
                    continue
                detour = d_in
                if p < last:
                    detour += abs(xs[p + 1] - x) + abs(ys[p + 1] - y) - legx[p] - legy[p]
                dt = detour / speed + work
                if dt <= slack[p] and (best < 0 or dt < best_dt) \
                        and energy - (factor * detour + work_energy[j]) >= floor:
                    best, best_dt, best_de = p, dt, factor * detour + work_energy[j]
            if best >= 0:
                return best_dt, j, best, version, best_de, IN_TIME
        d = abs(x - xs[last]) + abs(y - ys[last])
        added = factor * d + work_energy[j]
        if energy - added < floor:
            return None
        return d / speed + work, j, last, version, added, UNTIMED if limit is None else LATE

    return offer


def _first_offers(route: _Route, board: _Board) -> list[list[tuple]]:
    """``offer(j)`` of every task on the empty route, as heaps by class, in one pass: going straight there
    from the start at clock 0, a timed task is in time iff it ends by its limit (the added time is the
    whole time, and at least the work time)."""
    s, floor = route.state, cost.RESERVE * route.state.initial_energy
    heaps: list[list[tuple]] = [[], [], []]
    for j, (work, work_energy, x, y, limit) in enumerate(zip(route.work_time, route.work_energy, board.tx,
                                                             board.ty, board.limits)):
        if work is not None:
            d = abs(x - s.x) + abs(y - s.y)
            added = s.energy_factor * d + work_energy
            if route.energy - added >= floor:
                dt = d / s.speed + work
                kind = UNTIMED if limit is None else IN_TIME if dt <= limit else LATE
                heaps[kind].append((dt, j, 0, 0, added, kind))
    for heap in heaps:
        heapify(heap)
    return heaps


class _Top:
    """A robot's heaps of offers (one per class) and its best offer on its current route, kept between
    rounds: the heap entry, its task (-1: none) and sort key, and the bid it makes."""

    __slots__ = ("route", "heaps", "is_open", "entry", "task", "key", "bid")

    def __init__(self, route: _Route, board: _Board):
        self.route, self.heaps, self.is_open = route, board.first_heaps(route), board.is_open
        self.refresh()

    def refresh(self) -> tuple:
        """Drop offers on sold tasks and make stale ones again until the best class's top is current; its
        key. A stale offer made again may change class (and heap)."""
        heaps, is_open, offer, version = self.heaps, self.is_open, self.route.offer, len(self.route.won)
        if self.route.spent:
            for heap in heaps:
                heap.clear()
        elif self.route.closed and heaps[IN_TIME]:
            # what the loop below would do, one offer at a time: every in-time offer made again is late
            heaps[LATE] += [again for e in heaps[IN_TIME] if is_open[e[1]] and (again := offer(e[1])) is not None]
            heaps[IN_TIME].clear()
            heapify(heaps[LATE])
        while heap := heaps[0] or heaps[1] or heaps[2]:
            top = heap[0]
            if not is_open[top[1]]:
                heappop(heap)
            elif top[3] == version:
                self.entry, self.task, self.key, self.bid = top, top[1], (top[5], top[0]), self.route.bid(top)
                return self.key
            elif (again := offer(top[1])) is None:
                heappop(heap)
            elif again[5] == top[5]:
                heapreplace(heap, again)
            else:
                heappop(heap)
                heappush(heaps[again[5]], again)
        self.entry, self.task, self.key, self.bid = None, -1, _NOBODY, None
        return self.key
