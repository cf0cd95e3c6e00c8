"""The team's virtual states during one SSI auction, as arrays: every robot's offer on a task in a few
vector operations, so that a round costs a constant number of array passes, not a Python loop per robot.

The numbers are :mod:`abte_dsl.command.cost`'s (Eq. 1-4), operation for operation and in the same order, so
each bid is the same IEEE double the scalar formula gives, and so are the allocations (``tests/
test_auction_golden.py`` holds today's allocations of every shipped scenario against the first, scalar
implementation's). ``argmax`` returns the first maximum, which is the auction's tie rule (the robot first
in the team; among one robot's offers, the task first as listed).

What stays small between rounds:

- ``priority``/``listed``: a robot too poor for even the cheapest kind of task in the auction, with no
  travel, can never bid again (``f*d >= 0`` and rounding is monotone), so it leaves the arrays: a round
  reads only the robots that can still win something.
- ``global``: each robot's best offer is kept between rounds; a round makes offers again only for the
  winner (its state moved) and for the robots whose best offer was the task just sold, and robots in one
  state (untouched robots of one type) share one pass. Memory is O(robots + tasks), never the
  robots x tasks table of every offer.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from . import cost
from .allocation import Bid, Round
from .protocol import RobotState, TaskSpec

CHUNK = 1 << 20  # offers made in one array pass at most (robots x tasks), to bound the temporaries


class VirtualTeam:
    """Each robot's virtual state (location, energy left) beside its fixed numbers, in team order, and
    the tasks it won so far (``won``)."""

    def __init__(self, states: Sequence[RobotState], tasks: Sequence[TaskSpec]):
        self.states = list(states)
        self.won: list[list[TaskSpec]] = [[] for _ in self.states]
        column = lambda values: np.array(values, dtype=float)
        self.x, self.y = column([s.x for s in states]), column([s.y for s in states])
        self.energy = column([s.energy for s in states])
        self.speed, self.e0 = column([s.speed for s in states]), column([s.initial_energy for s in states])
        self.factor = column([s.energy_factor for s in states])
        self.reserve = cost.RESERVE * self.e0
        self.types = sorted({t.type for t in tasks})
        caps = [dict(s.capabilities) for s in states]
        self.caps = np.array([[c.get(k, 0.0) for k in self.types] for c in caps], dtype=float).reshape(
            len(states), len(self.types))
        self.cheapest = self._cheapest(tasks)

    def _cheapest(self, tasks: Sequence[TaskSpec]) -> np.ndarray:
        """Per robot, the least energy any task of the auction costs it with no travel (inf: it can do none)."""
        least = np.full(len(self.states), np.inf)
        kinds = {(t.type, t.energy_rate, t.workload) for t in tasks}
        for kind, rate, workload in kinds:
            c = self.caps[:, self.types.index(kind)]
            with np.errstate(divide="ignore", invalid="ignore"):
                least = np.where(c > 0, np.minimum(least, (rate * workload) / c), least)
        return least

    def spent(self, i: int) -> bool:
        """Whether robot ``i`` can never afford a task of this auction again."""
        return not self.energy[i] - self.cheapest[i] >= self.reserve[i]

    def win(self, i: int, task: TaskSpec, energy: float) -> None:
        """Robot ``i`` advances to the state after ``task``: at its location, ``energy`` poorer."""
        self.x[i], self.y[i], self.energy[i] = task.x, task.y, self.energy[i] - energy
        self.won[i].append(task)

    def offers(self, rows, tx, ty, rate_work, workload, kind) -> tuple[np.ndarray, np.ndarray]:
        """(bids, energy costs) of robots ``rows`` (an index array or slice) on tasks at ``tx, ty`` (scalars
        or rows of a matrix, broadcast); a bid is ``-inf`` where the robot cannot do the task or it would
        break the reserve. Eq. 1-4 as in :mod:`~abte_dsl.command.cost`::

            d = |tx - x| + |ty - y|;  Ec = f*d + (mu*sigma)/C;  Tc = d/V + sigma/C
            B = (E - Ec) / E0 * 100 / Tc   where C > 0 and E - Ec >= reserve
        """
        col = lambda a: a[rows][..., None] if np.ndim(tx) else a[rows]
        c = self.caps[rows][..., kind] if np.ndim(tx) else self.caps[rows, kind]
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.abs(tx - col(self.x)) + np.abs(ty - col(self.y))
            spend = col(self.factor) * d + rate_work / c
            left = col(self.energy) - spend
            able = (c > 0) & (left >= col(self.reserve))
            bids = np.where(able, left / col(self.e0) * 100.0 / (d / col(self.speed) + workload / c), -np.inf)
        return bids, spend


def first_two(bids: np.ndarray) -> tuple[int, int, int]:
    """The best bid's index, the runner-up's (-1: none) and how many bid (bids ``-inf`` did not)."""
    best = int(np.argmax(bids)) if bids.size else -1
    if best < 0 or bids[best] == -np.inf:
        return -1, -1, 0
    count = int(np.count_nonzero(bids > -np.inf))
    if count < 2:
        return best, -1, count
    value, bids[best] = bids[best], -np.inf
    second = int(np.argmax(bids))
    bids[best] = value
    return best, second, count


def sell_in_sequence(team: VirtualTeam, sequence: Sequence[TaskSpec], keep: bool = False) -> list[Round]:
    """Algorithm 1's loop, one task at a time, over the robots that can still afford a task.

    for Tk_j in sequence:
        B_ij = CalculateBid(virtual R_i, Tk_j) for every R_i still able, if affordable   (one array pass)
        winner = first R_i with the highest B_ij   (none: Tk_j stays unallocated)
        Tk_{winner} += Tk_j;  virtual winner moves to Tk_j, pays its energy;  too poor now: leaves the pass
    """
    rows = np.arange(len(team.states))
    ids = [s.id for s in team.states]
    rounds = []
    for task in sequence:
        kind = team.types.index(task.type)
        bids, spend = team.offers(rows, task.x, task.y, task.energy_rate * task.workload, task.workload, kind)
        best, second, count = first_two(bids)
        if best < 0:
            rounds.append(Round(task, None))
            continue
        i = int(rows[best])
        kept = tuple(Bid(ids[rows[k]], task.id, float(bids[k])) for k in np.flatnonzero(bids > -np.inf)) if keep else ()
        rounds.append(Round(task, ids[i], float(bids[best]), ids[rows[second]] if second >= 0 else None,
                            float(bids[second]) if second >= 0 else None, count, kept))
        team.win(i, task, float(spend[best]))
        if team.spent(i):
            rows = rows[rows != i]
    return rounds


class _Board:
    """The tasks of a ``global`` auction as arrays, and which are still open."""

    def __init__(self, team: VirtualTeam, tasks: Sequence[TaskSpec]):
        self.tasks = list(tasks)
        self.x = np.array([t.x for t in tasks], dtype=float)
        self.y = np.array([t.y for t in tasks], dtype=float)
        self.rate_work = np.array([t.energy_rate * t.workload for t in tasks], dtype=float)
        self.workload = np.array([t.workload for t in tasks], dtype=float)
        self.kind = np.array([team.types.index(t.type) for t in tasks], dtype=int)
        self.closed = np.zeros(len(tasks), dtype=bool)


def sell_globally(team: VirtualTeam, tasks: Sequence[TaskSpec], keep: bool = False) -> list[Round]:
    """Classic SSI: each round sells the single best (robot, task) pair.

    top[i] = R_i's best offer on the open tasks (ties: the task first as listed)
    while some robot has a top:
        (R_w, Tk_j) = the highest top; ties: R_w first in team;  the round's bids: every top
        Tk_{R_w} += Tk_j;  close Tk_j;  virtual R_w advances
        top[i] made again for R_w and for every R_i whose top was Tk_j (the others did not move)
    """
    board, ids = _Board(team, tasks), [s.id for s in team.states]
    n = len(team.states)
    if not board.tasks:
        return []
    top_bid, top_task, top_spend = np.full(n, -np.inf), np.full(n, -1), np.zeros(n)
    _refresh(team, board, np.arange(n), top_bid, top_task, top_spend)
    rounds = []
    while True:
        best, second, count = first_two(top_bid.copy())
        if best < 0:
            return rounds
        j = int(top_task[best])
        kept = tuple(Bid(ids[i], board.tasks[top_task[i]].id, float(top_bid[i]))
                     for i in np.flatnonzero(top_task >= 0)) if keep else ()
        rounds.append(Round(board.tasks[j], ids[best], float(top_bid[best]), ids[second] if second >= 0 else None,
                            float(top_bid[second]) if second >= 0 else None, count, kept))
        board.closed[j] = True
        team.win(best, board.tasks[j], float(top_spend[best]))
        _refresh(team, board, np.flatnonzero(top_task == j), top_bid, top_task, top_spend)


def _refresh(team: VirtualTeam, board: _Board, rows: np.ndarray, top_bid, top_task, top_spend) -> None:
    """Make the best open offer again for robots ``rows``, once per distinct state, in chunks of offers."""
    shared: dict[tuple, list[int]] = {}
    for i in map(int, rows):
        key = (team.x[i], team.y[i], team.energy[i], team.speed[i], team.e0[i], team.factor[i], *team.caps[i])
        shared.setdefault(key, []).append(i)
    groups = list(shared.values())
    step = max(1, CHUNK // max(1, len(board.tasks)))
    for start in range(0, len(groups), step):
        chunk = groups[start:start + step]
        bids, spend = team.offers(np.array([g[0] for g in chunk]), board.x, board.y, board.rate_work,
                                  board.workload, board.kind)
        bids[:, board.closed] = -np.inf
        for row, (group, j) in enumerate(zip(chunk, np.argmax(bids, axis=1))):
            found = bids[row, j] > -np.inf
            top_bid[group] = bids[row, j] if found else -np.inf
            top_task[group], top_spend[group] = (j, spend[row, j]) if found else (-1, 0.0)
