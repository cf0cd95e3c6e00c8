"""A run's output folder, written as a whole or not at all.

Everything is first written into a hidden staging folder beside the target, which then replaces the target
(:class:`abte_dsl.atomic.OutputFolder`): an interrupted or failed run leaves the previous output untouched and
no half files, and a folder abte did not write is never replaced (see docs/limits.md).

    robots/<id>.xml   the final BT.CPP v4 tree (command tree + evolved slot, with TreeNodesModel)
    robots/<id>.svg   its drawing, and robots/<id>.png (robots/<id>.dot where graphviz is missing)
    robots/<id>.history.csv   geese only: every tree the robot adopted during the run, in order
    robots/<id>.btlog the robot's run as BT.CPP's FileLogger2 records it (Groot2 replays it; not with --no-btlog)
    robots.btproj     the team as one Groot2 project: it includes robots/<id>.team.xml, each robot's trees
                      named after the robot (R1-1, R1-1_ExecutionBehaviors), and the palette's models
    allocation.json   who won what, every bid
    metrics.json      SPEC's metrics, per-robot outcomes, GE fitness per robot
    trace.csv         time, robot, node, status, event, and the events' fields (kind, task, x, y, …)
    evolution.csv     per robot, per generation
    run.json          the settings (the scenario as read, the options) and the versions of the tools
    timings.json      wall time per stage (the one file besides report.html that differs between runs)
    compare/<method>/ the same files (no drawings) for each baseline run on the same scenario
    report.html       the page a reader opens, built from the files above alone (:mod:`abte_dsl.pages`)
    .abte-output      the marker that lets a later run replace this folder
"""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
import subprocess
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, fields
from pathlib import Path

from . import atomic, compiled, pages
from .bt import project, render
from .bt import xml as btxml
from .bt.nodes import Palette
from .ge.evolution import GenerationStats
from .pipeline import RunResult
from .world.simulate import trace_csv


def write_run(result: RunResult, out: str | Path | atomic.OutputFolder, command: btxml.Document, palette: Palette,
              images: bool = True, compare: Mapping[str, RunResult] | None = None) -> Path:
    """Write the whole output folder ``out`` atomically (staging folder, then one swap); ``out`` may be an
    :class:`~abte_dsl.atomic.OutputFolder` checked before the run started."""
    folder = out if isinstance(out, atomic.OutputFolder) else atomic.OutputFolder(out)
    with folder as staging:
        write_files(result, staging, command, palette, images, compare)
    return Path(folder.given)


def write_files(result: RunResult, folder: Path, command: btxml.Document, palette: Palette, images: bool = True,
                compare: Mapping[str, RunResult] | None = None) -> None:
    """Every file of the output folder, into ``folder`` (a staging folder: see :func:`write_run`); ``compare``
    holds the baselines' results by method, written into ``compare/<method>/``, then the page from them all.
    The drawings' ``dot`` processes run while the other files and the page are written."""
    with Drawings() as drawings:
        _write_all(result, folder, command, palette, drawings if images else None)
        for method, other in (compare or {}).items():
            _write_all(other, folder / "compare" / str(method), command, palette, None)
        page = pages.report_html(folder, [str(path.relative_to(folder)) for path in drawings.outputs])
    (folder / "report.html").write_text(page)


def _write_all(result: RunResult, folder: Path, command: btxml.Document, palette: Palette,
               drawings: Drawings | None) -> None:
    robots = folder / "robots"
    robots.mkdir(parents=True)
    docs = {robot.id: result.trees.get(robot.id, command) for robot in result.scenario.robots}
    if drawings:
        drawings.start(docs, robots, palette)
    for rid, doc in docs.items():
        atomic.child(robots, rid, ".xml").write_text(btxml.to_xml(doc, palette))
    for rid, data in result.simulation.btlogs:
        atomic.child(robots, rid, ".btlog").write_bytes(data)
    write_team_project(docs, folder, palette, result.scenario.name)
    (folder / "allocation.json").write_text(json.dumps(result.allocation.to_json(), indent=2) + "\n")
    (folder / "metrics.json").write_text(json.dumps(metrics_json(result), indent=2) + "\n")
    (folder / "trace.csv").write_text(trace_csv(result.simulation.trace))
    (folder / "evolution.csv").write_text(evolution_csv(result))
    (folder / "run.json").write_text(json.dumps(run_json(result), indent=2, default=str) + "\n")
    (folder / "timings.json").write_text(json.dumps(result.timings, indent=2) + "\n")
    for name, text in result.files.items():  # e.g. robots/<id>.history.csv: an id is checked as a file name
        where, _, leaf = name.rpartition("/")
        atomic.child(folder / where, leaf).write_text(text)


def write_team_project(docs: Mapping[str, btxml.Document], folder: Path, palette: Palette, name: str) -> None:
    """``robots.btproj`` and the ``robots/<id>.team.xml`` it includes (:func:`~abte_dsl.bt.project.team_project`)."""
    files = {}
    for rid, doc in docs.items():
        team = atomic.child(folder / "robots", rid, ".team.xml")
        team.write_text(btxml.to_xml(project.renamed(doc, rid), palette))
        files[rid] = f"robots/{team.name}"
    models = [m for m in palette.custom() if any(m.id in (n.tag for n in doc.tree(t).walk()) for doc in docs.values()
                                                 for t in doc.all_trees())]
    (folder / "robots.btproj").write_text(project.team_project(files, models, name))


class Drawings:
    """Each robot's SVG and PNG (without graphviz, the DOT source, which any graphviz renders later), drawn
    in threads while the block goes on: one ``dot`` process per distinct tree writes both formats, and a
    robot whose tree another has drawn gets copies. Leaving the block awaits them; on an error or an
    interrupt the drawings not started are cancelled and the running ones awaited, so none is written
    after the folder is discarded."""

    def __enter__(self) -> Drawings:
        self.pool, self.jobs, self.outputs = ThreadPoolExecutor(os.cpu_count() or 1), [], []
        return self

    def start(self, docs: Mapping[str, btxml.Document], folder: Path, palette: Palette) -> None:
        suffixes = (".svg", ".png") if shutil.which("dot") else (".dot",)
        alike: dict[str, list[str]] = {}
        for rid, doc in docs.items():
            alike.setdefault(render.to_dot(doc, palette).source, []).append(rid)
        for source, rids in alike.items():
            outputs = [[atomic.child(folder, rid, suffix) for suffix in suffixes] for rid in rids]
            self.outputs += [path for paths in outputs for path in paths]
            self.jobs.append(self.pool.submit(draw, source, outputs))

    def __exit__(self, kind, err, tb) -> None:
        try:
            if kind is None:
                for job in self.jobs:
                    job.result()
        finally:
            self.pool.shutdown(wait=True, cancel_futures=True)


def draw(source: str, outputs: list[list[Path]]) -> None:
    """The DOT ``source`` into the first list of ``outputs`` (each file's format by its suffix) by one ``dot``
    process, then copied to the others."""
    first = outputs[0]
    if first[0].suffix == ".dot":
        first[0].write_text(source)
    else:
        formats = [arg for path in first for arg in (f"-T{path.suffix[1:]}", f"-o{path}")]
        subprocess.run(["dot", *formats], input=source.encode(), check=True, capture_output=True)
    for copies in outputs[1:]:
        for original, copy in zip(first, copies):
            shutil.copyfile(original, copy)


def draw_all(docs: Mapping[str, btxml.Document], folder: Path, palette: Palette) -> None:
    """Each robot's drawings into ``folder`` (:class:`Drawings`), returning when they are written."""
    with Drawings() as drawings:
        drawings.start(docs, folder, palette)


def metrics_json(result: RunResult) -> dict:
    sim = result.simulation
    return {**sim.metrics.as_dict(),
            "scenario": result.scenario.name,
            "seed": result.scenario.evolution.seed,
            "robots": [asdict(r) for r in sim.robots],
            "unallocated": [t.id for t in result.allocation.unallocated],
            "fitness": {rid: e.fitness for rid, e in sorted(result.evolved.items())},
            **({"geese": result.counts} if result.counts else {})}


def run_json(result: RunResult) -> dict:
    """What the run was: the method, the options, the scenario as read (overrides and seed applied), and
    the versions of the tools that made it."""
    scenario = asdict(result.scenario)
    scenario["grammar"] = _relative(result.scenario.grammar)
    return {"method": result.method, "options": asdict(result.options) if result.options else None,
            "scenario": scenario, "versions": versions()}


def _relative(path: Path) -> str:
    """``path`` from the current folder where it lies below it, as the scenario's path is written."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def versions() -> dict[str, str]:
    """This package's (and how much of its compiled core is), Python's, and the libraries' and programs'
    that shape the outputs."""
    import platform
    from importlib import metadata

    found = {"abte_dsl": metadata.version("abte_dsl"), "python": platform.python_version(),
             "compiled core": f"{len(compiled.compiled())} of {len(compiled.MODULES)} modules compiled"}
    for name in ("lxml", "lark", "matplotlib", "graphviz", "behaviortreepy"):
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "not installed"
    dot = shutil.which("dot")
    found["dot"] = subprocess.run([dot, "-V"], capture_output=True, text=True).stderr.strip() if dot else "not installed"
    return found


def evolution_csv(result: RunResult) -> str:
    """Per evolved tree (each robot in team order, or the team's one tree for geese), per generation."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    names = [f.name for f in fields(GenerationStats)]  # flat records: getattr, not astuple's deep copies
    writer.writerow(["robot", *names])
    team = [r.id for r in result.scenario.robots]
    for who in sorted(result.evolved, key=lambda k: team.index(k) if k in team else len(team)):
        writer.writerows([who, *(getattr(record, name) for name in names)] for record in result.evolved[who].history)
    return out.getvalue()
