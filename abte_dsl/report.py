"""A run's output folder, written as a whole or not at all.

Everything is first written into a hidden staging folder beside the target, which then replaces the target
(:class:`abte_dsl.atomic.OutputFolder`): an interrupted or failed run leaves the previous output untouched and
no half files, and a folder abte did not write is never replaced (see docs/limits.md).

    robots/<id>.xml   the final BT.CPP v4 tree (command tree + evolved slot, with TreeNodesModel)
    robots/<id>.svg   its drawing, and robots/<id>.png (robots/<id>.dot where graphviz is missing)
    allocation.json   who won what, every bid
    metrics.json      SPEC's metrics, per-robot outcomes, GE fitness per robot
    trace.csv         time, robot, node, status, event, and the events' fields (kind, task, x, y, …)
    evolution.csv     per robot, per generation
    report.html       the allocation, a map of the world, each robot's tree, the metrics
    .abte-output      the marker that lets a later run replace this folder
"""

from __future__ import annotations

import csv
import html
import io
import json
import os
import shutil
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, astuple, fields
from pathlib import Path

from . import atomic
from .bt import render
from .bt import xml as btxml
from .bt.nodes import Palette
from .bt.splice import SLOT
from .ge.evolution import GenerationStats
from .pipeline import RunResult
from .world.events import WAYPOINTS
from .world.simulate import trace_csv


def write_run(result: RunResult, out: str | Path | atomic.OutputFolder, command: btxml.Document, palette: Palette,
              images: bool = True) -> Path:
    """Write the whole output folder ``out`` atomically (staging folder, then one swap); ``out`` may be an
    :class:`~abte_dsl.atomic.OutputFolder` checked before the run started."""
    folder = out if isinstance(out, atomic.OutputFolder) else atomic.OutputFolder(out)
    with folder as staging:
        write_files(result, staging, command, palette, images)
    return Path(folder.given)


def write_files(result: RunResult, folder: Path, command: btxml.Document, palette: Palette, images: bool = True) -> None:
    """Every file of the output folder, into ``folder`` (a staging folder: see :func:`write_run`)."""
    robots = folder / "robots"
    robots.mkdir(parents=True)
    docs = {robot.id: result.trees.get(robot.id, command) for robot in result.scenario.robots}
    for rid, doc in docs.items():
        atomic.child(robots, rid, ".xml").write_text(btxml.to_xml(doc, palette))
    drawings = draw_all(docs, robots, palette) if images else {}
    (folder / "allocation.json").write_text(json.dumps(result.allocation.to_json(), indent=2) + "\n")
    (folder / "metrics.json").write_text(json.dumps(metrics_json(result), indent=2) + "\n")
    (folder / "trace.csv").write_text(trace_csv(result.simulation.trace))
    (folder / "evolution.csv").write_text(evolution_csv(result))
    (folder / "report.html").write_text(report_html(result, drawings))


def draw_all(docs: dict[str, btxml.Document], folder: Path, palette: Palette) -> dict[str, str]:
    """Each robot's SVG and PNG (without graphviz, the DOT source, which any graphviz renders later); the
    SVG text by robot. Every drawing is one ``dot`` process, so they run side by side in threads; on an
    interrupt the drawings not started are cancelled and the running ones awaited, so none is written
    after the folder is discarded."""
    suffixes = (".svg", ".png") if shutil.which("dot") else (".dot",)
    jobs = [(doc, atomic.child(folder, rid, suffix)) for rid, doc in docs.items() for suffix in suffixes]
    pool = ThreadPoolExecutor(min(len(jobs), os.cpu_count() or 1) or 1)
    try:
        list(pool.map(lambda job: render.render(*job, palette), jobs))
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    return {rid: atomic.child(folder, rid, ".svg").read_text() for rid in docs} if ".svg" in suffixes else {}


def metrics_json(result: RunResult) -> dict:
    sim = result.simulation
    return {**sim.metrics.as_dict(),
            "scenario": result.scenario.name,
            "seed": result.scenario.evolution.seed,
            "robots": [asdict(r) for r in sim.robots],
            "unallocated": [t.id for t in result.allocation.unallocated],
            "fitness": {rid: e.fitness for rid, e in sorted(result.evolved.items())}}


def evolution_csv(result: RunResult) -> str:
    """Per evolved tree (each robot in team order, or the team's one tree for geese), per generation."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["robot", *(f.name for f in fields(GenerationStats))])
    team = [r.id for r in result.scenario.robots]
    for who in sorted(result.evolved, key=lambda k: team.index(k) if k in team else len(team)):
        for record in result.evolved[who].history:
            writer.writerow([who, *astuple(record)])
    return out.getvalue()


# ---------------------------------------------------------------------------------------------- report

def paths(result: RunResult) -> dict[str, list[tuple[int, int]]]:
    """Each robot's way points, read from the trace's events: blocked points, detour ends and executed tasks.

    Moves between them follow the Manhattan route (x first), so the drawing is schematic between points."""
    points = {r.id: [(r.x, r.y)] for r in result.scenario.robots}
    for event in result.simulation.events():
        if event.kind in WAYPOINTS:
            points[event.robot].append((event.x, event.y))
    return points


def world_map(result: RunResult) -> str:
    """An SVG map: obstacles, tasks by type (filled when accomplished), each robot's path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    plt.rcParams["svg.hashsalt"] = "abte"
    scenario, state = result.scenario, dict(result.simulation.tasks)
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    for o in scenario.world.obstacles:
        ax.add_patch(Rectangle((o.x_min, o.y_min), o.x_max - o.x_min, o.y_max - o.y_min, color="#888888", alpha=0.6))
    markers = "osD^v<>p"
    for i, kind in enumerate(scenario.task_types):
        tasks = [t for t in scenario.tasks if t.type.name == kind.name]
        for done in (True, False):
            chosen = [t for t in tasks if (state.get(t.id) == "accomplished") == done]
            ax.scatter([t.x for t in chosen], [t.y for t in chosen], marker=markers[i % len(markers)], s=40,
                       facecolors=f"C{i}" if done else "none", edgecolors=f"C{i}",
                       label=f"{kind.name} ({'done' if done else 'not done'})")
    for k, (robot, way) in enumerate(paths(result).items()):
        xs, ys = _manhattan(way)
        ax.plot(xs, ys, linewidth=0.8, alpha=0.7, color=f"C{k % 10}")
    ax.scatter(*scenario.world.start, marker="*", s=150, color="black", label="start", zorder=5)
    ax.set_xlim(-2, scenario.world.width + 2)
    ax.set_ylim(-2, scenario.world.height + 2)
    ax.set_aspect("equal")
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    buf = io.StringIO()
    fig.savefig(buf, format="svg", bbox_inches="tight", metadata={"Date": None})
    plt.close(fig)
    return buf.getvalue()


def _manhattan(way: list[tuple[int, int]]) -> tuple[list[int], list[int]]:
    xs, ys = [way[0][0]], [way[0][1]]
    for x, y in way[1:]:
        xs += [x, x]
        ys += [ys[-1], y]
    return xs, ys


def report_html(result: RunResult, drawings: dict[str, str]) -> str:
    """One self-contained page (inline SVG), readable without a server."""
    esc = html.escape
    state, outcome = dict(result.simulation.tasks), {r.id: r for r in result.simulation.robots}

    def row(a) -> str:
        done = sum(state.get(t.id) == "accomplished" for t in a.tasks)
        fitness = f"{result.evolved[a.robot].fitness:.1f}" if a.robot in result.evolved else ""
        return (f"<tr><td>{esc(a.robot)}</td><td>{esc(a.type)}</td><td>{len(a.tasks)}</td>"
                f"<td>{esc(' '.join(t.id for t in a.tasks))}</td><td>{fitness}</td><td>{done}</td>"
                f"<td>{esc(outcome[a.robot].stop) if a.robot in outcome else ''}</td></tr>")

    rows = "".join(row(a) for a in result.allocation.assignments)
    metrics = "".join(f"<tr><th>{esc(k)}</th><td>{v:.2f}</td></tr>" if isinstance(v, float) else
                      f"<tr><th>{esc(k)}</th><td>{v}</td></tr>" for k, v in result.simulation.metrics.as_dict().items())
    unallocated = ", ".join(t.id for t in result.allocation.unallocated) or "none"
    trees = "".join(f"<h3>{esc(rid)}</h3><div class='tree'>{_inline(svg)}</div>" for rid, svg in drawings.items())
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>ABTE run: {esc(result.scenario.name)}</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:1200px}}table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:2px 8px;text-align:left}}.tree{{overflow-x:auto}}
.tree svg{{max-width:100%;height:auto}}</style></head><body>
<h1>ABTE run: {esc(result.scenario.name)}</h1>
<p>{len(result.scenario.robots)} robots, {len(result.scenario.tasks)} tasks, seed {result.scenario.evolution.seed};
the evolved part of each tree is the dashed cluster ({SLOT}).</p>
<h2>Metrics</h2><table>{metrics}</table>
<h2>Allocation</h2><table><tr><th>robot</th><th>type</th><th>tasks</th><th>in execution order</th>
<th>GE fitness</th><th>accomplished in time</th><th>stopped</th></tr>{rows}</table><p>Unallocated: {esc(unallocated)}</p>
<h2>World</h2><div>{_inline(world_map(result))}</div>
<h2>Trees</h2>{trees}
</body></html>
"""


def _inline(svg: str) -> str:
    """An SVG document without its XML prolog, ready to sit inside HTML."""
    return svg[svg.index("<svg"):]
