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

from ..world.events import Kind
from .folder import RunFolder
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
    for e in events(folder):
        if e.kind in SPANS and e.time > clock[e.robot]:
            spans[e.robot].append(Span(e.robot, SPANS[e.kind], clock[e.robot], e.time, e.task,
                                       types.get(e.task, "") if e.kind in (Kind.ACCOMPLISH, Kind.LATE) else "",
                                       e.kind is Kind.LATE))
        clock[e.robot] = max(clock[e.robot], e.time)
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


def type_colours(types: tuple[str, ...]) -> dict[str, str]:
    """One colour per task type, in the scenario's order: Dark2's eight (not the robots' tab20), then
    evenly spaced hues."""
    from matplotlib import colormaps, colors

    if len(types) > 8:
        hues = colormaps["hsv"].resampled(len(types) + 1)
        return {t: colors.to_hex(hues(i)) for i, t in enumerate(types)}
    return {t: colors.to_hex(c) for t, c in zip(types, colormaps["Dark2"].colors)}


def gantt(line: Timeline, x_max: float, flagged: set[str], robot_colours: dict[str, str]) -> str:
    """``line`` as an SVG Gantt chart up to ``x_max`` seconds: a row per robot (flagged ones in red), each
    kind of bar one group whose id names the method, robot and kind (``gantt-abte-R1-1-work-Search``)."""
    from matplotlib.transforms import offset_copy

    from .plots import _pyplot, _svg

    plt = _pyplot()
    colours = type_colours(line.types)
    with plt.rc_context({"svg.fonttype": "none", "hatch.linewidth": 0.8}):  # text stays text: smaller, findable
        fig, ax = plt.subplots(figsize=(11, 0.6 + 0.3 * len(line.team)))
        for row, rid in enumerate(line.team):
            _row(ax, line, rid, row, _styles(colours))
        _limits(ax, line)
        _robots(ax, line.team, flagged, robot_colours)
        ax.set_xlim(0, x_max)
        ax.set_xlabel("simulated time (s)")
        ax.grid(axis="x", color="#eeeeee")
        ax.set_axisbelow(True)
        below = offset_copy(ax.transAxes, fig, y=-28, units="points")  # under the axis label, whatever the rows
        ax.legend(handles=_legend(line, colours), fontsize=7, loc="upper center", bbox_to_anchor=(0.5, 0),
                  bbox_transform=below, ncol=5, frameon=False)
        return _svg(fig)


def _styles(colours: dict[str, str]) -> list[tuple[str, str, bool, dict]]:
    """Each kind of bar (activity, task type, late) and how it is drawn."""
    styles = [("travel", "", False, dict(facecolor=TRAVEL)),
              ("detour", "", False, dict(facecolor=TRAVEL, hatch="////", hatchcolor="white")),
              ("idle", "", False, dict(facecolor=IDLE))]
    return styles + [("work", t, late, dict(facecolor=c, **(dict(hatch="xxx", hatchcolor=LATE) if late else {})))
                     for t, c in colours.items() for late in (False, True)]


def _row(ax, line: Timeline, rid: str, row: int, styles: list[tuple[str, str, bool, dict]]) -> None:
    """One robot's bars, one collection per kind of bar, then its marks."""
    for activity, kind, late, style in styles:
        spans = line.bars(rid, activity, kind, late)
        if spans:
            height = 0.2 if activity == "idle" else 0.6
            gid = "-".join(filter(None, ("gantt", line.method, rid, activity, "late" if late else "", kind)))
            ax.broken_barh([(s.start, s.end - s.start) for s in spans], (row - height / 2, height),
                           linewidth=0.6, edgecolor="white", gid=gid, **style)
    stops = [m for m in line.marks[rid] if m.kind is Kind.STOP]
    for mark in line.marks[rid]:
        _mark(ax, mark, row, final=mark is stops[-1])


def _mark(ax, mark: Mark, row: int, final: bool) -> None:
    """A stop with its cause beside it (above the row when the robot went on: it took tasks over), or a
    small mark above the bar."""
    if mark.kind is Kind.STOP:
        symbol, colour, _ = FELL if mark.cause in FAILED else STOPPED
        ax.plot([mark.time], [row], marker=symbol, color=colour, markersize=9, markeredgewidth=1.6, zorder=4)
        ax.annotate(mark.cause, (mark.time, row), xytext=(5, -3) if final else (3, 7), textcoords="offset points",
                    fontsize=7, color=colour)
    else:
        symbol, colour, _ = MARKED[mark.kind]
        ax.plot([mark.time], [row - 0.3], marker=symbol, color=colour, markersize=6, zorder=4, linestyle="none")


def _robots(ax, team: tuple[str, ...], flagged: set[str], robot_colours: dict[str, str]) -> None:
    """The rows' labels, top to bottom in team order, each with the robot's colour beside it."""
    from matplotlib.transforms import blended_transform_factory

    ax.set_yticks(range(len(team)), [f"{r} (fell short)" if r in flagged else r for r in team])
    for label, rid in zip(ax.get_yticklabels(), team):
        label.set_color(LATE if rid in flagged else "#222222")
    ax.tick_params(axis="y", pad=9)
    ax.scatter([-0.008] * len(team), range(len(team)), marker="s", s=40, clip_on=False, zorder=5,
               transform=blended_transform_factory(ax.transAxes, ax.transData),
               c=[robot_colours.get(r, "#000000") for r in team])
    ax.set_ylim(len(team) - 0.4, -0.6)


def _limits(ax, line: Timeline) -> None:
    """A dashed vertical line per time limit τ, labelled above the chart with its task types."""
    by_limit: dict[float, list[str]] = {}
    for kind, limit in line.limits.items():
        by_limit.setdefault(limit, []).append(kind)
    for limit, kinds in sorted(by_limit.items()):
        ax.axvline(limit, color=LATE, linestyle="--", linewidth=1, zorder=3)
        ax.annotate(f"τ = {limit:g} s: {', '.join(kinds)}", (limit, 1), xycoords=("data", "axes fraction"),
                    xytext=(0, 2), textcoords="offset points", fontsize=7, color=LATE, ha="center", va="bottom")


def x_max(lines: list[Timeline]) -> float:
    """The time axis every timeline of the page shares: the last clock or time limit, and a margin."""
    return 1.03 * max(0.0, *(line.end for line in lines), *(t for line in lines for t in line.limits.values())) or 1.0


def _legend(line: Timeline, colours: dict[str, str]) -> list:
    """Every task type's colour (the same in every chart), then the bars and marks this chart has."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    late = any(s.late for spans in line.spans.values() for s in spans)
    marks = [m for marks in line.marks.values() for m in marks]
    handles = [Patch(facecolor=c, label=f"work: {t}") for t, c in colours.items()]
    handles += [Patch(facecolor="white", hatch="xxx", hatchcolor=LATE, label="work done late (after τ)")] * late
    handles += [Patch(facecolor=TRAVEL, label="travel"),
                Patch(facecolor=TRAVEL, hatch="////", hatchcolor="white", label="detour around an obstacle"),
                Patch(facecolor=IDLE, label="idle (stopped, the team still at work)")]
    shown = [STOPPED] + [FELL] * any(m.kind is Kind.STOP and m.cause in FAILED for m in marks)
    shown += [MARKED[k] for k in MARKED if any(m.kind is k for m in marks)]
    return handles + [Line2D([], [], marker=s, color=c, linestyle="none", label=label) for s, c, label in shown]
