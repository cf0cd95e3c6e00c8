"""The page's plots as inline SVG, so the page scales and prints: each robot's GE curve and the world map,
written directly (:mod:`.svg`), the same text for the same run."""

from __future__ import annotations

import colorsys
import math

from . import svg
from .folder import RunFolder
from .trace import paths

MARKERS = "osD^v<>phP*X"  # one per task type, in the scenario's order
TAB20 = ("#1f77b4", "#aec7e8", "#ff7f0e", "#ffbb78", "#2ca02c", "#98df8a", "#d62728", "#ff9896", "#9467bd", "#c5b0d5",
         "#8c564b", "#c49c94", "#e377c2", "#f7b6d2", "#7f7f7f", "#c7c7c7", "#bcbd22", "#dbdb8d", "#17becf", "#9edae5")


def robot_colours(team: list[str]) -> dict[str, str]:
    """One colour per robot, stable for a team and distinct for any size: tab20's ten strong colours, then
    its ten light ones, then (past 20 robots) evenly spaced hues."""
    if len(team) > 20:
        return dict(zip(team, hues(len(team))))
    return {rid: TAB20[2 * i % 20 + (i >= 10)] for i, rid in enumerate(team)}


def hues(count: int) -> list[str]:
    """``count`` colours evenly spaced around the colour wheel (of ``count + 1``, so the last is not red)."""
    rgb = (colorsys.hsv_to_rgb(i / (count + 1), 1.0, 1.0) for i in range(count))
    return ["#" + "".join(f"{round(255 * c):02x}" for c in colour) for colour in rgb]


def fitness_curve(generations: list[dict], colour: str) -> str:
    """Best and mean fitness per generation (lower is better; a log axis when every best is positive, as
    penalties put the mean orders of magnitude above), and the invalid individuals, grey, on a second axis."""
    x = [int(g["generation"]) for g in generations]
    best, mean = ([float(g[k]) for g in generations] for k in ("best", "mean"))
    invalids = [int(g["invalids"]) for g in generations]
    log = all(b > 0 for b in best)
    canvas, box = svg.Canvas(302, 187), svg.Box(60, 32, 248, 155)
    gx = svg.Scale(x[0] - 0.5, x[-1] + 0.5, box.left, box.right)
    fy = svg.Scale(*svg.padded(best + mean, log), box.bottom, box.top, log)
    iy = svg.Scale(0.0, max(1, *invalids) * 1.05, box.bottom, box.top)
    edges = [x[0] - 0.5, *(g + 0.5 for g in x)]
    steps = [(gx(edges[0]), iy(0))] + [(gx(e), iy(n)) for i, n in enumerate(invalids) for e in edges[i:i + 2]]
    canvas.add("polygon", points=svg.points([*steps, (gx(edges[-1]), iy(0))]), fill="#bbbbbb", fill_opacity="0.5")
    clip = lambda values: [(gx(g), fy(v)) for g, v in zip(x, values) if math.isfinite(v) and (v > 0 or not log)]
    canvas.polyline(clip(mean), colour, stroke_dasharray="5,2.5", stroke_opacity="0.7")
    canvas.polyline(clip(best), colour)
    svg.frame(canvas, box)
    svg.x_axis(canvas, box, gx, [t for t in svg.linear_ticks(x[0], x[-1], True) if t >= x[0]], "generation")
    svg.y_axis(canvas, box, fy, fy.ticks(), "fitness (lower is better)")
    svg.y_axis(canvas, box, iy, iy.ticks(integer=True), "invalid individuals", right=True)
    svg.legend(canvas, [svg.Entry("best", _line(colour)), svg.Entry("mean (valid)", _line(colour, "5,2.5")),
                        svg.Entry("invalids", _patch("#bbbbbb", opacity="0.5"))], box.left, box.top - 14, 3)
    return canvas.svg()


def _line(colour: str, dashes: str | None = None):
    return lambda canvas, x, y: canvas.line(x - 7, y, x + 7, y, colour, 1.5, stroke_dasharray=dashes)


def _patch(colour: str, **style):
    return lambda canvas, x, y: canvas.rect(x - 7, y - 3.5, 14, 7, fill=colour, **style)


def world_map(folder: RunFolder, colours: dict[str, str]) -> str:
    """Obstacles, tasks by type (marker shape; filled when accomplished), each robot's path in its colour,
    the start a gold star; the legend at the right."""
    scenario, states = folder.scenario, _task_states(folder)
    world = scenario["world"]
    unit = min(400 / (world["width"] + 4), 400 / (world["height"] + 4))
    box = svg.Box(34, 10, 34 + unit * (world["width"] + 4), 10 + unit * (world["height"] + 4))
    wx = svg.Scale(-2, world["width"] + 2, box.left, box.right)
    wy = svg.Scale(-2, world["height"] + 2, box.bottom, box.top)
    entries = []
    canvas = svg.Canvas(0, 0)
    for o in world["obstacles"]:
        canvas.rect(wx(o["x_min"]), wy(o["y_max"]), wx(o["x_max"]) - wx(o["x_min"]), wy(o["y_min"]) - wy(o["y_max"]),
                    fill="#888888", fill_opacity="0.5")
    if world["obstacles"]:
        entries.append(svg.Entry("obstacle", _patch("#888888", fill_opacity="0.5")))
    for robot, way in paths(folder).items():
        canvas.polyline([(wx(x), wy(y)) for x, y in zip(*_manhattan(way))], colours[robot], 1.1, stroke_opacity="0.85")
        entries.append(svg.Entry(robot, _line(colours[robot])))
    for i, kind in enumerate(scenario["task_types"]):
        entries += _tasks(canvas, scenario, kind, MARKERS[i % len(MARKERS)], states, wx, wy)
    sx, sy = world["start"]
    svg.marker(canvas, "*", wx(sx), wy(sy), 13, "gold", "black")
    entries.append(svg.Entry("start", lambda c, x, y: svg.marker(c, "*", x, y, 9, "gold", "black")))
    svg.frame(canvas, box)
    svg.x_axis(canvas, box, wx, svg.linear_ticks(-2, world["width"] + 2, True), "")
    svg.y_axis(canvas, box, wy, svg.linear_ticks(-2, world["height"] + 2, True), "")
    columns = 1 if len(colours) <= 16 else 2
    height = svg.legend(canvas, entries, box.right + 12, box.top, columns)
    canvas.width = box.right + 20 + svg.legend_width(entries, columns)
    canvas.height = max(box.bottom + 24, box.top + height + 10)
    return canvas.svg()


def _tasks(canvas, scenario: dict, kind: dict, shape: str, states: dict[str, str], wx, wy) -> list[svg.Entry]:
    """One task type's tasks as markers, filled black when done in time; their legend entries."""
    entries = []
    tasks = [t for t in scenario["tasks"] if t["type"]["name"] == kind["name"]]
    for done, fill, words in ((True, "black", "done in time"), (False, "white", "not done in time")):
        chosen = [t for t in tasks if (states.get(t["id"]) == "accomplished") == done]
        for t in chosen:
            svg.marker(canvas, shape, wx(t["x"]), wy(t["y"]), 7, fill, "black")
        if chosen:
            entries.append(svg.Entry(f"{kind['name']} ({words})",
                                     lambda c, x, y, fill=fill: svg.marker(c, shape, x, y, 7, fill, "black")))
    return entries


def _task_states(folder: RunFolder) -> dict[str, str]:
    from .trace import robot_tasks

    states = {}
    for tasks in robot_tasks(folder).values():
        states |= {t: "accomplished" for t in tasks.in_time} | {t: "timed_out" for t in tasks.late}
    return states


def _manhattan(way: list[tuple[int, int]]) -> tuple[list[int], list[int]]:
    xs, ys = [way[0][0]], [way[0][1]]
    for x, y in way[1:]:
        xs += [x, x]
        ys += [ys[-1], y]
    return xs, ys
