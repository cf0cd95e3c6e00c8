"""``report.html``: one self-contained page (inline SVG and CSS, no script, no server) drawn from a run
folder's files alone, so :func:`report_html` of the same folder is the same page, and ``abte report DIR``
gives an old run the current one.

Top to bottom: the headline (the metrics, beside the baselines' in ``compare/``), a sentence for a method
that executed nothing, the robots that failed, the team's timeline and the world map (one each per
method; hovering over a bar or a task shows its task, type, start, end and energy), the command layer
once, then one card per robot: its tasks and how each ended, why it stopped, its GE curve and its evolved
subtree. What was run (settings, versions, timings, every file of the folder) comes last, folded.

It reads files, not results, so it may import only :mod:`abte_dsl.bt` (to read and draw the trees),
:mod:`abte_dsl.world.events` (the trace's records) and :mod:`abte_dsl.errors`; :mod:`abte_dsl.report`
and the command line import it.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from html import escape
from pathlib import Path

from . import plots, timeline, trees
from .folder import RunFolder, files, read_folder
from .metrics import METRICS, value
from .trace import STOPS, RobotTasks, failed, fell_short, robot_tasks, typed

__all__ = ["METRICS", "RunFolder", "read_folder", "report_html", "value"]

CARDS = 48  # robots on a page one card each (tree and curve drawn); a larger team gets one table row each

STYLE = """body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:1200px;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.4em 0}td,th{border:1px solid #ccc;padding:2px 8px;text-align:left;
vertical-align:top}td.n{text-align:right;font-variant-numeric:tabular-nums}h2{border-bottom:1px solid #ddd;
margin-top:1.6em}.settings{display:flex;flex-wrap:wrap;gap:1.5em}.flag{background:#fde8e8;border:1px solid
#e0a0a0;padding:.5em 1em}.ok{background:#e8f5e8;border:1px solid #a0d0a0;padding:.5em 1em}.robot{border:1px
solid #ccc;border-radius:6px;padding:.2em 1em 1em;margin:1em 0}.robot.failed{border-color:#d04040;
border-width:2px}.cols{display:flex;flex-wrap:wrap;gap:1em;align-items:flex-start}.tree{overflow-x:auto;
max-width:100%}.fit svg{max-width:100%}.swatch{display:inline-block;width:1em;height:1em;border-radius:2px;vertical-align:-2px}
ul.files{columns:3;font-family:monospace;font-size:90%}svg{height:auto}"""


def report_html(path: str | Path, also: Iterable[str] = ()) -> str:
    """The page for the run folder at ``path``; ``also`` names files still being written into it (the
    drawings of :func:`abte_dsl.report.write_files`), which its list of files holds as well. The trees'
    drawings run in ``dot`` processes while the rest of the page is built."""
    folder = read_folder(path)
    tasks, colours = robot_tasks(folder), plots.robot_colours(folder.team)
    title = f"ABTE run: {folder.metrics['scenario']} ({folder.method})"
    pool = ThreadPoolExecutor(1)  # dot, while this thread builds the rest
    try:
        drawn = tree_drawings(folder, pool)
        body = [f"<h1>{escape(title)}</h1>", header(folder), metrics(folder), executed_nothing(folder),
                flags(folder, tasks), gantt(folder, colours), world(folder, colours), command(folder, drawn),
                robots(folder, tasks, colours, drawn), run_settings(folder, also)]
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{escape(title)}</title>'
            f"<style>{STYLE}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")


def table(rows, head=()) -> str:
    """Rows of already-escaped cells; a cell starting with a digit or sign is right-aligned."""
    cell = lambda c: f'<td class="n">{c}</td>' if c[:1].isdigit() or c[:1] in "+-" else f"<td>{c}</td>"
    top = "<tr>" + "".join(f"<th>{h}</th>" for h in head) + "</tr>" if head else ""
    return "<table>" + top + "".join("<tr>" + "".join(map(cell, r)) + "</tr>" for r in rows) + "</table>"


# ---------------------------------------------------------------------------------------------- header

def header(folder: RunFolder) -> str:
    """The line under the title: team, tasks, seed, method; a folder without run.json says what it lacks."""
    lines = [f"<p>{len(folder.team)} robots, {folder.metrics['tasks_total']} tasks, seed {folder.metrics['seed']}, "
             f"method <b>{escape(folder.method)}</b>.</p>"]
    if not folder.run:
        lines.append("<p class='flag'>This folder has no run.json (made before it existed): its settings, "
                     "versions and map are not recorded; rerun to get them.</p>")
    return "\n".join(lines)


def run_settings(folder: RunFolder, also: Iterable[str] = ()) -> str:
    """The page's end, folded: the settings, versions, time per stage and every file of the folder."""
    scenario = folder.scenario
    blocks = [f"<div><h3>{name}</h3>{table(rows)}</div>" for name, rows in settings(folder).items()] if scenario else []
    if folder.run.get("versions"):
        blocks.append(f"<div><h3>Versions</h3>{table((escape(k), escape(v)) for k, v in folder.run['versions'].items())}</div>")
    if folder.timings:
        blocks.append("<div><h3>Time per stage</h3>" + table(
            [(escape(k), f"{v:.2f} s") for k, v in folder.timings.items()]
            + [("total", f"{sum(folder.timings.values()):.2f} s")]) + "</div>")
    links = "".join(f'<li><a href="{escape(f)}">{escape(f)}</a></li>' for f in sorted({*files(folder), *also})
                    if f != "report.html")
    return ("<h2>Settings</h2><details id='settings'><summary>Settings, versions and time per stage</summary>"
            f"<div class='settings'>{''.join(blocks)}</div></details>"
            f"<details><summary>Files of this run</summary><ul class='files'>{links}</ul></details>")


def settings(folder: RunFolder) -> dict[str, list[tuple[str, str]]]:
    """The run's settings in three tables: the run, its GE, its fitness and stopping rules."""
    scenario, options = folder.scenario, folder.run.get("options") or {}
    evolution = scenario["evolution"]
    simulation = options.get("simulation") or {}
    run = [("scenario", scenario["path"]), ("seed", evolution["seed"]),
           ("auction order", options.get("order") or scenario["auction"]["order"]), ("grammar", scenario["grammar"]),
           ("runtime", simulation.get("runtime", "ours")), ("workers", options.get("workers", 1))]
    run += [("fault", f"{robot} at {at}") for robot, at in simulation.get("failures", ())]
    words = lambda d, skip=(): [(k.replace("_", " "), v) for k, v in d.items() if k not in skip]
    tables = {"Run": run, "Grammatical evolution": words(evolution, ("seed",)),
              "Fitness and stopping": words(scenario["fitness"]) + words(scenario["simulation"])}
    return {name: [(escape(k), escape(str(v))) for k, v in rows] for name, rows in tables.items()}


# ---------------------------------------------------------------------------------------------- results

def ended(outcome: dict, tasks: RobotTasks) -> str:
    return (f"{len(tasks.in_time)} of {len(tasks.won)} tasks done in time, {len(tasks.late)} late, "
            f"{len(tasks.not_done)} not done; stopped: {STOPS.get(outcome['stop'], outcome['stop'])}")


def flags(folder: RunFolder, tasks: dict[str, RobotTasks]) -> str:
    bad = [(r, tasks[r["id"]]) for r in folder.metrics["robots"] if failed(r, tasks[r["id"]])]
    if not bad:
        return "<p class='ok'>Every robot did all its tasks in time.</p>"
    items = "".join(f"<li><a href='#robot-{escape(r['id'])}'>{escape(r['id'])}</a>: {escape(ended(r, t))}</li>"
                    for r, t in bad)
    unallocated = folder.metrics.get("unallocated") or []
    extra = f"<li>unallocated (nobody could afford them): {escape(' '.join(unallocated))}</li>" if unallocated else ""
    who = "1 robot" if len(bad) == 1 else f"{len(bad)} robots"
    return f"<div class='flag'><b>{who} fell short</b><ul>{items}{extra}</ul></div>"


def executed_nothing(folder: RunFolder) -> str:
    """For each method whose robots executed no task, one sentence why, from the run's own counts."""
    runs = {folder.method: folder} | dict(folder.compare)
    said = [f"<p class='flag' id='nothing-{escape(m)}'>{escape(nothing_reason(m, f.metrics))}</p>"
            for m, f in runs.items() if not f.metrics["tasks_accomplished"] and not f.metrics["tasks_timed_out"]]
    return "\n".join(said)


def nothing_reason(method: str, metrics: dict) -> str:
    """"geese executed no task: no robot moved; all 228 genetic steps were random injections; every robot
    stopped (the root-tick limit)." """
    parts = ["no robot moved" if not metrics["distance"] else f"the team travelled {metrics['distance']:.0f} steps"]
    unallocated = len(metrics.get("unallocated") or ())
    if unallocated:
        parts.append(f"{unallocated} of {metrics['tasks_total']} tasks went to no robot (none could afford them)")
    geese = metrics.get("geese") or {}
    steps, injections = geese.get("genetic_steps", 0), geese.get("injections", 0)
    if steps:
        parts.append(f"all {steps} genetic steps were random injections" if injections == steps else
                     f"{injections} of {steps} genetic steps were random injections")
    stops = Counter(STOPS.get(r["stop"], r["stop"]) for r in metrics["robots"])
    if len(stops) == 1:
        parts.append(f"every robot stopped ({next(iter(stops))})")
    else:
        parts.append("the robots stopped (" + ", ".join(f"{why}: {n}" for why, n in stops.most_common()) + ")")
    return f"{method} executed no task: " + "; ".join(parts) + "."


def metrics(folder: RunFolder) -> str:
    runs = {folder.method: folder} | {m: f for m, f in folder.compare.items()}
    head = ["metric", "unit", *(escape(m) for m in runs)]
    rows = [(escape(name), escape(unit), *(value(f.metrics, key) for f in runs.values()))
            for key, (name, unit) in METRICS.items()]
    note = ("<p>Beside it, the baselines on the same scenario and seed (their files are in "
            "<code>compare/</code>).</p>" if folder.compare else "")
    return f"<h2 id='results'>Results</h2>{note}{table(rows, head)}"


def world(folder: RunFolder, colours: dict[str, str]) -> str:
    """The world map, one per method (under ``--compare``), each task's hover saying who worked on it."""
    if not folder.scenario:
        return "<h2>World</h2><p>No map: this folder has no run.json.</p>"
    runs = [folder, *folder.compare.values()]
    maps = [(f"<h3>{escape(f.method)}</h3>" if len(runs) > 1 else "")
            + f"<div class='map'>{plots.world_map(f, colours, timeline.task_hovers(timeline.timeline(f)))}</div>"
            for f in runs]
    return ("<h2 id='world'>World</h2><p>Each robot's path in its colour (schematic between its way points); tasks by "
            "type, filled when done in time; hover over a task for who worked on it, when and with what energy.</p>"
            + "\n".join(maps))


def gantt(folder: RunFolder, colours: dict[str, str]) -> str:
    """The team's timeline, one per method on one time axis (:mod:`abte_dsl.pages.timeline`)."""
    runs = [folder, *folder.compare.values()]
    if not typed(folder):
        return ("<h2>Timeline</h2><p>No timeline: this folder's trace is from before the events' typed columns "
                "(<code>kind</code>, <code>task</code>, …); rerun to get one.</p>")
    lines = [timeline.timeline(f) for f in runs]
    end = timeline.x_max(lines)
    charts = [(f"<h3>{escape(line.method)}</h3>" if len(runs) > 1 else "")
              + f"<div class='fit'>{timeline.gantt(line, end, fell_short(f), colours)}</div>"
              for f, line in zip(runs, lines)]
    return ("<h2 id='timeline'>Timeline</h2><p>What each robot did when, read from the trace's events: one row per robot in "
            "team order (in red, those that fell short), time in simulated seconds (the robots' clocks). Travel is "
            "grey (hatched: a detour around an obstacle), work is in its task type's colour (cross-hatched red: "
            "done after the type's time limit τ), idle is the thin bar after a robot stopped while the team still "
            "worked; a stop is marked with its cause, and a robot stopped by a fault or out of energy has no bar "
            "after it. The dashed red lines are the time limits τ. Hover over a bar for its task, start, end and energy."
            + (" Each method has its own chart, on the same time axis." if len(runs) > 1 else "")
            + "</p>" + "\n".join(charts))


def tree_drawings(folder: RunFolder, pool: Executor) -> Future[dict[str, str]]:
    """The command layer's drawing (key ``""``, no robot's id) and each evolved subtree's, by robot (for a
    baseline, the team's one tree as ``team``), to come from ``pool``."""
    slotted = [d for d in folder.trees.values() if trees.has_slot(d)]
    own = {rid: trees.subtree(d) for rid, d in folder.trees.items() if trees.has_slot(d)}
    if not own and folder.trees:  # a baseline: one tree for the team
        own = {"team": next(iter(folder.trees.values()))}
    if len(folder.team) > CARDS:  # a table row per robot: no drawing of each one (robots/<id>.svg has it)
        own = {k: v for k, v in own.items() if k == "team"}
    return trees.drawings(({"": trees.command_layer(slotted[0])} if slotted else {}) | own, pool)


def command(folder: RunFolder, drawings: Future[dict[str, str]]) -> str:
    if not any(trees.has_slot(d) for d in folder.trees.values()):
        return ""
    drawn = drawings.result()
    body = (f"<div class='tree fit'>{drawn['']}</div>" if "" in drawn
            else "<p>(graphviz is not installed: no drawing)</p>")
    return ("<h2>Command layer</h2><p>Every robot runs this tree; the dashed cluster is the execution slot "
            f"(<code>ExecutionBehaviors</code>), where each robot's evolved subtree, drawn below, goes.</p>{body}")


def robots(folder: RunFolder, tasks: dict[str, RobotTasks], colours: dict[str, str],
           drawings: Future[dict[str, str]]) -> str:
    drawn = {rid: svg for rid, svg in drawings.result().items() if rid}
    outcome = {r["id"]: r for r in folder.metrics["robots"]}
    if len(folder.team) > CARDS:
        cards = [summary(folder, outcome, tasks, colours)]
    else:
        cards = [robot(folder, rid, outcome[rid], tasks[rid], colours[rid], drawn.get(rid)) for rid in folder.team]
    team = ""
    if "team" in drawn or "team" in folder.evolution:
        team = "<div class='robot'><h3>The team's tree</h3><div class='cols'>" + _curve(folder, "team", "#333333") + (
            f"<div class='tree'>{drawn['team']}</div>" if "team" in drawn else "") + "</div></div>"
    return "<h2>Robots</h2>" + team + "\n".join(cards)


def summary(folder: RunFolder, outcome: dict[str, dict], tasks: dict[str, RobotTasks], colours: dict[str, str]) -> str:
    """A team too large for a card each: how the robots ended, by type, then one row per robot (its
    anchor, for the links above); each robot's tree is its own file, ``robots/<id>.svg``."""
    types = {a["robot"]["id"]: a["robot"]["type"] for a in folder.allocation["allocation"]}
    fitness = folder.metrics.get("fitness", {})
    by_type: dict[str, list[int]] = {}
    for rid in folder.team:
        t = tasks[rid]
        row = by_type.setdefault(types.get(rid, ""), [0, 0, 0, 0, 0, 0])
        for k, n in enumerate((1, len(t.won), len(t.in_time), len(t.late), len(t.not_done),
                               int(failed(outcome[rid], t)))):
            row[k] += n
    head = ("type", "robots", "tasks won", "done in time", "late", "not done", "fell short")
    totals = table([(escape(k), *map(str, v)) for k, v in sorted(by_type.items())], head)
    rows = "".join(
        f"<tr id='robot-{escape(rid)}'{' class=flag' if failed(outcome[rid], tasks[rid]) else ''}>"
        f"<td><span class='swatch' style='background:{colours[rid]}'></span> {escape(rid)}</td>"
        f"<td>{escape(types.get(rid, ''))}</td><td>{escape(' '.join(tasks[rid].won) or 'none')}</td>"
        f"<td class='n'>{len(tasks[rid].in_time)}</td><td class='n'>{len(tasks[rid].late)}</td>"
        f"<td class='n'>{len(tasks[rid].not_done)}</td><td>{escape(STOPS.get(outcome[rid]['stop'], outcome[rid]['stop']))}</td>"
        f"<td class='n'>{outcome[rid]['energy']:.0f}</td>"
        f"<td class='n'>{'' if fitness.get(rid) is None else f'{fitness[rid]:.2f}'}</td></tr>" for rid in folder.team)
    columns = ("robot", "type", "won", "in time", "late", "not done", "stopped", "energy left", "GE fitness")
    return (f"<p>{len(folder.team)} robots: more than {CARDS}, so one row each instead of a card; each robot's "
            f"tree is drawn in <code>robots/&lt;id&gt;.svg</code>.</p>{totals}"
            f"<details><summary>Every robot</summary><table><tr>{''.join(f'<th>{c}</th>' for c in columns)}</tr>"
            f"{rows}</table></details>")


def robot(folder: RunFolder, rid: str, outcome: dict, tasks: RobotTasks, colour: str, drawing: str | None) -> str:
    fitness = folder.metrics.get("fitness", {}).get(rid)
    facts = [("type", escape(next((a["robot"]["type"] for a in folder.allocation["allocation"]
                                   if a["robot"]["id"] == rid), ""))),
             ("won", escape(" ".join(tasks.won) or "none")), ("done in time", escape(" ".join(tasks.in_time) or "none")),
             ("late", escape(" ".join(tasks.late) or "none")), ("not done", escape(" ".join(tasks.not_done) or "none")),
             ("stopped", escape(STOPS.get(outcome["stop"], outcome["stop"]))),
             ("clock", f"{outcome['clock']:.2f} s"), ("distance", f"{outcome['distance']:.0f} steps"),
             ("ticks", f"{outcome['ticks']}"), ("energy left", f"{outcome['energy']:.0f}")]
    if fitness is not None:
        facts.append(("GE fitness", f"{fitness:.2f}"))
    css = "robot failed" if failed(outcome, tasks) else "robot"
    tree = f"<div class='tree'>{drawing}</div>" if drawing else ""
    return (f"<div class='{css}' id='robot-{escape(rid)}'><h3><span class='swatch' style='background:{colour}'></span> "
            f"{escape(rid)}</h3><div class='cols'>{table(facts)}{_curve(folder, rid, colour)}{tree}</div></div>")


def _curve(folder: RunFolder, rid: str, colour: str) -> str:
    generations = folder.evolution.get(rid)
    if not generations:
        return ""
    return f"<div>{plots.fitness_curve(generations, colour)}{plots.population_curve(generations, colour)}</div>"
