"""The page's plots, drawn by matplotlib as inline SVG so the page scales and prints: each robot's GE
curve and the world map. SVG text is stable for the same input (fixed hash salt, no date)."""

from __future__ import annotations

import io

from .folder import RunFolder
from .trace import paths

MARKERS = "osD^v<>phP*X"  # one per task type, in the scenario's order


def robot_colours(team: list[str]) -> dict[str, str]:
    """One colour per robot, stable for a team and distinct for any size: tab20's ten strong colours, then
    its ten light ones, then (past 20 robots) evenly spaced hues."""
    from matplotlib import colormaps, colors

    if len(team) > 20:
        hues = colormaps["hsv"].resampled(len(team) + 1)
        return {rid: colors.to_hex(hues(i)) for i, rid in enumerate(team)}
    tab20 = colormaps["tab20"].colors
    return {rid: colors.to_hex(tab20[2 * i % 20 + (i >= 10)]) for i, rid in enumerate(team)}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.hashsalt"] = "abte"
    return plt


def _svg(fig, tight: bool = True) -> str:
    """The figure as SVG text; ``tight`` crops it to what is drawn (a second drawing pass: a figure laid out
    by hand skips it)."""
    buf = io.StringIO()
    fig.savefig(buf, format="svg", bbox_inches="tight" if tight else None, metadata={"Date": None})
    _pyplot().close(fig)
    text = buf.getvalue()
    return text[text.index("<svg"):]


def fitness_curve(generations: list[dict], colour: str) -> str:
    """Best and mean fitness per generation (lower is better), and the invalid individuals on a second axis.

    A page draws one per robot, so this one is laid out by hand (no cropping pass) and its log axis has
    plain labels at 1, 2 and 5 of each decade: mathtext labels and minor ticks cost more than the rest
    of the drawing."""
    from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullLocator

    plt = _pyplot()
    x = [int(g["generation"]) for g in generations]
    fig = plt.figure(figsize=(4.2, 2.6))
    ax = fig.add_axes((0.2, 0.17, 0.62, 0.66))
    ax.plot(x, [float(g["best"]) for g in generations], color=colour, label="best")
    ax.plot(x, [float(g["mean"]) for g in generations], color=colour, linestyle="--", alpha=0.7, label="mean (valid)")
    ax.set_xlabel("generation", fontsize=8)
    ax.set_ylabel("fitness (lower is better)", fontsize=8)
    if all(float(g["best"]) > 0 for g in generations):  # penalties put the mean orders of magnitude above
        ax.set_yscale("log")
        ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        ax.yaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
        ax.yaxis.set_minor_locator(NullLocator())
    invalid = ax.twinx()
    edges = [x[0] - 0.5, *(g + 0.5 for g in x)]  # one filled step per generation: one artist, not a bar each
    invalid.stairs([int(g["invalids"]) for g in generations], edges, fill=True, color="#bbbbbb", alpha=0.5,
                   label="invalids")
    invalid.set_ylabel("invalid individuals", fontsize=8)
    invalid.set_ylim(bottom=0, top=max(1, *(int(g["invalids"]) for g in generations)) * 1.05)
    invalid.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_zorder(invalid.get_zorder() + 1)
    ax.patch.set_visible(False)
    handles = ax.get_legend_handles_labels()[0] + invalid.get_legend_handles_labels()[0]
    ax.legend(handles=handles, fontsize=7, loc="lower left", bbox_to_anchor=(0, 1.0), ncol=3, frameon=False)
    ax.tick_params(labelsize=7)
    invalid.tick_params(labelsize=7)
    return _svg(fig, tight=False)


def world_map(folder: RunFolder, colours: dict[str, str]) -> str:
    """Obstacles, tasks by type (marker shape; filled when accomplished), each robot's path in its colour."""
    from matplotlib.patches import Rectangle

    plt = _pyplot()
    scenario, states = folder.scenario, _task_states(folder)
    world = scenario["world"]
    fig, ax = plt.subplots(figsize=(7, 6))
    for o in world["obstacles"]:
        ax.add_patch(Rectangle((o["x_min"], o["y_min"]), o["x_max"] - o["x_min"], o["y_max"] - o["y_min"],
                               color="#888888", alpha=0.5, label="obstacle" if o is world["obstacles"][0] else None))
    for robot, way in paths(folder).items():
        xs, ys = _manhattan(way)
        ax.plot(xs, ys, linewidth=1.1, alpha=0.85, color=colours[robot], label=robot)
    for i, kind in enumerate(scenario["task_types"]):
        tasks = [t for t in scenario["tasks"] if t["type"]["name"] == kind["name"]]
        for done in (True, False):
            chosen = [t for t in tasks if (states.get(t["id"]) == "accomplished") == done]
            ax.scatter([t["x"] for t in chosen], [t["y"] for t in chosen], marker=MARKERS[i % len(MARKERS)], s=36,
                       facecolors="black" if done else "white", edgecolors="black", zorder=4,
                       label=f"{kind['name']} ({'done in time' if done else 'not done in time'})" if chosen else None)
    ax.scatter(*world["start"], marker="*", s=160, color="gold", edgecolors="black", label="start", zorder=5)
    ax.set_xlim(-2, world["width"] + 2)
    ax.set_ylim(-2, world["height"] + 2)
    ax.set_aspect("equal")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), ncol=1 if len(colours) <= 16 else 2)
    return _svg(fig)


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
