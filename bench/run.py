"""The README's main job, ``abte run scenarios/disaster_rescue.xml --workers 2``, timed whole and by stage,
beside a baseline checkout (by default ``main``) measured in the same run.

    python bench/run.py [--baseline main] [--repeat 3] [--scenario scenarios/disaster_rescue.xml] [--workers 2]
                        [--no-bytecode] [--profile] [--geese] [--instructions]

Run from the project root. The baseline is a temporary ``git worktree`` of ``--baseline`` (removed
afterwards), its compiled core built as an install builds it (if it has one: abte_dsl/compiled.py), run
from its own folder with its own package first on the path; this tree, as installed, is the other side.
The two run alternately, ``--repeat`` times each, so a change in the machine's load falls on both:

- **whole**: the real command, ``python -m abte_dsl run SCENARIO --workers N --out TMP``, in a subprocess:
  its wall time and its CPU time (user + system of it and everything it waited for: the worker
  processes and the ``dot`` processes);
- **stages**: the same run in a fresh process, each stage timed: the interpreter's start (launch to the
  first line), the imports, reading the project, the pipeline's own stages (``RunResult.timings``), then
  the output folder: the files and drawings, and the page (``pages.report_html``, timed inside it).

Figures are medians over the repeats. Before any ratio is printed, both sides must have done the same
work: the same ``metrics.json``, ``allocation.json`` and ``trace.csv``. By default both checkouts have
their bytecode compiled first and the runs may write it, as on a user's machine after the first run;
``--no-bytecode`` runs with ``PYTHONDONTWRITEBYTECODE=1`` and no compiled bytecode of the package, so every
start compiles its sources. ``--profile`` adds a cProfile of this tree's staged run; ``--geese`` the GEESE
row (``paper_tasks.xml --tasks 60 --method geese`` beside greedy, target 10 s). ``--instructions``, instead
of the times, runs the main job once under ``valgrind --tool=callgrind --trace-children=yes``, this tree
only, and sums the instructions of every process it started by kind (the parent, the workers, ``dot``):
counts that do not vary with the machine's load as times do. Target for the main job: 5 s whole. The
machine may be shared: the load average is printed before and after.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import pstats
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from contextlib import contextmanager
from pathlib import Path

TARGET_S = 5.0
SAME_WORK = ("metrics.json", "allocation.json", "trace.csv")
GEESE_SCENARIO, GEESE_TASKS, GEESE_TARGET_S = "scenarios/paper_tasks.xml", 60, 10.0


# ---------------------------------------------------------------------------------------------- the child

def staged_run(scenario_path: str, workers: int, out: Path, launched: float) -> tuple[dict, dict]:
    """What ``abte run`` does, each stage timed from ``launched`` (the parent's clock when it started us):
    the wall time of each stage, and the CPU time (this process's and the processes it waited for) of the
    imports, the load, the pipeline as a whole, and the writing."""
    stages, cpu = {"start": time.time() - launched}, {"start": process_cpu()}
    clock = Clock(stages, cpu)
    with clock("imports"):
        from abte_dsl import pages, report
        from abte_dsl.cli import load_project, main  # noqa: F401 (the command line, as `abte run` imports it)
        from abte_dsl.pipeline import RunOptions, run
    with clock("load"):
        scenario, project = load_project(scenario_path, None, ())
    with clock("pipeline"):
        result = run(scenario, project, RunOptions(workers=workers))
    stages.pop("pipeline")
    stages.update(result.timings)
    original = pages.report_html

    def timed_page(*args, **kwargs):
        with clock("write: page"):
            return original(*args, **kwargs)

    pages.report_html = timed_page
    with clock("write: files, drawings"):
        report.write_files(result, out, project.command, project.palette)
    for table in (stages, cpu):
        table["write: files, drawings"] -= table["write: page"]
        table["write: page"] = table.pop("write: page")  # after the files, as the table reads
    return stages, cpu


class Clock:
    """Adds each block's wall time to ``stages`` and its CPU time to ``cpu`` under the block's name."""

    def __init__(self, stages: dict[str, float], cpu: dict[str, float]) -> None:
        self.stages, self.cpu = stages, cpu

    @contextmanager
    def __call__(self, name: str):
        wall, cpu = time.perf_counter(), process_cpu() + cpu_of_children()
        try:
            yield
        finally:
            self.stages[name] = self.stages.get(name, 0.0) + time.perf_counter() - wall
            self.cpu[name] = self.cpu.get(name, 0.0) + process_cpu() + cpu_of_children() - cpu


def process_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def child(args: argparse.Namespace) -> None:
    """One staged run (optionally profiled); its stages as JSON on the last line of stdout."""
    with tempfile.TemporaryDirectory() as tmp:
        profile = cProfile.Profile() if args.profile else None
        if profile:
            profile.enable()
        stages, cpu = staged_run(args.scenario, args.child, Path(tmp) / "out", args.launched)
        if profile:
            profile.disable()
            print(profile_text(profile, 30))
    print(json.dumps({"wall": stages, "cpu": cpu}))


def profile_text(profile: cProfile.Profile, top: int) -> str:
    out = io.StringIO()
    stats = pstats.Stats(profile, stream=out).strip_dirs()
    out.write(f"--- top {top} by own time\n")
    stats.sort_stats("tottime").print_stats(top)
    out.write(f"--- top {top} by cumulative time\n")
    stats.sort_stats("cumulative").print_stats(top)
    return out.getvalue()


# ---------------------------------------------------------------------------------------------- the sides

@contextmanager
def baseline_checkout(ref: str):
    """A temporary worktree of ``ref``; its path and commit."""
    commit = git("rev-parse", "--short", ref)
    where = Path(tempfile.mkdtemp(prefix="abte-baseline-")) / "tree"
    git("worktree", "add", "--detach", "--quiet", str(where), ref)
    try:
        build(where)
        yield where, commit
    finally:
        git("worktree", "remove", "--force", str(where))
        shutil.rmtree(where.parent, ignore_errors=True)


def build(checkout: Path) -> None:
    """Compile the checkout's compiled core, if it has one (``setup.py``), as an install does: a wheel built
    from it, its compiled modules put beside their sources. So both sides run as a user's install would."""
    if not (checkout / "setup.py").exists():
        return
    with tempfile.TemporaryDirectory() as wheels:
        subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", wheels, str(checkout)],
                       check=True, capture_output=True)
        (wheel,) = Path(wheels).glob("*.whl")
        with zipfile.ZipFile(wheel) as archive:
            archive.extractall(checkout, [n for n in archive.namelist() if n.endswith(".so")])


def git(*args: str) -> str:
    return subprocess.run(["git", *args], check=True, capture_output=True, text=True).stdout.strip()


def environment(checkout: Path, bytecode: bool) -> dict[str, str]:
    """The checkout's package first on the path; bytecode written and read, or neither."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env if bytecode else env | {"PYTHONDONTWRITEBYTECODE": "1"}


def prepare(checkout: Path, bytecode: bool) -> None:
    """Compile the package's bytecode (as a first run or an install would), or remove it."""
    if bytecode:
        subprocess.run([sys.executable, "-m", "compileall", "-q", str(checkout / "abte_dsl")], check=True)
    else:
        for cache in (checkout / "abte_dsl").rglob("__pycache__"):
            shutil.rmtree(cache)


# ---------------------------------------------------------------------------------------------- measuring

def whole(checkout: Path, env: dict[str, str], args: argparse.Namespace, extra: tuple[str, ...] = ()) -> dict:
    """Wall and CPU time of the real ``abte run`` in ``checkout``, and the files that show its work."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        command = [sys.executable, "-m", "abte_dsl", "run", args.scenario, "--out", str(out),
                   "--workers", str(args.workers), *extra]
        cpu, start = cpu_of_children(), time.perf_counter()
        done = subprocess.run(command, cwd=checkout, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        wall, cpu = time.perf_counter() - start, cpu_of_children() - cpu
        if done.returncode != 0:
            sys.exit(f"abte run in {checkout} failed ({done.returncode}):\n{done.stderr.decode()}")
        work = {name: (out / name).read_text() for name in SAME_WORK}
    return {"wall": wall, "cpu": cpu, "work": work}


def cpu_of_children() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def staged(checkout: Path, env: dict[str, str], args: argparse.Namespace, profile: bool = False) -> tuple[dict, str]:
    command = [sys.executable, str(Path(__file__).resolve()), "--child", str(args.workers), "--scenario",
               args.scenario, "--launched", repr(time.time()), *(["--profile"] if profile else [])]
    done = subprocess.run(command, cwd=checkout, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"staged run in {checkout} failed:\n{done.stderr}")
    *text, last = done.stdout.rstrip("\n").split("\n")
    return json.loads(last), "\n".join(text)


def check_same_work(runs: dict[str, list[dict]]) -> None:
    """Every run of both sides wrote the same metrics, allocation and trace."""
    first = runs["baseline"][0]["work"]
    for side, measured in runs.items():
        for run in measured:
            differ = [name for name in SAME_WORK if run["work"][name] != first[name]]
            if differ:
                sys.exit(f"the {side} run wrote other {', '.join(differ)} than the baseline: not the same work")


# ---------------------------------------------------------------------------------------------- printing

def median(values: list[float]) -> float:
    return statistics.median(values)


def row(name: str, base: list[float], this: list[float]) -> str:
    b, t = median(base), median(this)
    ratio = f"{b / t:6.2f}x" if t > 0.005 and b > 0.005 else "      -"
    return f"{name:24} {b:8.2f} s {t:8.2f} s {ratio}   (this: {min(this):.2f}-{max(this):.2f} s)"


def print_table(runs: dict[str, list[dict]], stages: dict[str, list[dict]], commit: str, scenario: str) -> None:
    """Wall and CPU time, medians, the baseline's beside this tree's: whole, then by stage."""
    sides = ("baseline", "this")
    print(f"  {'':24} {'baseline':>10} {'this':>10}  faster")
    for kind in ("wall", "cpu"):
        print("  " + row(f"whole: {kind}", *([r[kind] for r in runs[s]] for s in sides)))
    for kind, title in (("wall", "wall time"), ("cpu", "CPU time (the pipeline's stages together)")):
        print(f"  by stage, a fresh process each: {title}")
        for name in dict.fromkeys(k for s in sides for run in stages[s] for k in run[kind]):
            print("    " + row(name, *([run[kind].get(name, 0.0) for run in stages[s]] for s in sides)))
    wall = median([r["wall"] for r in runs["this"]])
    print(f"{scenario}: {wall:.2f} s whole ({'meets' if wall <= TARGET_S else 'MISSES'} the main job's target, "
          f"<= {TARGET_S:.0f} s); baseline {commit}: {median([r['wall'] for r in runs['baseline']]):.2f} s")


def geese_row(args: argparse.Namespace, env: dict[str, str]) -> None:
    """GEESE on 12 robots and 60 tasks against greedy on the same team and tasks, this tree only."""
    common = ("--tasks", str(GEESE_TASKS), "--no-images", "--method")
    single = argparse.Namespace(scenario=GEESE_SCENARIO, workers=1)
    runs = {m: whole(Path.cwd(), env, single, (*common, m)) for m in ("greedy", "geese")}
    teams = {m: json.loads(r["work"]["metrics.json"]) for m, r in runs.items()}
    if {(len(t["robots"]), t["tasks_total"]) for t in teams.values()} != {(12, GEESE_TASKS)}:
        sys.exit("geese and greedy ran different work")
    wall, base, counts = runs["geese"]["wall"], runs["greedy"]["wall"], teams["geese"]["geese"]
    verdict = "meets" if wall <= GEESE_TARGET_S else "MISSES"
    print(f"geese, 12 robots, {GEESE_TASKS} tasks: {wall:6.2f} s wall ({verdict} <= {GEESE_TARGET_S:.0f} s), "
          f"{wall / base:.2f}x greedy's {base:.2f} s on the same team and tasks; "
          f"{counts['genetic_steps']} genetic steps, {counts['exchanges']} genomes exchanged")


def work_split(args: argparse.Namespace, env: dict[str, str]) -> None:
    """This tree's main job under callgrind, every process counted: the instructions by kind of process."""
    if shutil.which("valgrind") is None:
        sys.exit("--instructions needs valgrind (apt-get install valgrind)")
    with tempfile.TemporaryDirectory() as tmp:
        command = ["valgrind", "--tool=callgrind", "--trace-children=yes", f"--callgrind-out-file={tmp}/cg.%p",
                   sys.executable, "-m", "abte_dsl", "run", args.scenario, "--out", f"{tmp}/out",
                   "--workers", str(args.workers)]
        process = subprocess.Popen(command, env=env | {"PYTHONHASHSEED": "0"}, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.PIPE, text=True)
        _, err = process.communicate()
        if process.returncode != 0:
            sys.exit(f"abte run under valgrind failed ({process.returncode}):\n{err[-2000:]}")
        kinds: dict[str, list[int]] = {"parent": [], "workers": [], "dot": []}
        for path in sorted(Path(tmp).glob("cg.*"), key=lambda path: int(path.suffix[1:])):
            cmd, total = callgrind_count(path)
            kinds[process_kind(path, cmd, process.pid)].append(total)
    whole = sum(map(sum, kinds.values()))
    print(f"instructions (valgrind callgrind, every process), abte run {args.scenario} --workers {args.workers}:")
    for kind, totals in kinds.items():
        each = ", ".join(f"{t / 1e6:,.0f}" for t in totals) if len(totals) <= 4 else f"{len(totals)} processes"
        print(f"  {kind:8} {sum(totals) / 1e6:>10,.0f} M  {100 * sum(totals) / whole:5.1f} %   ({each})")
    print(f"  {'all':8} {whole / 1e6:>10,.0f} M")


def process_kind(path: Path, cmd: str, parent: int) -> str:
    """Whose callgrind output ``path`` is: the parent's (valgrind runs it in its own process), a ``dot``
    process's, or a worker's (a fork of the parent, under the parent's command)."""
    if path.suffix[1:] == str(parent):
        return "parent"
    return "dot" if Path(cmd.split()[0]).name == "dot" else "workers"


def callgrind_count(path: Path) -> tuple[str, int]:
    """A callgrind output file's command and its total instructions."""
    text = path.read_text(errors="replace")
    cmd = re.search(r"^cmd: (.*)$", text, re.M)
    total = re.search(r"^(?:summary|totals): (\d+)", text, re.M)
    if cmd is None or total is None:
        sys.exit(f"{path}: not a finished callgrind output")
    return cmd.group(1).strip(), int(total.group(1))


def compare(args: argparse.Namespace) -> None:
    load = os.getloadavg()[0]
    with baseline_checkout(args.baseline) as (base, commit):
        sides = {"baseline": base, "this": Path.cwd()}
        envs = {side: environment(path, args.bytecode) for side, path in sides.items()}
        for path in sides.values():
            prepare(path, args.bytecode)
        dirty = ", uncommitted changes" if git("status", "--porcelain", "-uno") else ""
        bytecode = "compiled" if args.bytecode else "off (every start compiles)"
        print(f"abte run {args.scenario} --workers {args.workers}: baseline {args.baseline} ({commit}) beside this "
              f"tree ({git('rev-parse', '--short', 'HEAD')}{dirty}), {args.repeat} runs each, alternating; "
              f"bytecode {bytecode}; load average {load:.2f} on {os.cpu_count()} CPUs before the runs")
        runs: dict[str, list[dict]] = {side: [] for side in sides}
        stages: dict[str, list[dict]] = {side: [] for side in sides}
        for _ in range(args.repeat):
            for side, path in sides.items():
                runs[side].append(whole(path, envs[side], args))
                stages[side].append(staged(path, envs[side], args)[0])
        check_same_work(runs)
        print_table(runs, stages, commit, args.scenario)
    print(f"load average {os.getloadavg()[0]:.2f} after the runs (other work on the machine slows every figure)")
    if args.geese:
        geese_row(args, envs["this"])
    if args.profile:
        print(f"cProfile of this tree's staged run:\n{staged(Path.cwd(), envs['this'], args, True)[1]}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="scenarios/disaster_rescue.xml")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--baseline", default="main", help="the git ref measured beside this tree")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each side; the medians are printed")
    parser.add_argument("--no-bytecode", dest="bytecode", action="store_false",
                        help="no compiled bytecode of the package: every start compiles its sources")
    parser.add_argument("--profile", action="store_true", help="a cProfile of this tree's staged run")
    parser.add_argument("--geese", action="store_true", help="add the GEESE row")
    parser.add_argument("--instructions", action="store_true",
                        help="instead: the main job's instructions by process, counted by valgrind (about 10 minutes)")
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--launched", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child is not None:
        return child(args)
    if args.instructions:
        prepare(Path.cwd(), args.bytecode)
        return work_split(args, environment(Path.cwd(), args.bytecode))
    compare(args)


if __name__ == "__main__":
    main()
