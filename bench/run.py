"""End-to-end benchmark of ``abte run``: wall time with 1 and 2 workers, where the time goes, peak memory.

The scenario is by default the paper's (12 robots, 60 tasks, Table 1 GE).

    python bench/run.py [--scenario scenarios/disaster_rescue.xml] [--workers 1,2] [--repeat 1] [--no-profile] [--top 15]

Run from the project root. For each worker count:

- the real command, ``python -m abte_dsl run SCENARIO --out TMP``, in a subprocess: its wall time, its CPU
  time (user + system over all its processes: CPU / wall is how many CPUs it kept busy), and the peak
  resident memory of its process tree (the CLI and its worker processes, summed, sampled every 20 ms
  with psutil; without psutil, only the largest single process's peak, from ``getrusage``);
- the same run in stages, in a fresh process: the pipeline's own ``RunResult.timings`` plus the output
  writing (``report.write_run``), split into the tree drawings (wall time of ``report.draw_all``, with the
  number of ``render.render`` calls, one ``dot`` process each), the world map (matplotlib) and the rest
  (XML, JSON, CSV, HTML).

The baseline, measured in the same run, is the 1-worker run: the 2-worker time is printed as a ratio of it.
Then the 1-worker staged run is profiled with cProfile (top costs by own time and by cumulative time).
Targets: under 15 s with 2 workers, peak memory under 500 MB. Then the GEESE row: ``abte run
scenarios/paper_tasks.xml --tasks 60 --method geese`` (12 robots, 60 tasks), target at most 10 s, beside
greedy on the same team and tasks, measured in the same run.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import pstats
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 15.0
TARGET_MB = 500.0
SAMPLE_S = 0.02
GEESE_SCENARIO, GEESE_TASKS, GEESE_TARGET_S = "scenarios/paper_tasks.xml", 60, 10.0


# ---------------------------------------------------------------------------------------------- the child

def staged_run(scenario_path: str, workers: int, out: Path) -> dict[str, float]:
    """What ``abte run`` does, each stage timed: load, the pipeline's stages, and the output writing."""
    start = time.perf_counter()
    from abte_dsl import report
    from abte_dsl.bt import render
    from abte_dsl.cli import load_project
    from abte_dsl.pipeline import RunOptions, run

    scenario, project = load_project(scenario_path, None, ())
    stages = {"load": time.perf_counter() - start}
    result = run(scenario, project, RunOptions(workers=workers))
    stages.update(result.timings)
    undo = [timed(report, "draw_all", stages, "write: drawings"), timed(report, "world_map", stages, "write: world map"),
            timed(render, "render", stages, "dot")]
    begin = time.perf_counter()
    report.write_run(result, out, project.command, project.palette)
    written = time.perf_counter() - begin
    for step in undo:
        step()
    stages["write: drawings calls"] = stages.pop("dot calls")
    del stages["dot"]
    stages["write: rest"] = written - stages["write: drawings"] - stages["write: world map"]
    return stages


def timed(module, name: str, stages: dict[str, float], stage: str):
    """Wrap ``module.name`` so its calls add up in ``stages[stage]``; returns the undo."""
    original = getattr(module, name)
    stages[stage] = 0.0
    stages[f"{stage} calls"] = 0

    def wrapper(*args, **kwargs):
        begin = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            stages[stage] += time.perf_counter() - begin
            stages[f"{stage} calls"] += 1

    setattr(module, name, wrapper)
    return lambda: setattr(module, name, original)


def child(args: argparse.Namespace) -> None:
    """One staged run (optionally profiled); JSON on the last line of stdout, the profile above it."""
    with tempfile.TemporaryDirectory() as tmp:
        profile = cProfile.Profile() if args.profile else None
        if profile:
            profile.enable()
        stages = staged_run(args.scenario, args.child, Path(tmp) / "out")
        if profile:
            profile.disable()
            print(profile_text(profile, args.top))
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    workers = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print(json.dumps({"stages": stages, "maxrss_mb": own, "children_maxrss_mb": workers}))


def profile_text(profile: cProfile.Profile, top: int) -> str:
    out = io.StringIO()
    stats = pstats.Stats(profile, stream=out).strip_dirs()
    out.write(f"--- top {top} by own time\n")
    stats.sort_stats("tottime").print_stats(top)
    out.write(f"--- top {top} by cumulative time\n")
    stats.sort_stats("cumulative").print_stats(top)
    return out.getvalue()


# ---------------------------------------------------------------------------------------------- the parent

def cli_run(scenario: str, workers: int, extra: tuple[str, ...] = ()) -> dict:
    """Wall time, CPU time (the tree's user + system) and peak tree memory (MB) of the real ``abte run``,
    and its ``metrics.json``."""
    with tempfile.TemporaryDirectory() as tmp:
        command = [sys.executable, "-m", "abte_dsl", "run", scenario, "--out", str(Path(tmp) / "out"),
                   "--workers", str(workers), *extra]
        cpu, start = cpu_of_children(), time.perf_counter()
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        peak, how = watch(process)
        stderr = process.communicate()[1]
        wall, cpu = time.perf_counter() - start, cpu_of_children() - cpu
        metrics = json.loads((Path(tmp) / "out" / "metrics.json").read_text()) if process.returncode == 0 else {}
    if process.returncode != 0:
        sys.exit(f"abte run failed ({process.returncode}):\n{stderr.decode()}")
    if how.startswith("rusage"):
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return {"wall": wall, "cpu": cpu, "peak": peak, "how": how, "metrics": metrics}


def cpu_of_children() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def watch(process: subprocess.Popen) -> tuple[float, str]:
    """The largest sum of resident memory over ``process`` and its descendants, sampled until it ends."""
    try:
        import psutil
    except ImportError:
        process.wait()
        return 0.0, "rusage, largest process"
    peak, root = 0, psutil.Process(process.pid)
    while process.poll() is None:
        try:
            tree = [root, *root.children(recursive=True)]
            peak = max(peak, sum(p.memory_info().rss for p in tree if p.is_running()))
        except psutil.Error:
            pass
        time.sleep(SAMPLE_S)
    return peak / 2**20, "psutil"


def staged(scenario: str, workers: int, profile: bool, top: int) -> tuple[dict, str]:
    command = [sys.executable, __file__, "--child", str(workers), "--scenario", scenario, "--top", str(top)]
    done = subprocess.run(command + (["--profile"] if profile else []), capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"staged run failed:\n{done.stderr}")
    *text, last = done.stdout.rstrip("\n").split("\n")
    return json.loads(last), "\n".join(text)


def print_stages(workers: int, figures: dict) -> None:
    stages = figures["stages"]
    total = sum(v for k, v in stages.items() if not k.endswith("calls"))
    print(f"  stages, {workers} worker{'s' * (workers > 1)} (in-process, {total:.2f} s in all):")
    for name, seconds in stages.items():
        if name.endswith("calls"):
            continue
        calls = stages.get(f"{name} calls")
        each = f"  ({int(calls)} call{'s' * (calls != 1)}, {1e3 * seconds / calls:.0f} ms per call)" if calls else ""
        print(f"    {name:24} {seconds:7.2f} s  {100 * seconds / total:5.1f} %{each}")
    print(f"    maxrss: this process {figures['maxrss_mb']:.0f} MB, largest child {figures['children_maxrss_mb']:.0f} MB")


def measure(args: argparse.Namespace, workers: int) -> float:
    """The CLI's figures for one worker count (fastest of ``--repeat`` runs), then its stages; the wall time."""
    runs = [cli_run(args.scenario, workers) for _ in range(args.repeat)]
    best, peak = min(runs, key=lambda r: r["wall"]), max(r["peak"] for r in runs)
    mark = lambda ok: "meets" if ok else "MISSES"
    print(f"{workers} worker{'s' * (workers > 1)}: {best['wall']:6.2f} s wall ({mark(best['wall'] < TARGET_S)} "
          f"< {TARGET_S:.0f} s), {best['cpu']:6.2f} s CPU ({best['cpu'] / best['wall']:.2f} CPUs busy), "
          f"peak tree memory {peak:.0f} MB ({best['how']}; {mark(peak < TARGET_MB)} < {TARGET_MB:.0f} MB)")
    figures, _ = staged(args.scenario, workers, False, args.top)
    print_stages(workers, figures)
    return best["wall"]


def geese_row() -> None:
    """GEESE on 12 robots and 60 tasks (``paper_tasks.xml --tasks 60``) against greedy on the same team and
    tasks, both the whole ``abte run`` without drawings; the ratio only when both ran the same team on the
    same tasks."""
    common = ("--tasks", str(GEESE_TASKS), "--no-images")
    runs = {m: cli_run(GEESE_SCENARIO, 1, (*common, "--method", m)) for m in ("greedy", "geese")}
    teams = {m: (len(r["metrics"]["robots"]), r["metrics"]["tasks_total"]) for m, r in runs.items()}
    if teams["greedy"] != teams["geese"] or teams["geese"] != (12, GEESE_TASKS):
        sys.exit(f"geese and greedy ran different work: {teams}")
    wall, base, counts = runs["geese"]["wall"], runs["greedy"]["wall"], runs["geese"]["metrics"]["geese"]
    print(f"geese, 12 robots, {GEESE_TASKS} tasks: {wall:6.2f} s wall ({'meets' if wall <= GEESE_TARGET_S else 'MISSES'}"
          f" <= {GEESE_TARGET_S:.0f} s), {wall / base:.2f}x greedy's {base:.2f} s on the same team and tasks; "
          f"{counts['genetic_steps']} genetic steps, {counts['exchanges']} genomes exchanged")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="scenarios/disaster_rescue.xml")
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts; the first is the baseline")
    parser.add_argument("--repeat", type=int, default=1, help="CLI runs per worker count; the fastest counts")
    parser.add_argument("--no-profile", dest="profile", action="store_false", help="skip the cProfile run")
    parser.add_argument("--top", type=int, default=15, help="profile lines to show")
    parser.add_argument("--no-geese", dest="geese", action="store_false", help="skip the GEESE row")
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--profile", action="store_true", dest="child_profile", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child is not None:
        args.profile = args.child_profile
        return child(args)

    counts = [int(w) for w in args.workers.split(",")]
    print(f"abte run {args.scenario}  (load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs before the "
          f"runs; other work on the machine slows every figure)")
    walls = {workers: measure(args, workers) for workers in counts}
    base = counts[0]
    for workers in counts[1:]:
        print(f"{workers} workers / {base} worker{'s' * (base > 1)}: {walls[workers] / walls[base]:.2f}x the wall time")
    if args.geese:
        geese_row()
    if args.profile:
        _, text = staged(args.scenario, base, True, args.top)
        print(f"cProfile of the staged {base}-worker run:\n{text}")


if __name__ == "__main__":
    main()
