"""Instructions, not seconds: the GE's fitness and robots' Table-1 runs counted by valgrind, beside a baseline.

This tree is counted beside a checkout of ``--baseline`` (by default ``main``).

    python bench/instructions.py [--baseline main] [--robots R1-2,R2-3] [--trees 3000] [--no-runs]

Run from the project root. CPU time on a shared machine can vary by more than a small speed-up does
(the same twelve robot runs took 11.3 s and 18.1 s within an hour here, the code unchanged), while
``valgrind --tool=callgrind`` counts the instructions a process executes: the same count on every
repeat, whatever else the machine is doing. For each robot of ``scenarios/disaster_rescue.xml`` (its
tasks from the auction, its own seed ``"<seed>:<robot>"``, as ``abte run`` evolves it):

- **evaluation**: the first ``--trees`` trees its Table-1 GE run asks the fitness for (recorded once,
  with this tree), evaluated by a new ``Fitness``, each new to it as in the GE; per evaluation;
- **run**: its whole Table-1 GE run;
- **engine**: the same run with the fitness replaced by a table of the fitnesses that run asks for, so
  every individual, draw and generation is the same: the engine's own instructions.

Each is counted twice, with the work and without it (the same set-up: the imports, the scenario, the
fitness's world and its first tree), and the difference is printed: thousands of instructions an
evaluation, millions a run. Both sides must give the same fitnesses and the same runs (best fitness,
evaluations, cache hits) before a ratio is printed. The children run with ``PYTHONHASHSEED=0`` (string
hashes otherwise vary the count from run to run); a checkout of the very same code still counts about
0.2 % apart (measured: its other folder), so a smaller change is noise. Needs valgrind (Debian's ``valgrind``); a process
runs some 50 times slower under it, so the default takes several minutes (two counts at a time).
"""

from __future__ import annotations

import argparse
import json
import random
import re
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from run import baseline_checkout, environment, prepare

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = "scenarios/disaster_rescue.xml"
KINDS = ("evaluation", "run", "engine")


def record(robots: list[str], folder: Path) -> dict[str, Path]:
    """Each robot's tasks, the trees its GE run asks for in order, and their fitnesses (this tree)."""
    from abte_dsl.cli.project import load_project
    from abte_dsl.command.layer import auction_scenario
    from abte_dsl.ge.evolution import evolve
    from abte_dsl.ge.grammar import read_grammar
    from abte_dsl.world.fitness import Fitness

    scenario, project = load_project(str(ROOT / SCENARIO), None, ())
    plan = auction_scenario(scenario, project.command, project.palette).allocation.plan()
    grammar, files = read_grammar(scenario.grammar), {}
    for robot in robots:
        fitness, table = Fitness(scenario, robot, plan[robot]), {}
        evolve(grammar, lambda p, f=fitness, t=table: t.setdefault(p, f(p)), scenario.evolution,
               rng=random.Random(f"{scenario.evolution.seed}:{robot}"))
        files[robot] = folder / f"{robot}.json"
        files[robot].write_text(json.dumps({"tasks": list(plan[robot]), "asked": list(table), "table": table}))
    return files


def child(kind: str, robot: str, path: str, work: int) -> None:
    """One count's process: the set-up, then the work if ``work`` (trees to evaluate, or 1 for a run)."""
    from abte_dsl.cli.project import load_project
    from abte_dsl.ge.evolution import evolve
    from abte_dsl.ge.grammar import read_grammar
    from abte_dsl.world.fitness import Fitness

    mix = json.loads(Path(path).read_text())
    scenario, _ = load_project(SCENARIO, None, ())
    grammar, tasks = read_grammar(scenario.grammar), tuple(mix["tasks"])
    fitness = Fitness(scenario, robot, tasks)
    fitness(mix["asked"][0])  # its world built (the fitness keeps no tree: every other one is new to it)
    if not work:
        return
    if kind == "evaluation":
        print(repr(sum(map(fitness, mix["asked"][1:work + 1]))))
        return
    score = fitness if kind == "run" else mix["table"].__getitem__
    run = evolve(grammar, score, scenario.evolution, rng=random.Random(f"{scenario.evolution.seed}:{robot}"))
    print(repr((run.best.fitness, run.evaluations, run.cache_hits)))


def count(checkout: Path, kind: str, robot: str, mix: Path, work: int) -> tuple[int, str]:
    """Instructions of one child process under callgrind, and what it printed."""
    command = ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable,
               str(Path(__file__).resolve()), "--child", kind, robot, str(mix), str(work)]
    env = environment(checkout, True) | {"PYTHONHASHSEED": "0"}  # string hashes vary the count otherwise
    done = subprocess.run(command, cwd=checkout, env=env, capture_output=True, text=True)
    found = re.search(r"Collected : (\d+)", done.stderr)
    if done.returncode or not found:
        raise SystemExit(f"{checkout}: the {kind} count for {robot} failed:\n{done.stderr[-2000:]}")
    return int(found.group(1)), done.stdout.strip()


def measure(sides: dict[str, Path], robots: list[str], mixes: dict[str, Path], trees: int, kinds) -> dict:
    """``{(side, robot, kind): (instructions of the work, what it gave)}``, two counts at a time; the
    set-up (the same process for every kind) is counted once per side and robot."""
    jobs = [(side, robot, kind, trees if kind == "evaluation" else 1) for side in sides for robot in robots
            for kind in (KINDS[0], *kinds)]
    jobs += [(side, robot, KINDS[0], 0) for side in sides for robot in robots]
    jobs = list(dict.fromkeys(jobs))
    with ThreadPoolExecutor(2) as pool:
        counted = dict(zip(jobs, pool.map(lambda j: count(sides[j[0]], j[2], j[1], mixes[j[1]], j[3]), jobs)))
    return {(side, robot, kind): (total - counted[side, robot, KINDS[0], 0][0], gave)
            for (side, robot, kind, work), (total, gave) in counted.items() if work and kind in kinds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="main", help="the git ref counted beside this tree")
    parser.add_argument("--robots", default="R1-2,R2-3", help="whose recorded trees and runs are counted")
    parser.add_argument("--trees", type=int, default=3000, help="recorded trees evaluated per robot")
    parser.add_argument("--no-runs", action="store_true", help="only the evaluations, not the robots' runs")
    parser.add_argument("--child", nargs=4, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        kind, robot, path, work = args.child
        return child(kind, robot, path, int(work))
    if shutil.which("valgrind") is None:
        raise SystemExit("bench/instructions.py needs valgrind (apt-get install valgrind)")
    robots, kinds = args.robots.split(","), KINDS[:1] if args.no_runs else KINDS
    with tempfile.TemporaryDirectory() as folder, baseline_checkout(args.baseline) as (base, commit):
        mixes = record(robots, Path(folder))
        prepare(base, True)
        prepare(ROOT, True)
        counted = measure({"baseline": base, "this": ROOT}, robots, mixes, args.trees, kinds)
    print(f"instructions (valgrind callgrind), {SCENARIO}: baseline {args.baseline} ({commit}) beside this tree")
    print(f"  {'robot':6} {'measured':28} {'baseline':>12} {'this':>12} {'change':>8}")
    for robot in robots:
        for kind in kinds:
            (before, gave_before), (after, gave_after) = counted["baseline", robot, kind], counted["this", robot, kind]
            assert gave_before == gave_after, f"{robot} {kind}: the sides did different work"
            scale, unit = (args.trees * 1000, "k") if kind == "evaluation" else (1_000_000, " M")
            label = f"{kind} ({args.trees} trees), each" if kind == "evaluation" else kind
            print(f"  {robot:6} {label:28} {before / scale:>10,.1f}{unit} {after / scale:>10,.1f}{unit}"
                  f" {100 * (after - before) / before:>+7.1f} %")


if __name__ == "__main__":
    main()
