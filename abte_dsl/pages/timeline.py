"""The team's timeline (a Gantt chart): what each robot did when, read from the trace's typed events.

A robot's clock moves only while it walks or works (:mod:`abte_dsl.world.rescue`), and every event holds
the clock right after it, so the time since the robot's previous event is what that event took:

- ``arrive`` or ``blocked`` (MoveToTask): travel; ``detour`` (AvoidObstacle): travel around obstacles;
- ``accomplish`` or ``late`` (Execute<Type>): work on that task, drawn in its type's colour;
- after its last stop the robot stands idle until the team's last clock, unless it stopped out of
  service (a fault, ``--fail``, or its energy at the stop level): its bar ends there;
- stops (with their cause), tasks given up, tasks taken over from a failed robot and trees adopted
  (GEESE) are marks at their time.

The other events (``select``) take no time. Times are simulated seconds, the robots' clocks.
"""

from __future__ import annotations

from dataclasses import dataclass
from html import escape

from ..world.events import Kind
from . import svg
from .folder import RunFolder
from .plots import hues
from .trace import FAILED, events

SPANS = {Kind.ARRIVE: "travel", Kind.BLOCKED: "travel", Kind.DETOUR: "detour",
         Kind.ACCOMPLISH: "work", Kind.LATE: "work"}  # the events that take time, and as what
MARKS = (Kind.STOP, Kind.GIVE_UP, Kind.TAKE_OVER, Kind.ADOPT)
OUT_OF_SERVICE = ("failed", "energy")  # stops after which a robot does nothing, not even wait


@dataclass(frozen=True)
class Span:
    """``robot`` was busy with ``activity`` (travel, detour, work, idle) from ``start`` to ``end``."""

    robot: str
    activity: str
    start: float
    end: float
    task: str = ""
    type: str = ""  # the task's type, for work
    late: bool = False  # work done after the task's time limit
    energy: float = 0.0  # the energy it spent
    about: str = ""  # the type of the task it was about (travel to it included), for the hover

    def hover(self) -> str:
        """What the bar's tooltip says: the task, its type, the span's start, end and energy."""
        task = f"task {self.task} ({self.about})" if self.task else self.activity
        return (f"{task}: {self.activity} {'late ' if self.late else ''}from {self.start:.2f} s to {self.end:.2f} s,"
                f" energy {self.energy:.1f}")


@dataclass(frozen=True)
class Mark:
    """An event of ``kind`` (:data:`MARKS`) at ``time``; ``cause`` as the event has it."""

    robot: str
    kind: Kind
    time: float
    task: str = ""
    cause: str = ""


@dataclass(frozen=True)
class Timeline:
    """One run's timeline: spans and marks per robot, in team order."""

    method: str
    team: tuple[str, ...]
    spans: dict[str, list[Span]]
    marks: dict[str, list[Mark]]
    end: float  # the team's last clock
    types: tuple[str, ...]  # the task types, in the scenario's order
    limits: dict[str, float]  # each timed task type's time limit τ

    def bars(self, robot: str, activity: str, type: str = "", late: bool = False) -> list[Span]:
        return [s for s in self.spans[robot] if (s.activity, s.type, s.late) == (activity, type, late)]


def timeline(folder: RunFolder) -> Timeline:
    """The folder's timeline, from its trace's events."""
    types = task_types(folder)
    team = tuple(folder.team)
    spans: dict[str, list[Span]] = {rid: [] for rid in team}
    marks: dict[str, list[Mark]] = {rid: [] for rid in team}
    clock = dict.fromkeys(team, 0.0)
    energy = {r["id"]: float(r["type"]["energy"]) for r in folder.scenario.get("robots", ())}
    for e in events(folder):
        spent = energy.get(e.robot, e.energy) - e.energy
        if e.kind in SPANS and e.time > clock[e.robot]:
            spans[e.robot].append(Span(e.robot, SPANS[e.kind], clock[e.robot], e.time, e.task,
                                       types.get(e.task, "") if e.kind in (Kind.ACCOMPLISH, Kind.LATE) else "",
                                       e.kind is Kind.LATE, spent, types.get(e.task, "")))
        clock[e.robot] = max(clock[e.robot], e.time)
        energy[e.robot] = e.energy
        if e.kind in MARKS:
            marks[e.robot].append(Mark(e.robot, e.kind, e.time, e.task, e.cause))
    end = max([float(folder.metrics.get("makespan", 0.0)), *clock.values()])
    for rid in team:
        stops = [m for m in marks[rid] if m.kind is Kind.STOP]
        if end > clock[rid] and not (stops and stops[-1].cause in OUT_OF_SERVICE):
            spans[rid].append(Span(rid, "idle", clock[rid], end))
    kinds = folder.scenario.get("task_types", ())
    order = tuple(dict.fromkeys([*(k["name"] for k in kinds), *sorted(set(types.values()))]))
    limits = {k["name"]: float(k["time_limit"]) for k in kinds if k.get("time_limit") is not None}
    return Timeline(folder.method, team, spans, marks, end, order, limits)


def task_hovers(line: Timeline) -> dict[str, str]:
    """Each task worked on: who, from when to when, with what energy (the map's hovers)."""
    return {s.task: f"{s.robot} worked on it {'(late) ' if s.late else ''}from {s.start:.2f} s to {s.end:.2f} s, "
                    f"energy {s.energy:.1f}"
            for spans in line.spans.values() for s in spans if s.activity == "work" and s.task}


def task_types(folder: RunFolder) -> dict[str, str]:
    """Each task's type: from the scenario (``run.json``), else from ``allocation.json``."""
    allocated = {t["id"]: t["type"] for a in folder.allocation["allocation"] for t in a["tasks"]}
    return allocated | {t["id"]: t["type"]["name"] for t in folder.scenario.get("tasks", ())}


# ---------------------------------------------------------------------------------------------- drawing

TRAVEL, IDLE, LATE = "#9a9a9a", "#dedede", "#c00000"
MARKED = {Kind.GIVE_UP: ("x", "#8b0000", "task given up"),
          Kind.TAKE_OVER: ("P", "#1a7f37", "took over a failed robot's tasks"),
          Kind.ADOPT: ("d", "#6a3d9a", "adopted a new tree")}
STOPPED = ("|", "#222222", "stopped (cause beside it)")
FELL = ("X", LATE, "stopped by a failure rule or a fault")


DARK2 = ("#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02", "#a6761d", "#666666")
ROW = 21.6  # points per robot
HATCHES = {"detour": ("white", "M0,6 L6,0"), "late": (LATE, "M0,6 L6,0 M0,0 L6,6")}


def type_colours(types: tuple[str, ...]) -> dict[str, str]:
    """One colour per task type, in the scenario's order: Dark2's eight (not the robots' tab20), then
    evenly spaced hues."""
    return dict(zip(types, hues(len(types)) if len(types) > 8 else DARK2))


def gantt(line: Timeline, x_max: float, flagged: set[str], robot_colours: dict[str, str]) -> str:
    """``line`` as an SVG Gantt chart up to ``x_max`` seconds: a row per robot (flagged ones in red), each
    kind of bar one group whose id names the method, robot and kind (``gantt-abte-R1-1-work-Search``)."""
    colours = type_colours(line.types)
    names = [f"{r} (fell short)" if r in flagged else r for r in line.team]
    left = 24 + max(svg.text_width(n, 8) for n in names) if names else 40
    box = svg.Box(left, 24, 777, 24 + ROW * (len(line.team) + 0.2))
    x, y = svg.Scale(0, x_max, box.left, box.right), svg.Scale(-0.6, len(line.team) - 0.4, box.top, box.bottom)
    canvas = svg.Canvas(792, 0)
    canvas.add("defs", "".join(_hatch(line.method, kind) for kind in HATCHES))
    ticks = [t for t in svg.linear_ticks(0, x_max) if t <= x_max]
    svg.x_axis(canvas, box, x, ticks, "simulated time (s)", 8, grid="#eeeeee")
    for row, rid in enumerate(line.team):
        _row(canvas, line, rid, row, _styles(colours), (x, y))
    _limits(canvas, line, box, x)
    _robots(canvas, line.team, names, flagged, robot_colours, box, y)
    svg.frame(canvas, box)
    entries = _legend(line, colours)
    canvas.width = max(canvas.width, svg.legend_width(entries, 5) + 10)
    middle = canvas.width / 2
    canvas.height = box.bottom + 44 + svg.legend(canvas, entries, middle, box.bottom + 36, 5, centre=True)
    return canvas.svg()


def _hatch(method: str, kind: str) -> str:
    colour, lines = HATCHES[kind]
    return (f'<pattern id="hatch-{escape(method)}-{kind}" patternUnits="userSpaceOnUse" width="6" height="6">'
            f'<path d="{lines}" stroke="{colour}" stroke-width="0.8"/></pattern>')


def _styles(colours: dict[str, str]) -> list[tuple[str, str, bool, str, str]]:
    """Each kind of bar (activity, task type, late), its fill and its hatch (a pattern of :data:`HATCHES`)."""
    styles = [("travel", "", False, TRAVEL, ""), ("detour", "", False, TRAVEL, "detour"), ("idle", "", False, IDLE, "")]
    return styles + [("work", t, late, c, "late" if late else "") for t, c in colours.items() for late in (False, True)]


def _row(canvas: svg.Canvas, line: Timeline, rid: str, row: int, styles, scales) -> None:
    """One robot's bars, one group per kind of bar (its hatch a group after it), then its marks."""
    x, y = scales
    for activity, kind, late, fill, hatch in styles:
        spans = line.bars(rid, activity, kind, late)
        if not spans:
            continue
        half = (0.1 if activity == "idle" else 0.3)
        top, bottom = y(row - half), y(row + half)
        paths = "".join(_bar(x(s.start), x(s.end), top, bottom, s.hover()) for s in spans)
        gid = "-".join(filter(None, ("gantt", line.method, rid, activity, "late" if late else "", kind)))
        canvas.add("g", paths, id=gid, style=f"fill: {fill}; stroke: white; stroke-width: 0.6")
        if hatch:
            canvas.add("g", paths, style=f"fill: url(#hatch-{line.method}-{hatch}); stroke: none")
    stops = [m for m in line.marks[rid] if m.kind is Kind.STOP]
    for mark in line.marks[rid]:
        _mark(canvas, mark, (x(mark.time), y(row), y(row - 0.3)), final=mark is stops[-1])


def _bar(left: float, right: float, top: float, bottom: float, hover: str = "") -> str:
    """A bar; ``hover`` is its SVG ``<title>``, the tooltip a browser shows over it."""
    corners = ((left, top), (right, top), (right, bottom), (left, bottom))
    d = f'M {" L ".join(f"{svg.number(x)} {svg.number(y)}" for x, y in corners)} Z'
    return f'<path d="{d}"><title>{escape(hover)}</title></path>' if hover else f'<path d="{d}"/>'


def _mark(canvas: svg.Canvas, mark: Mark, at: tuple[float, float, float], final: bool) -> None:
    """A stop with its cause beside it (above the row when the robot went on: it took tasks over), or a
    small mark above the bar."""
    x, y, above = at
    if mark.kind is Kind.STOP:
        symbol, colour, _ = FELL if mark.cause in FAILED else STOPPED
        svg.marker(canvas, symbol, x, y, 9, colour, width=1.6)
        canvas.text(x + 5, y + 3, mark.cause, 7, colour=colour, baseline="auto") if final else \
            canvas.text(x + 3, y - 7, mark.cause, 7, colour=colour, baseline="auto")
    else:
        symbol, colour, _ = MARKED[mark.kind]
        svg.marker(canvas, symbol, x, above, 6, colour)


def _robots(canvas: svg.Canvas, team, names, flagged: set[str], robot_colours: dict[str, str], box: svg.Box, y) -> None:
    """The rows' labels, top to bottom in team order, each with the robot's colour beside it."""
    for row, (rid, name) in enumerate(zip(team, names)):
        canvas.rect(box.left - 10, y(row) - 3.2, 6.4, 6.4, fill=robot_colours.get(rid, "#000000"))
        canvas.text(box.left - 14, y(row), name, 8, "end", LATE if rid in flagged else svg.INK)


def _limits(canvas: svg.Canvas, line: Timeline, box: svg.Box, x) -> None:
    """A dashed vertical line per time limit τ, labelled above the chart with its task types."""
    by_limit: dict[float, list[str]] = {}
    for kind, limit in line.limits.items():
        by_limit.setdefault(limit, []).append(kind)
    for limit, kinds in sorted(by_limit.items()):
        canvas.line(x(limit), box.top, x(limit), box.bottom, LATE, 1, stroke_dasharray="3.7,1.6")
        words = f"τ = {limit:g} s: {', '.join(kinds)}"
        anchor = "end" if x(limit) + svg.text_width(words, 7) / 2 > box.right + 12 else "middle"
        canvas.text(x(limit), box.top - 2, words, 7, anchor, LATE, baseline="auto")


def x_max(lines: list[Timeline]) -> float:
    """The time axis every timeline of the page shares: the last clock or time limit, and a margin."""
    return 1.03 * max(0.0, *(line.end for line in lines), *(t for line in lines for t in line.limits.values())) or 1.0


def _legend(line: Timeline, colours: dict[str, str]) -> list[svg.Entry]:
    """Every task type's colour (the same in every chart), then the bars and marks this chart has."""
    late = any(s.late for spans in line.spans.values() for s in spans)
    marks = [m for marks in line.marks.values() for m in marks]
    def patch(fill: str, hatch: str = ""):
        def key(canvas: svg.Canvas, x: float, y: float) -> None:
            canvas.rect(x - 7, y - 3.5, 14, 7, fill=fill, stroke="#cccccc", stroke_width="0.4")
            if hatch:
                canvas.rect(x - 7, y - 3.5, 14, 7, fill=f"url(#hatch-{line.method}-{hatch})")
        return key

    entries = [svg.Entry(f"work: {t}", patch(c)) for t, c in colours.items()]
    entries += [svg.Entry("work done late (after τ)", patch("white", "late"))] * late
    entries += [svg.Entry("travel", patch(TRAVEL)), svg.Entry("detour around an obstacle", patch(TRAVEL, "detour")),
                svg.Entry("idle (stopped, the team still at work)", patch(IDLE))]
    shown = [STOPPED] + [FELL] * any(m.kind is Kind.STOP and m.cause in FAILED for m in marks)
    shown += [MARKED[k] for k in MARKED if any(m.kind is k for m in marks)]
    return entries + [svg.Entry(words, lambda c, x, y, s=s, colour=colour: svg.marker(c, s, x, y, 7, colour, width=1.4))
                      for s, colour, words in shown]
