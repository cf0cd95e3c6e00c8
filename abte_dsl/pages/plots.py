"""The page's plots as inline SVG, so the page scales and prints: each robot's GE curve and the world map,
written directly (:mod:`.svg`), the same text for the same run."""

from __future__ import annotations

import colorsys
import math
from html import escape

from . import svg
from .folder import RunFolder
from .trace import paths

MARKERS = "osD^v<>phP*X"  # one per task type, in the scenario's order
TAB20 = ("#1f77b4", "#aec7e8", "#ff7f0e", "#ffbb78", "#2ca02c", "#98df8a", "#d62728", "#ff9896", "#9467bd", "#c5b0d5",
         "#8c564b", "#c49c94", "#e377c2", "#f7b6d2", "#7f7f7f", "#c7c7c7", "#bcbd22", "#dbdb8d", "#17becf", "#9edae5")


READABLE = 3.0  # the least contrast with white of a robot's colour (WCAG's ratio for graphics: lines, marks)


def robot_colours(team: list[str]) -> dict[str, str]:
    """One colour per robot, stable for a team and distinct for any size: tab20's ten strong colours, then
    its ten light ones, then (past 20 robots) evenly spaced hues; each darkened until it reads on white
    (tab20's light ones, its orange and cyan, and the yellow hues would not)."""
    chosen = hues(len(team)) if len(team) > 20 else [TAB20[2 * i % 20 + (i >= 10)] for i in range(len(team))]
    return dict(zip(team, map(readable, chosen)))


def readable(colour: str) -> str:
    """``colour`` darkened in steps of 10 % until its contrast with white is at least :data:`READABLE`."""
    rgb = [int(colour[i:i + 2], 16) for i in (1, 3, 5)]
    while contrast([c / 255 for c in rgb]) < READABLE:
        rgb = [int(c * 0.9) for c in rgb]
    return "#" + "".join(f"{c:02x}" for c in rgb)


def contrast(rgb: list[float]) -> float:
    """WCAG 2's contrast ratio of the colour (channels in 0..1) with white."""
    linear = [c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in rgb]
    luminance = 0.2126 * linear[0] + 0.7152 * linear[1] + 0.0722 * linear[2]
    return 1.05 / (luminance + 0.05)


def hues(count: int) -> list[str]:
    """``count`` colours evenly spaced around the colour wheel (of ``count + 1``, so the last is not red)."""
    rgb = (colorsys.hsv_to_rgb(i / (count + 1), 1.0, 1.0) for i in range(count))
    return ["#" + "".join(f"{round(255 * c):02x}" for c in colour) for colour in rgb]


def fitness_curve(generations: list[dict], colour: str) -> str:
    """The best fitness and the mean of the valid individuals per generation (lower is better; a log axis
    when every best is positive, as penalties put the mean orders of magnitude above)."""
    x = [int(g["generation"]) for g in generations]
    best, mean = ([float(g[k]) for g in generations] for k in ("best", "mean"))
    log = all(b > 0 for b in best)
    canvas, box = svg.Canvas(302, 170), svg.Box(60, 32, 290, 140)
    gx = svg.Scale(x[0] - 0.5, x[-1] + 0.5, box.left, box.right)
    fy = svg.Scale(*svg.padded(best + mean, log), box.bottom, box.top, log)
    clip = lambda values: [(gx(g), fy(v)) for g, v in zip(x, values) if math.isfinite(v) and (v > 0 or not log)]
    canvas.polyline(clip(mean), colour, stroke_dasharray="5,2.5", stroke_opacity="0.7")
    canvas.polyline(clip(best), colour)
    svg.frame(canvas, box)
    svg.x_axis(canvas, box, gx, [t for t in svg.linear_ticks(x[0], x[-1], True) if t >= x[0]], "generation")
    svg.y_axis(canvas, box, fy, fy.ticks(), "fitness (lower is better)")
    svg.legend(canvas, [svg.Entry("best", _line(colour)), svg.Entry("mean of the valid", _line(colour, "5,2.5"))],
               box.left, box.top - 14, 2)
    return canvas.svg()


POPULATION = (("unique", "distinct trees", None), ("size", "mean tree size (nodes)", "5,2.5"),
              ("cache_hits", "cache hits", "1.5,2"), ("invalids", "invalid individuals", "6,2,1.5,2"))


def population_curve(generations: list[dict], colour: str) -> str:
    """The rest of what evolution.csv holds per generation, on the fitness curve's generation axis: the
    distinct trees, the mean tree size, the cache hits and the invalid individuals, each left out when its
    column is missing or always 0 (no axis for invalids a run never had); empty when none is left."""
    x = [int(g["generation"]) for g in generations]
    shown = [(key, words, dashes, [float(g[key]) for g in generations]) for key, words, dashes in POPULATION
             if all(g.get(key) not in (None, "") for g in generations)]
    shown = [row for row in shown if any(row[3])]
    if not shown:
        return ""
    canvas, box = svg.Canvas(302, 170), svg.Box(60, 46, 290, 140)
    gx = svg.Scale(x[0] - 0.5, x[-1] + 0.5, box.left, box.right)
    cy = svg.Scale(0.0, 1.05 * max(max(values) for *_, values in shown), box.bottom, box.top)
    for _, _, dashes, values in shown:
        canvas.polyline([(gx(g), cy(v)) for g, v in zip(x, values)], colour, stroke_dasharray=dashes)
    svg.frame(canvas, box)
    svg.x_axis(canvas, box, gx, [t for t in svg.linear_ticks(x[0], x[-1], True) if t >= x[0]], "generation")
    svg.y_axis(canvas, box, cy, cy.ticks(), "per generation")
    svg.legend(canvas, [svg.Entry(words, _line(colour, dashes)) for _, words, dashes, _ in shown],
               box.left, box.top - 28, 2)
    return canvas.svg()


def _line(colour: str, dashes: str | None = None):
    return lambda canvas, x, y: canvas.line(x - 7, y, x + 7, y, colour, 1.5, stroke_dasharray=dashes)


def _patch(colour: str, **style):
    return lambda canvas, x, y: canvas.rect(x - 7, y - 3.5, 14, 7, fill=colour, **style)


MAP = 560  # the map's side in px: a 1,400 px page shows it with its legend, at a readable scale


def world_map(folder: RunFolder, colours: dict[str, str], work: dict[str, str] | None = None) -> str:
    """Obstacles, tasks by type (marker shape; filled when accomplished), each robot's path in its colour,
    the start a gold star; the legend at the right. ``work`` is each task's hover text (who worked on it,
    when, with what energy: :func:`task_hovers`)."""
    scenario, states = folder.scenario, _task_states(folder)
    world = scenario["world"]
    unit = min(MAP / (world["width"] + 4), MAP / (world["height"] + 4))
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
        entries += _tasks(canvas, scenario, kind, MARKERS[i % len(MARKERS)], states, (wx, wy), work or {})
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


def _tasks(canvas, scenario: dict, kind: dict, shape: str, states: dict[str, str], scales,
           work: dict[str, str]) -> list[svg.Entry]:
    """One task type's tasks as markers, filled black when done in time, each with its hover (its SVG
    ``<title>``); their legend entries."""
    entries, (wx, wy) = [], scales
    tasks = [t for t in scenario["tasks"] if t["type"]["name"] == kind["name"]]
    for done, fill, words in ((True, "black", "done in time"), (False, "white", "not done in time")):
        chosen = [t for t in tasks if (states.get(t["id"]) == "accomplished") == done]
        for t in chosen:
            mark = svg.Canvas(0, 0)
            svg.marker(mark, shape, wx(t["x"]), wy(t["y"]), 7, fill, "black")
            hover = f"task {t['id']} ({kind['name']}) at ({t['x']}, {t['y']}): {work.get(t['id'], 'not worked on')}"
            canvas.add("g", f"<title>{escape(hover)}</title>" + "".join(mark.parts), class_="task")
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
