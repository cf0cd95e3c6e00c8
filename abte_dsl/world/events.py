"""What happens in the world, as records: the world's leaves and the event loop emit one :class:`Event` per
thing that happened (a task selected, a move blocked, a task executed, a robot stopped, …), and a run's
trace keeps them in :class:`TraceRecord` s, one per node tick (and one per event of the loop's own).

Everything that reports a run reads these fields: the trace (:mod:`abte_dsl.world.simulate`), the report's
map, the baselines' "what was executed". A plugin's leaves report events of their own kinds
(:class:`EventKind`), which the trace writes and words alike. :func:`describe` words a trace row's events
as the ``event`` column of ``trace.csv`` has always read (``"blocked at (7, 10)"``); nothing reads that
wording back.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from enum import Enum
from itertools import groupby


class Kind(Enum):
    """What happened; the value is how ``trace.csv`` names it."""

    SELECT = "select"  # GetTasks made ``task`` current (claimed it, when claiming)
    GIVE_UP = "give_up"  # ``task`` given up by this robot; ``cause`` says why
    BLOCKED = "blocked"  # MoveToTask stopped before an obstacle, at (x, y)
    DETOUR = "detour"  # AvoidObstacle walked ``steps`` around the obstacles to ``task``
    ARRIVE = "arrive"  # MoveToTask reached ``task`` (``steps`` walked, 0 when already there)
    ACCOMPLISH = "accomplish"  # ``task`` executed within its time limit
    LATE = "late"  # ``task`` executed after its time limit
    FAIL = "fail"  # an attempt at ``task`` failed (a plugin's unreliable execution): its time and energy spent
    FOUND = "found"  # ``task``, hidden until now, revealed by this robot
    AWARD = "award"  # ``task``, revealed mid-mission, won by this robot in an auction among the live robots
    STOP = "stop"  # the robot stopped; ``cause`` is the rule (done, energy, failures, ticks, failed)
    TAKE_OVER = "take_over"  # ``task`` of the failed robot ``cause`` re-auctioned to this robot
    ADOPT = "adopt"  # the robot runs a new ``tree`` from now (number ``steps`` of its history); ``cause`` says why


@dataclass(frozen=True)
class EventKind:
    """A kind of event a plugin's leaves report (:class:`Kind` is the world's own): its name in
    ``trace.csv``, and its words there as a format string over the event's fields
    (``"charges to {energy:.0f}"``)."""

    value: str
    words: str = ""

    def describe(self, event: Event) -> str:
        if not self.words:
            return self.value
        return self.words.format(**{f.name: getattr(event, f.name) for f in fields(event)})


def kind_named(value: str) -> Kind | EventKind:
    """The kind ``trace.csv`` names ``value``: the world's own, or a plugin's."""
    try:
        return Kind(value)
    except ValueError:
        return EventKind(value)


EXECUTED = frozenset({Kind.ACCOMPLISH, Kind.LATE})
WAYPOINTS = frozenset({Kind.BLOCKED, Kind.DETOUR, *EXECUTED})  # the points the report's map draws


@dataclass(frozen=True, slots=True)
class Event:
    """One thing that happened to ``robot``: where it stood (x, y), its clock and energy right after."""

    kind: Kind | EventKind
    robot: str
    time: float
    x: int
    y: int
    energy: float
    task: str = ""  # the task it concerns, "" for none
    steps: int = 0  # grid steps walked (detour, arrive, blocked)
    cause: str = ""  # why (give_up, stop, adopt) or from whom (take_over)
    tree: str = ""  # the phenotype adopted (adopt)


@dataclass(frozen=True)
class TraceRecord:
    time: float  # the robot's clock after the tick
    robot: str
    node: str  # the node's tag; "" for the robot's own events (stopping, taking over tasks)
    status: str
    events: tuple[Event, ...] = ()  # what the tick did to the world, if anything

    @property
    def event(self) -> str:
        """The events in words, as ``trace.csv``'s ``event`` column shows them."""
        return describe(self.events)


FIELDS = ("kind", "task", "x", "y", "energy", "steps", "cause")  # trace.csv's event columns, in order
_WORDS = {
    Kind.SELECT: lambda e: f"takes {e.task}",
    Kind.GIVE_UP: lambda e: f"gives up {e.task}: {e.cause}",
    Kind.BLOCKED: lambda e: f"blocked at ({e.x}, {e.y})",
    Kind.DETOUR: lambda e: f"detours {e.steps} to ({e.x}, {e.y})",
    Kind.ACCOMPLISH: lambda e: f"accomplished {e.task}",
    Kind.LATE: lambda e: f"timed_out {e.task}",
    Kind.FAIL: lambda e: f"fails at {e.task}",
    Kind.FOUND: lambda e: f"finds {e.task}",
    Kind.AWARD: lambda e: f"wins {e.task}",
    Kind.STOP: lambda e: f"stops: {e.cause}",
    Kind.ADOPT: lambda e: f"adopts tree {e.steps}: {e.cause}",
}


def describe(events: Sequence[Event]) -> str:
    """The events in words, ``"; "`` between them: one phrase per event (an arrival says nothing), and
    one for each run of tasks taken over from the same robot (``"takes over T2 T3 from R1-1"``)."""
    phrases = []
    for (kind, cause), run in groupby(events, lambda e: (e.kind, e.cause if e.kind is Kind.TAKE_OVER else "")):
        if kind is Kind.TAKE_OVER:
            phrases.append(f"takes over {' '.join(e.task for e in run)} from {cause}")
        elif kind in _WORDS:
            phrases.extend(_WORDS[kind](e) for e in run)
        elif isinstance(kind, EventKind):
            phrases.extend(kind.describe(e) for e in run)
    return "; ".join(phrases)


def columns(events: Sequence[Event]) -> list[str]:
    """The events' :data:`FIELDS`, one column each; several events in a row are listed in order, ``;``
    between them (GetTasks may give tasks up before it takes one)."""
    return [";".join(_cell(getattr(e, name)) for e in events) for name in FIELDS]


def _cell(value) -> str:
    return value.value if isinstance(value, (Kind, EventKind)) else str(value)
