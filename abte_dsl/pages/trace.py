"""What the page reads from ``trace.csv``: each task's end and each robot's way points.

It reads the events' typed columns (``kind``, ``task``, ``x``, ``y``; several events of one row ``;``
apart, see :mod:`abte_dsl.world.events`). A folder written before those columns existed has only the
``event`` column's words, which are read instead, so an old run still gets its page.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from .folder import RunFolder

POINT = re.compile(r"\((\d+), (\d+)\)")
OLD_WORDS = {"accomplished": "accomplish", "timed_out": "late", "blocked": "blocked", "detours": "detour"}


@dataclass(frozen=True)
class Happened:
    """One event of a trace row: its kind (``trace.csv``'s name), task and point."""

    robot: str
    kind: str
    task: str
    x: int | None
    y: int | None


@dataclass(frozen=True)
class RobotTasks:
    """One robot's share: the tasks it won (or, for a baseline, claimed) and how each ended."""

    won: tuple[str, ...]
    in_time: tuple[str, ...]
    late: tuple[str, ...]

    @property
    def not_done(self) -> tuple[str, ...]:
        return tuple(t for t in self.won if t not in self.in_time and t not in self.late)


def events(folder: RunFolder):
    """Each event of the trace, in order."""
    for row in folder.trace:
        yield from (_typed(row) if "kind" in row else _worded(row))


def _typed(row: dict):
    if not row["kind"]:
        return
    for kind, task, x, y in zip(*(row[k].split(";") for k in ("kind", "task", "x", "y"))):
        yield Happened(row["robot"], kind, task, int(x), int(y))


def _worded(row: dict):
    for event in row["event"].split("; ") if row["event"] else ():
        words = event.split()
        point = POINT.search(event)
        if words[0] in OLD_WORDS:
            yield Happened(row["robot"], OLD_WORDS[words[0]], words[-1] if len(words) == 2 else "",
                           *(map(int, point.groups()) if point else (None, None)))


def robot_tasks(folder: RunFolder) -> dict[str, RobotTasks]:
    """Per robot in team order: its tasks from ``allocation.json``, their ends from the trace."""
    won = {a["robot"]["id"]: tuple(t["id"] for t in a["tasks"]) for a in folder.allocation["allocation"]}
    ended: dict[str, dict[str, list[str]]] = {rid: {"accomplish": [], "late": []} for rid in folder.team}
    for e in events(folder):
        if e.kind in ("accomplish", "late"):
            ended[e.robot][e.kind].append(e.task)
    return {rid: RobotTasks(won.get(rid, ()), tuple(ended[rid]["accomplish"]), tuple(ended[rid]["late"]))
            for rid in folder.team}


def paths(folder: RunFolder) -> dict[str, list[tuple[int, int]]]:
    """Each robot's way points, read from the trace's events: blocked points, detour ends and executed tasks.

    Moves between them follow the Manhattan route (x first), so the drawing is schematic between points."""
    where = {t["id"]: (t["x"], t["y"]) for t in folder.scenario["tasks"]}
    points = {r["id"]: [(r["x"], r["y"])] for r in folder.scenario["robots"]}
    for e in events(folder):
        if e.kind in ("accomplish", "late") and e.task in where:
            points[e.robot].append(where[e.task])
        elif e.kind in ("blocked", "detour") and e.x is not None:
            points[e.robot].append((e.x, e.y))
    return points
