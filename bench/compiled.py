"""The compiled core (abte_dsl/compiled.py) against the same source run plain, in the same run.

Run from the project root: ``python bench/compiled.py [--scenario S] [--robots R1-2,R2-3] [--repeat 3]``.

Each side is a fresh process of this script (``--side plain`` imports the compiled modules from their
source, ``--side compiled`` as installed); the two run alternately, ``--repeat`` times each, so a change
in the machine's load falls on both. A side times, in CPU seconds: every robot's Table-1 GE run on the
scenario (as ``abte run`` evolves it: its grammar, ``<evolution>`` and the robot's own seed), and the
Eq. 14 fitness replaying the trees the ``--robots``' runs asked for, cold (each new to the fitness, as
in the GE). Figures are the best over the repeats. Before a ratio is printed, both sides must have done
the same work: the same runs (every generation's record and the final population) and the same fitness
values. Targets: <= 0.3 s a robot, >= 20,000 evaluations/s.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import time
from dataclasses import asdict

ROBOT_TARGET_S = 0.3
RATE_TARGET = 20_000


def side(args) -> dict:
    """One side's figures (this process must not have imported the compiled modules yet)."""
    from abte_dsl import compiled
    if args.side == "plain":
        compiled.plain()
    from fitness import Recording, ge_run, replay, setup

    from abte_dsl.world.fitness import Fitness

    scenario, palette, grammar, plan = setup(args.scenario)
    robots, asked = {}, {}
    for robot, tasks in plan.items():
        if not tasks:
            continue
        recording = Recording(scenario, robot, tasks, palette=palette)
        run, seconds = ge_run(grammar, scenario, lambda: recording, robot)
        records = [{k: v for k, v in asdict(r).items() if k != "seconds"} for r in run.history]
        population = [(i.genome, i.phenotype, i.fitness) for i in run.population]
        robots[robot] = {"cpu": seconds, "evaluations": run.evaluations,
                         "run": digest([records, population])}
        asked[robot] = (tasks, recording.asked)
    mix = {}
    for robot in args.robots.split(","):
        tasks, phenotypes = asked[robot]
        seconds, values = replay(lambda: Fitness(scenario, robot, tasks, palette=palette), phenotypes, 1)
        mix[robot] = {"cpu": seconds, "trees": len(phenotypes), "values": digest(values)}
    return {"compiled": compiled.compiled(), "robots": robots, "mix": mix}


def digest(value) -> str:
    return hashlib.sha256(json.dumps(value).encode()).hexdigest()[:16]


def measure(args) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {"plain": [], "compiled": []}
    for _ in range(args.repeat):
        for name in out:
            done = subprocess.run([sys.executable, __file__, "--side", name, "--scenario", args.scenario,
                                   "--robots", args.robots], capture_output=True, text=True, check=True)
            out[name].append(json.loads(done.stdout))
    return out


def best(sides: list[dict], part: str, key: str) -> float:
    return min(s[part][key]["cpu"] for s in sides)


def report(args, sides: dict[str, list[dict]]) -> None:
    plain, built = sides["plain"], sides["compiled"]
    if not built[0]["compiled"]:
        sys.exit("the compiled core is not built here (pip install -e . with a C compiler): nothing to compare")
    for a, b in zip(plain, built):
        for part in ("robots", "mix"):
            for key in a[part]:
                same = {k: v for k, v in a[part][key].items() if k != "cpu"} == \
                       {k: v for k, v in b[part][key].items() if k != "cpu"}
                assert same, f"{part} {key}: plain and compiled did not do the same work"
    print(f"the compiled core ({len(built[0]['compiled'])} modules) beside the same source run plain, "
          f"{args.scenario}, CPU time, best of {args.repeat}, alternating; same runs and fitness values on both")
    print(f"  {'':12} {'plain':>9} {'compiled':>9} {'faster':>7}")
    times = []
    for robot in built[0]["robots"]:
        p, c = best(plain, "robots", robot), best(built, "robots", robot)
        times.append(c)
        print(f"  {robot:12} {p:8.3f}s {c:8.3f}s {p / c:6.2f}x   Table-1 run, "
              f"{built[0]['robots'][robot]['evaluations']} evaluations")
    total_p = sum(best(plain, "robots", r) for r in built[0]["robots"])
    print(f"  {'all robots':12} {total_p:8.3f}s {sum(times):8.3f}s {total_p / sum(times):6.2f}x")
    for robot, figures in built[0]["mix"].items():
        p, c = best(plain, "mix", robot), best(built, "mix", robot)
        print(f"  {robot + ' mix':12} {figures['trees'] / p:8,.0f}/s {figures['trees'] / c:7,.0f}/s "
              f"{p / c:6.2f}x   fitness on the {figures['trees']} trees its run asked for")
    slowest, rate = max(times), min(f["trees"] / best(built, "mix", r) for r, f in built[0]["mix"].items())
    print(f"slowest robot {slowest:.3f} s: {'meets' if slowest <= ROBOT_TARGET_S else 'MISSES'} the target "
          f"of {ROBOT_TARGET_S} s; fitness {rate:,.0f}/s at the slowest: "
          f"{'meets' if rate >= RATE_TARGET else 'MISSES'} the target of {RATE_TARGET:,}/s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default="scenarios/disaster_rescue.xml")
    parser.add_argument("--robots", default="R1-2,R2-3", help="whose GE runs give the fitness's mix")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--side", choices=("plain", "compiled"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.side:
        print(json.dumps(side(args)))
        return
    started = time.time()
    report(args, measure(args))
    print(f"({time.time() - started:.0f} s)")


if __name__ == "__main__":
    main()
