"""What the page reads from ``trace.csv``: each task's end and each robot's way points.

These read the ``event`` column's words (``accomplished T3``, ``timed_out T3``, ``blocked at (x, y)``,
``detours N to (x, y)``), the trace's only record of them.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from .folder import RunFolder

POINT = re.compile(r"\((\d+), (\d+)\)")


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
    """``(time, robot, words)`` for each event of the trace, in order."""
    for row in folder.trace:
        for event in row["event"].split("; ") if row["event"] else ():
            yield float(row["time"]), row["robot"], event


def robot_tasks(folder: RunFolder) -> dict[str, RobotTasks]:
    """Per robot in team order: its tasks from ``allocation.json``, their ends from the trace."""
    won = {a["robot"]["id"]: tuple(t["id"] for t in a["tasks"]) for a in folder.allocation["allocation"]}
    ended: dict[str, dict[str, list[str]]] = {rid: {"accomplished": [], "timed_out": []} for rid in folder.team}
    for _, robot, event in events(folder):
        words = event.split()
        if len(words) == 2 and words[0] in ("accomplished", "timed_out"):
            ended[robot][words[0]].append(words[1])
    return {rid: RobotTasks(won.get(rid, ()), tuple(ended[rid]["accomplished"]), tuple(ended[rid]["timed_out"]))
            for rid in folder.team}


def paths(folder: RunFolder) -> dict[str, list[tuple[int, int]]]:
    """Each robot's way points, read from the trace: blocked points, detour ends and executed tasks.

    Moves between them follow the Manhattan route (x first), so the drawing is schematic between points."""
    scenario = folder.scenario
    where = {t["id"]: (t["x"], t["y"]) for t in scenario["tasks"]}
    points = {r["id"]: [(r["x"], r["y"])] for r in scenario["robots"]}
    for _, robot, event in events(folder):
        words = event.split()
        if words[0] in ("accomplished", "timed_out") and words[-1] in where:
            points[robot].append(where[words[-1]])
        elif words[0] in ("blocked", "detours"):
            x, y = POINT.search(event).groups()
            points[robot].append((int(x), int(y)))
    return points
