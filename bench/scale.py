"""How the whole command grows with the team and the task list: ``abte auction`` and ``abte run`` from 12
robots x 60 tasks to 1,000 x 10,000, each a fresh process, with the wall and CPU time, the peak memory of
the process tree and the size of the files it writes, then the fitted growth exponents.

    python bench/scale.py [--quick] [--baseline DIR] [--run-max-tasks 5000] [--scenario FILE]

Run from the project root with the environment's python. Each row doubles (about) robots and tasks
together, as a growing mission does, up to 1,000 robots (the limit of a team, docs/limits.md) at 5,000
tasks; the last row doubles the tasks alone. 10,000 tasks need more free points than the 100 x 100 map
has, so that row runs on a copy of the scenario with its world widened to 200 x 200 (same obstacles).
Every row runs once (the big rows take minutes); ``--quick`` runs the first three rows only. ``abte run``
runs with ``--workers 2`` up to ``--run-max-tasks`` tasks.

- **time**: wall seconds, and CPU seconds (user + system of the process and every process it waited
  for: the workers, ``dot``), which the machine's other load disturbs less;
- **peak MB**: the largest sum of the resident memory of the process and all its descendants, sampled
  every 0.1 s (``psutil``);
- **files**: the JSON ``abte auction --json`` prints; ``allocation.json``, ``report.html`` and the whole
  output folder of ``abte run``.

The exponents: over the rows where robots and tasks grow together, the slope of log(time) against
log(tasks) (1: linear in the mission's size; the auction before its summaries was 1.9-2.0), and each
step's own slope. With ``--baseline DIR`` (another checkout of the project, its compiled core built, e.g.
the main branch) its ``abte auction`` runs on the same rows, up to 384 x 1,920 (beyond that it takes GBs),
before ours in each row; a row's ratio is printed only once both sides sold the same tasks to the same
robots (the ``allocation`` and ``unallocated`` of the JSON are compared).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parents[1]
ROWS = ((3, 60), (12, 240), (48, 960), (96, 1920), (250, 5000), (250, 10000))  # (groups, tasks); 4 robots a group
BASELINE_MAX = 384 * 1920  # robots x tasks the baseline's auction runs at most (its memory grows with it)
FREE_POINTS = 9764  # free grid points of disaster_rescue.xml's 100 x 100 map


@dataclass(frozen=True)
class Measure:
    wall: float
    cpu: float
    peak_mb: float
    files: dict[str, int]


def measured(args: list[str], cwd: Path, env: dict, stdout_to: Path | None = None) -> Measure:
    """Run ``args`` to its end: wall and CPU time, the process tree's peak resident memory; exit 0 or stop."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    with open(stdout_to or os.devnull, "wb") as out:
        process = subprocess.Popen(args, cwd=cwd, env=env, stdout=out, stderr=subprocess.PIPE)
        peak = PeakMemory(process.pid)
        _, err = process.communicate()
        peak.stop()
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if process.returncode != 0:
        sys.exit(f"{' '.join(args)} exited {process.returncode}:\n{err.decode()[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return Measure(wall, cpu, peak.mb, {})


class PeakMemory:
    """Samples the resident memory of a process and its descendants until stopped; keeps the largest sum."""

    def __init__(self, pid: int, every: float = 0.1):
        self.mb, self._done = 0.0, threading.Event()
        self._thread = threading.Thread(target=self._sample, args=(pid, every), daemon=True)
        self._thread.start()

    def _sample(self, pid: int, every: float) -> None:
        try:
            root = psutil.Process(pid)
        except psutil.NoSuchProcess:
            return
        while not self._done.is_set():
            total = 0
            try:
                tree = [root, *root.children(recursive=True)]
            except psutil.Error:  # a descendant (a dot process) ended while it was listed
                tree = [root]
            for p in tree:
                try:
                    total += p.memory_info().rss
                except psutil.Error:
                    pass
            self.mb = max(self.mb, total / 2**20)
            self._done.wait(every)

    def stop(self) -> None:
        self._done.set()
        self._thread.join()


def scenario_for(tasks: int, scenario: Path, work: Path) -> Path:
    """``scenario``, or for more tasks than its map has free points a copy with the world widened to
    200 x 200, beside a copy of the project's trees (the grammar's path made absolute)."""
    if tasks <= FREE_POINTS:
        return scenario
    project = work / "wide"
    if not project.exists():
        shutil.copytree(ROOT / "trees", project / "trees")
        (project / "scenarios").mkdir()
        text = scenario.read_text().replace('width="100" height="100"', 'width="200" height="200"')
        text = text.replace('grammar="../grammars/', f'grammar="{ROOT / "grammars"}/')
        (project / "scenarios" / scenario.name).write_text(text)
    return project / "scenarios" / scenario.name


def environment(package: Path) -> dict:
    """This process's environment with ``package``'s folder first on the path, bytecode written as a
    user's runs write it."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPATH"] = os.pathsep.join([str(package), *filter(None, [os.environ.get("PYTHONPATH")])])
    return env


def auction_row(checkout: Path, scenario: Path, groups: int, tasks: int, work: Path) -> tuple[Measure, dict]:
    out = work / f"auction-{checkout.name}-{groups}-{tasks}.json"
    m = measured([sys.executable, "-m", "abte_dsl", "auction", str(scenario), "--groups", str(groups), "--tasks",
                  str(tasks), "--json"], checkout, environment(checkout), out)
    doc = json.loads(out.read_text())
    sold = {"allocation": doc["allocation"], "unallocated": doc["unallocated"]}
    size = out.stat().st_size
    out.unlink()
    return Measure(m.wall, m.cpu, m.peak_mb, {"json": size}), sold


def run_row(scenario: Path, groups: int, tasks: int, work: Path) -> Measure:
    out = work / f"run-{groups}-{tasks}"
    m = measured([sys.executable, "-m", "abte_dsl", "run", str(scenario), "--groups", str(groups), "--tasks",
                  str(tasks), "--workers", "2", "--out", str(out), "--json"], ROOT, environment(ROOT))
    files = {"allocation.json": (out / "allocation.json").stat().st_size,
             "report.html": (out / "report.html").stat().st_size,
             "folder": sum(p.stat().st_size for p in out.rglob("*") if p.is_file())}
    shutil.rmtree(out)
    return Measure(m.wall, m.cpu, m.peak_mb, files)


def slope(points: list[tuple[float, float]]) -> float | None:
    """Least-squares slope of log(y) against log(x)."""
    pts = [(math.log(x), math.log(y)) for x, y in points if x > 0 and y > 0]
    if len(pts) < 2:
        return None
    mx, my = sum(p[0] for p in pts) / len(pts), sum(p[1] for p in pts) / len(pts)
    den = sum((x - mx) ** 2 for x, _ in pts)
    return sum((x - mx) * (y - my) for x, y in pts) / den if den else None


def mb(n: int) -> str:
    return f"{n / 1e6:.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="the first three rows only")
    parser.add_argument("--baseline", type=Path, help="another checkout (its compiled core built) to compare with")
    parser.add_argument("--run-max-tasks", type=int, default=5000, help="abte run up to this many tasks")
    parser.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "disaster_rescue.xml")
    args = parser.parse_args()
    rows = ROWS[:3] if args.quick else ROWS
    print(f"{args.scenario.name}; load average {os.getloadavg()[0]:.2f} at the start; each row once")
    head = ("robots", "tasks", "auction s", "cpu s", "peak MB", "json MB", "run s", "cpu s", "peak MB",
            "allocation MB", "report MB", "folder MB")
    print(" | ".join(head))
    results = []
    with tempfile.TemporaryDirectory(prefix="abte-scale-") as tmp:
        work = Path(tmp)
        for groups, tasks in rows:
            scenario = scenario_for(tasks, args.scenario.resolve(), work)
            base = None
            if args.baseline and 4 * groups * tasks <= BASELINE_MAX:
                base = auction_row(args.baseline.resolve(), scenario, groups, tasks, work)
            ours, sold = auction_row(ROOT, scenario, groups, tasks, work)
            ran = run_row(scenario, groups, tasks, work) if tasks <= args.run_max_tasks else None
            results.append((4 * groups, tasks, ours, ran))
            cells = [str(4 * groups), str(tasks), f"{ours.wall:.2f}", f"{ours.cpu:.2f}", f"{ours.peak_mb:.0f}",
                     mb(ours.files["json"])]
            cells += ([f"{ran.wall:.1f}", f"{ran.cpu:.1f}", f"{ran.peak_mb:.0f}", mb(ran.files["allocation.json"]),
                       mb(ran.files["report.html"]), mb(ran.files["folder"])] if ran else ["-"] * 6)
            print(" | ".join(cells), flush=True)
            if base is not None:
                b, same = base[0], base[1] == sold
                verdict = (f"auction {ours.cpu / b.cpu:.3f}x CPU, {ours.peak_mb / b.peak_mb:.3f}x peak memory, "
                           f"{ours.files['json'] / b.files['json']:.3f}x JSON" if same
                           else "NOT THE SAME ALLOCATION: no ratio")
                print(f"    baseline {b.wall:.2f} s wall, {b.cpu:.2f} s CPU, {b.peak_mb:.0f} MB, "
                      f"{mb(b.files['json'])} MB JSON; ours/baseline: {verdict}", flush=True)
    together = [r for r in results if r[1] == 5 * r[0]]  # the rows where robots and tasks grow together
    print("fitted exponents (time ~ tasks^k, robots growing with the tasks):")
    for name, pick in (("auction cpu", lambda r: r[2].cpu), ("auction peak MB", lambda r: r[2].peak_mb),
                       ("run cpu", lambda r: r[3].cpu if r[3] else 0), ("run peak MB", lambda r: r[3].peak_mb if r[3] else 0)):
        k = slope([(r[1], pick(r)) for r in together])
        steps = [slope([(a[1], pick(a)), (b[1], pick(b))]) for a, b in zip(results, results[1:])]
        print(f"  {name:16} k = {'-' if k is None else f'{k:.2f}'}; each step: "
              + ", ".join("-" if s is None else f"{s:.2f}" for s in steps))


if __name__ == "__main__":
    main()
