"""Ablation of the GE engine on the paper's grammar (Eq. 5-13): which engine choices make every robot's
tree do its tasks.

For each engine variant, scenario and seed: the auction's allocation (it does not depend on the GE), then
each robot's GE exactly as ``abte run`` runs it (``pipeline.evolve_robot``: Table 1's budget, the robot's
own seed ``"<seed>:<robot>"``), then the team simulation of the evolved trees. Printed per variant and
scenario:

- ``works``: the share of (robot, seed) runs whose best tree executes every task the robot won, in the
  fitness's one-robot world (a task the robot cannot afford counts against it, as in the fitness);
- ``done``: the share of robots whose team simulation ends ``done``;
- ``coverage``: mean high-priority coverage of the team simulation (``coverage_pct``, as ``abte run``);
- ``evals``: mean fitness evaluations until the run first reached its final best;
- ``cpu``: mean CPU time of one robot's GE (seconds, the worker process's own time, so a loaded machine
  slows it less than it does wall time).

The ``template`` row is the reference: the same engine on ``grammars/abte_template.bnf``. The
``random-search`` and ``generation-0`` rows are the baselines of the search itself: Table 1's budget of
trees drawn as the initial population is, and the initial population alone, each best kept.

    python bench/evolution.py [--quick] [--workers 2] [--seeds 1-10] [--variants a,b] [--scenarios a,b]
                              [--runs FILE]

``--quick``: seeds 1-2, the variants ``today``, ``default`` and ``template``. ``--runs FILE`` keeps every
robot's run as one JSON line as soon as it ends, and a rerun with the same file skips the runs it holds,
so a long ablation can be stopped and resumed (a line cut short by a kill is run again);
``--table FILE...`` prints the table of the runs kept in those files, without running anything.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from dataclasses import replace
from pathlib import Path

from abte_dsl.bt import xml as btxml
from abte_dsl.cli.project import load_project
from abte_dsl.command.layer import auction_scenario
from abte_dsl.ge.evolution import evolve
from abte_dsl.ge.grammar import read_grammar
from abte_dsl.ge.search import generation_zero, random_search
from abte_dsl.pipeline import evolve_robot, with_seed
from abte_dsl.world.fitness import Fitness
from abte_dsl.world.options import SimulationOptions
from abte_dsl.world.simulate import simulate

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "grammars" / "disaster_rescue.bnf"
TEMPLATE = ROOT / "grammars" / "abte_template.bnf"

# name -> (grammar, EvolutionConfig overrides). "today" is the engine before the fix.
VARIANTS = {
    "today": (PAPER, {"max_init_depth": 10, "duplicates": "keep"}),
    "deep-init": (PAPER, {"duplicates": "keep"}),
    "unique": (PAPER, {"max_init_depth": 10}),
    "default": (PAPER, {}),
    "pi-grow": (PAPER, {"init": "pi_grow"}),
    "random-init": (PAPER, {"init": "random"}),
    "replace-10": (PAPER, {"max_replace_depth": 10}),
    "replace-12": (PAPER, {"max_replace_depth": 12}),
    "replace-13": (PAPER, {"max_replace_depth": 13}),
    "replace-17": (PAPER, {"max_replace_depth": 17}),  # the default before 15 was measured to match it
    "neighbours": (PAPER, {"neighbours": 1}),
    "neighbours-half": (PAPER, {"neighbours": 0.5}),
    "subtree": (PAPER, {"crossover": "subtree"}),
    "subtree-neighbours": (PAPER, {"crossover": "subtree", "neighbours": 1}),
    "template": (TEMPLATE, {}),
    "random-search": (PAPER, {}),  # the baselines of the search itself (abte_dsl.ge.search), Table 1's budget
    "generation-0": (PAPER, {}),
}
SEARCHES = {"random-search": random_search, "generation-0": generation_zero}  # the GE otherwise
QUICK = ("today", "default", "template")
SCENARIOS = {
    "disaster_rescue": ("scenarios/disaster_rescue.xml", {}),
    "paper_tasks-60": ("scenarios/paper_tasks.xml", {"tasks": 60}),
    "paper_tasks-96": ("scenarios/paper_tasks.xml", {"tasks": 96}),
    "paper_tasks-120": ("scenarios/paper_tasks.xml", {"tasks": 120}),
}


def setup(scenario: str, variant: str, seed: int):
    """The scenario as the variant runs it (grammar, engine settings, seed) and its project."""
    path, overrides = SCENARIOS[scenario]
    loaded, project = load_project(str(ROOT / path), None, (), **overrides)
    grammar, settings = VARIANTS[variant]
    loaded = replace(loaded, grammar=grammar, evolution=replace(loaded.evolution, **settings))
    return with_seed(loaded, seed), project


def robot_run(scenario: str, variant: str, seed: int, robot: str, tasks: tuple[str, ...]) -> dict:
    """One robot's GE as ``abte run`` runs it, and what its best tree does alone in the world."""
    loaded, _ = setup(scenario, variant, seed)
    start = time.process_time()
    evolved = evolve_robot(loaded, read_grammar(loaded.grammar), robot, tasks, SEARCHES.get(variant, evolve))
    cpu = time.process_time() - start
    result = Fitness(loaded, robot, tasks).evaluate_phenotype(evolved.phenotype)
    return {"variant": variant, "scenario": scenario, "seed": seed, "robot": robot,
            "phenotype": evolved.phenotype, "works": result.finished == len(tasks),
            "evals": evaluations_to_best(evolved.history), "cpu": cpu}


def evaluations_to_best(history) -> int:
    """Fitness evaluations up to the first generation whose best equals the run's final best."""
    final, total = history[-1].best, 0
    for record in history:
        total += record.evaluations
        if record.best <= final:
            return total
    return total


def team_run(scenario: str, variant: str, seed: int, robots: list[dict]) -> dict:
    """The team simulation of the evolved trees: coverage and how many robots end ``done``."""
    loaded, project = setup(scenario, variant, seed)
    plan = auction_scenario(loaded, project.command, project.palette).allocation.plan()
    trees = {r["robot"]: btxml.parse_fragment(r["phenotype"], project.palette) for r in robots}
    sim = simulate(loaded, trees, plan, palette=project.palette, options=SimulationOptions(trace=False))
    return {"coverage": sim.metrics.coverage_pct, "done": sum(r.stop == "done" for r in sim.robots),
            "team": len(sim.robots)}


def plans(scenarios: list[str]) -> dict[str, dict[str, tuple[str, ...]]]:
    out = {}
    for name in scenarios:
        loaded, project = setup(name, "default", 1)
        out[name] = auction_scenario(loaded, project.command, project.palette).allocation.plan()
    return out


def measure(variants, scenarios, seeds, workers: int, runs: Path | None) -> list[dict]:
    """Every robot's run of every (variant, scenario, seed), then each group's team simulation."""
    allocation = plans(scenarios)
    jobs = [(s, v, seed, rid, tasks) for v in variants for s in scenarios for seed in seeds
            for rid, tasks in allocation[s].items() if tasks]
    kept = {key(r): r for r in read_runs(runs)} if runs else {}
    todo = [job for job in jobs if key_of_job(job) not in kept]
    with ProcessPoolExecutor(workers) as pool, (open_runs(runs) if runs else nullcontext()) as out:
        for result in pool.map(robot_run, *zip(*todo), chunksize=1) if todo else ():
            kept[key(result)] = result
            if out:
                out.write(json.dumps(result) + "\n")
                out.flush()
    return team_rows([kept[key_of_job(job)] for job in jobs], allocation)


def key(run: dict) -> tuple:
    return run["variant"], run["scenario"], run["seed"], run["robot"]


def key_of_job(job: tuple) -> tuple:
    scenario, variant, seed, robot, _ = job
    return variant, scenario, seed, robot


def open_runs(path: Path):
    """The ``--runs`` file opened for appending, after the line a kill cut short (if any) is ended."""
    out = path.open("a")
    if out.tell() and not path.read_bytes().endswith(b"\n"):
        out.write("\n")
    return out


def read_runs(path: Path) -> list[dict]:
    """The runs kept in a ``--runs`` file; a last line cut short by a kill is left out."""
    if not path.exists():
        return []
    runs = []
    for line in path.read_text().splitlines():
        try:
            runs.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return runs


def team_rows(runs: list[dict], allocation: dict) -> list[dict]:
    """One row per (variant, scenario, seed) whose every robot has run: its robots' runs and the team
    simulation of their trees."""
    groups: dict[tuple, dict[str, dict]] = {}
    for run in runs:
        groups.setdefault((run["variant"], run["scenario"], run["seed"]), {})[run["robot"]] = run
    whole = {k: robots for k, robots in groups.items()
             if set(robots) == {rid for rid, tasks in allocation[k[1]].items() if tasks}}
    return [{"variant": v, "scenario": s, "seed": seed, "robots": list(robots.values()),
             **team_run(s, v, seed, list(robots.values()))} for (v, s, seed), robots in whole.items()]


def table(rows: list[dict], variants, scenarios) -> str:
    lines = ["| variant | scenario | seeds | works | done | coverage % (min-max) | evals to best | CPU s/robot |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for v in variants:
        for s in scenarios:
            group = [r for r in rows if r["variant"] == v and r["scenario"] == s]
            if not group:
                continue
            robots = [x for r in group for x in r["robots"]]
            covs = [r["coverage"] for r in group]
            works = sum(x["works"] for x in robots)
            done, total = sum(r["done"] for r in group), sum(r["team"] for r in group)
            lines.append(f"| {v} | {s} | {seed_span(group)} | {works}/{len(robots)} | {done}/{total} | "
                         f"{mean(covs):.1f} ({min(covs):.1f}-{max(covs):.1f}) | "
                         f"{mean([x['evals'] for x in robots]):.0f} | {mean([x['cpu'] for x in robots]):.2f} |")
    return "\n".join(lines)


def seed_span(group: list[dict]) -> str:
    seeds = sorted(r["seed"] for r in group)
    return f"{seeds[0]}-{seeds[-1]}" if seeds == list(range(seeds[0], seeds[-1] + 1)) else ",".join(map(str, seeds))


def mean(values) -> float:
    return sum(values) / len(values) if values else 0.0


def seed_range(text: str) -> list[int]:
    low, _, high = text.partition("-")
    return list(range(int(low), int(high or low) + 1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="seeds 1-2 and the main variants")
    parser.add_argument("--runs", type=Path, default=None, help="keep each robot's run here; resume from it")
    parser.add_argument("--table", type=Path, nargs="+", default=None, help="print the table of runs kept before")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seeds", default=None, help="e.g. 1-10 (default: 1-10, or 1-2 with --quick)")
    parser.add_argument("--variants", default=None, help="comma-separated, from: " + ", ".join(VARIANTS))
    parser.add_argument("--scenarios", default=None, help="comma-separated, from: " + ", ".join(SCENARIOS))
    args = parser.parse_args()
    variants = args.variants.split(",") if args.variants else list(QUICK if args.quick else VARIANTS)
    scenarios = args.scenarios.split(",") if args.scenarios else list(SCENARIOS)
    if args.table:
        runs = [run for path in args.table for run in read_runs(path)]
        rows = team_rows(runs, plans(sorted({run["scenario"] for run in runs})))
        variants = [v for v in VARIANTS if any(r["variant"] == v for r in rows)]
        scenarios = [s for s in SCENARIOS if any(r["scenario"] == s for r in rows)]
        print(table(rows, variants, scenarios))
        return report_failures(rows)
    seeds = seed_range(args.seeds or ("1-2" if args.quick else "1-10"))
    start = time.perf_counter()
    rows = measure(variants, scenarios, seeds, args.workers, args.runs)
    print(f"seeds {seeds[0]}-{seeds[-1]}, {args.workers} workers, {time.perf_counter() - start:.0f} s wall\n")
    print(table(rows, variants, scenarios))
    report_failures(rows)


def report_failures(rows: list[dict]) -> None:
    failed = [(r["variant"], r["scenario"], r["seed"], x["robot"], x["phenotype"])
              for r in rows for x in r["robots"] if not x["works"]]
    print(f"\n{len(failed)} runs whose tree misses a task" + (":" if failed else ""))
    for row in failed[:40]:
        print("  ", *row)


if __name__ == "__main__":
    main()
